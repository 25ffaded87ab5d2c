"""The paper's comparison of resolvers as a function: ``compare-resolvers``."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

from models.errors import OptionError

from checkers.api._common import CommandReport, _lattice, _refusing_unknown_options
from checkers.api.design import _count, _flag, _path_input, _sample
from checkers.vocabulary import HOLDS, UNKNOWN, VIOLATION

__all__ = ["ComparisonReport", "compare_resolvers", "comparison_status"]

#: How :meth:`ComparisonReport.text` marks a claim, by :attr:`~checkers.report.claims.Claim.holds`.
_MARKS = {True: "holds", False: "DOES NOT HOLD", None: "not tested"}


@dataclass(frozen=True)
class ComparisonReport(CommandReport):
    """The comparison ``compare-resolvers`` writes: where its report is, the paper's claims
    judged, and what decides its exit status.

    ``index`` is the report (``index.md`` in ``output``, with ``summary.json`` and the
    figures), ``files`` every file the call wrote there, ``claims`` one dict per claim
    (``text``, ``holds``: True / False / None for not tested, ``verdict``, ``evidence``),
    ``runs`` the campaigns' counts.  ``verdict`` is ``violation`` if a main resolver lost
    separation or ran out of fuel, ``unknown`` if a solver could not decide (``reasons``
    say which), else ``holds``.  :meth:`to_dict` is ``compare-resolvers --json``.
    """

    output: str
    index: str
    claims: tuple[dict[str, Any], ...]
    runs: tuple[dict[str, Any], ...]
    undecided: dict[int, int]
    verdict: str
    reasons: tuple[str, ...]
    files: tuple[str, ...]
    context: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        c = self.context
        return {
            "output": self.output, "index": self.index, "lattice": c["lattice"], "n": c["n"], "large_n": c["large_n"],
            "fuel": c["fuel"], "min_len": c["min_len"],
            "claims": [dict(claim) for claim in self.claims],
            "hold": sum(claim["holds"] is True for claim in self.claims),
            "do_not_hold": sum(claim["holds"] is False for claim in self.claims),
            "not_tested": sum(claim["holds"] is None for claim in self.claims),
            "runs": [dict(run) for run in self.runs],
            "oracle_undecided": {str(n): k for n, k in sorted(self.undecided.items())},
            "verdict": self.verdict, "reasons": list(self.reasons), "files": list(self.files),
        }

    def text(self) -> str:
        """What ``compare-resolvers`` prints before the lines of its exit status."""
        doc = self.to_dict()
        lines = [f"compare-resolvers: report written to {self.index}",
                 f"  claims: {doc['hold']} hold, {doc['do_not_hold']} do not hold, {doc['not_tested']} not tested "
                 f"(of {len(self.claims)})"]
        lines += [f"  {_MARKS[claim['holds']]:>13}  {claim['text']}" for claim in self.claims]
        return "\n".join(lines)


def comparison_status(runs: Sequence[Any], *, undecided: dict[int, int], fuel: int) -> tuple[str, list[str]]:
    """The verdict of a comparison and the reasons for it (none for ``holds``).

    ``violation`` if a main resolver lost separation or ran out of fuel (a finding of the
    simulation, whatever the oracle did); else ``unknown`` if a solver could not decide —
    ``undecided[n]`` oracle MIPs of N stopped without a proven optimum, or a run beat a
    proven optimum (the oracle's inconsistencies: a bug); else ``holds``.  Claims not
    tested are reported, never a verdict.  :math:`O(\\text{runs})`.

    Parameters
    ----------
    runs : sequence of RunSummary
        The campaigns (``label``, ``n``, ``group``, ``metrics["outcomes"]``, ``oracle``).
    undecided : dict of int to int
        Per N, the configurations the MIP oracle did not decide.
    fuel : int
        The fuel the runs flew with (named in the reason).

    Returns
    -------
    tuple of (str, list of str)
        The verdict (``holds``, ``violation`` or ``unknown``) and one reason per line.

    Examples
    --------
    >>> comparison_status([], undecided={3: 0}, fuel=20)
    ('holds', [])
    """
    from models.dynamics import LOSS_OF_SEPARATION

    bad = [f"N={r.n} {r.label}" for r in runs if r.group == "main"
           and (r.metrics["outcomes"][LOSS_OF_SEPARATION] or r.metrics["outcomes"]["fuel_emergency"])]
    if bad:
        return VIOLATION, [f"lost separation or ran out of fuel at fuel {fuel}: {', '.join(bad)}"]
    reasons = [f"the MIP oracle did not decide {k:,} configuration(s) of N={n} (time limit): their optimality gaps "
               "are unknown" for n, k in sorted(undecided.items()) if k]
    reasons += [f"N={r.n} {r.label} contradicts the oracle: {message}"
                for r in runs if r.oracle for message in r.oracle.get("errors", [])[:10]]
    return (UNKNOWN, reasons) if reasons else (HOLDS, [])


def _ns(value: Any, name: str, *, empty: bool) -> list[int]:
    values = [value] if isinstance(value, int) and not isinstance(value, bool) else list(value)
    if not values and not empty:
        raise OptionError(f"{{{name}}} needs at least one number of aircraft")
    return sorted({_count(v, name, 1) for v in values})


def _call_text(options: dict[str, Any]) -> str:
    """The call as the report records it when no ``command`` line is given."""
    return "compare_resolvers(" + ", ".join(f"{k}={v!r}" for k, v in options.items()) + ")"


@_refusing_unknown_options
def compare_resolvers(*, n: int | Sequence[int] = (3,), output: str | Path | None = None, lattice: Any = "hex:2",
                      fuel: int = 20, min_len: int = 4, slow_sample: int | None = 15000, seed: int = 0,
                      oracle: bool = True, mip_sample: int = 5, variants: bool = True,
                      large_n: int | Sequence[int] = (), large_sample: int | None = None, fuel_curve: bool = True,
                      fuel_sample: int | None = 1000, p_delay: str | Sequence[Any] | None = None,
                      p_sample: int | None = 2000, robustness: bool = False, robustness_sample: int | None = 2000,
                      plugin: Sequence[str] = (), mixed: bool = False, holds: bool = False,
                      holds_sample: int | None = 2000, holds_p: Any = "0.05", note: Sequence[str] = (),
                      workers: int | None = None, scheduler: str | None = None, store: str | Path | None = None,
                      progress: bool | None = None, command: str | None = None) -> ComparisonReport:
    """Compare the implicit, collaborative and strategic resolvers on the same exhaustive sets
    of configurations, judge the paper's claims and write the Markdown report with its
    figures: ``compare-resolvers`` as a function.

    Every option is checked before anything is created: a refused call leaves no report
    directory and no store behind.  The report (``index.md``, ``summary.json``, PNG figures,
    counterexample traces) is written into ``output``; the figures and ``index.md`` are
    renamed into place together once complete.

    Parameters
    ----------
    n : int or sequence of int, default (3,)
        Numbers of aircraft (the claims comparing two numbers of aircraft need two).
    output : str or Path
        The report's directory (required).
    lattice : str, Path or Lattice, default "hex:2"
    fuel, min_len : int
        Edges an aircraft may fly (default 20), the minimum plan length (default 4).
    slow_sample : int or None, default 15000
        Strategic runs and the MIP oracle on a sample of K where a space has more (``None``: exhaustive).
    seed : int, default 0
        Seed of every sample.
    oracle : bool, default True
        Measure the optimality gaps against the MIP oracle.
    mip_sample : int, default 5
        Time the plain MIP on K configurations per N (0 skips).
    variants : bool, default True
        The rule-set variants (4 extra campaigns per N).
    large_n : int or sequence of int, default ()
        Larger N for implicit and collaborative; ``large_sample`` samples collaborative there.
    fuel_curve : bool, default True
        P(fuel emergency) against the fuel load; strategic's on ``fuel_sample`` configurations per N.
    p_delay : str or sequence, optional
        Delay probabilities (``"0,0.05,0.1"`` or numbers) for the curves of P(LoS) and P(fuel
        emergency), on ``p_sample`` configurations per N.
    robustness : bool
        The robustness table, ``robustness_sample`` configurations per row.
    plugin : sequence of str
        Resolver plug-ins to run beside the built-in ones (``module:Class``, ``file.py:Class``, an entry point).
    mixed : bool
        The mixed-fleet table (needs the compiled kernel).
    holds : bool
        The holds section, ``holds_sample`` configurations per row, P(LoS) at ``holds_p``.
    note : sequence of str
        Notes for the report's Notes section.
    workers, scheduler, store
        Local worker processes, a Dask scheduler ``tcp://HOST:PORT``, an SQLite results store.
    progress : bool, optional
        Progress on stderr (default: when stderr is a terminal).
    command : str, optional
        The command line the report records (the command passes what was typed; default: this call).

    Returns
    -------
    ComparisonReport
        Its :meth:`~ComparisonReport.to_dict` is ``compare-resolvers --json``.

    Raises
    ------
    OptionError
        An option out of range or inconsistent, an ``output`` or ``store`` that cannot be
        written, a bad scheduler address, ``mixed`` without the compiled kernel.
    ResolverError, LatticeError, ConfigurationError
        A plug-in that does not load, a bad lattice, an N too large for it.

    Examples
    --------
    >>> from checkers import compare_resolvers
    >>> report = compare_resolvers(n=2, output="report", slow_sample=5, oracle=False, mip_sample=0,
    ...                            variants=False, fuel_curve=False, workers=1)  # doctest: +SKIP
    >>> report.verdict, report.to_dict()["not_tested"]  # doctest: +SKIP
    ('holds', 4)
    """
    from models.traffic import ConfigurationSpace
    from resolvers.registry import make_resolver
    from resolvers.strategic import UNKNOWN as MIP_UNKNOWN

    from checkers.atomic import check_distinct, check_output_dir
    from checkers.campaigns.executors import local_cores, make_executor, parse_scheduler_address
    from checkers.campaigns.store import ResultStore, check_store_path
    from checkers.progress import show_progress
    from checkers.report.claims import RunSummary, evaluate_claims, render_report
    from checkers.report.compare import (
        ROBUSTNESS_RESOLVERS,
        Spec,
        default_specs,
        oracle_records,
        plain_mip_seconds,
        robustness_row,
        run_spec,
        strategic_curve,
    )
    from checkers.report.fuel import fuel_loads
    from checkers.report.holds import HOLD_VARIANTS, holds_row

    started = time.time()
    call = dict(n=n, output=output, lattice=lattice, fuel=fuel, min_len=min_len)
    if output is None or str(output) == "":
        raise OptionError("{output:DIR} is required (the directory of the report)")
    for name, value in (("oracle", oracle), ("variants", variants), ("fuel_curve", fuel_curve),
                        ("robustness", robustness), ("mixed", mixed), ("holds", holds)):
        _flag(value, name)
    lat = _lattice(lattice)
    ns, large = _ns(n, "n", empty=False), _ns(large_n, "large_n", empty=True)
    _count(fuel, "fuel", 1)
    _count(min_len, "min_len", 1)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise OptionError(f"{{seed}} must be a whole number, not {seed!r}")
    samples = {name: _sample(value, name) for name, value in (
        ("slow_sample", slow_sample), ("large_sample", large_sample), ("fuel_sample", fuel_sample),
        ("p_sample", p_sample), ("robustness_sample", robustness_sample), ("holds_sample", holds_sample))}
    if workers is not None:
        _count(workers, "workers", 1)
    spaces = {k: ConfigurationSpace(lat, k, min_len=min_len) for k in ns + large}  # fail early, one line
    fuels = fuel_loads(spaces[ns[0]], fuel=fuel) if fuel_curve else ()
    if isinstance(mip_sample, bool) or not isinstance(mip_sample, int) or mip_sample < 0:
        raise OptionError(f"{{mip_sample}} must be ≥ 0, got {mip_sample}")
    ps = None
    if p_delay is not None:
        from checkers.probability.base import parse_probabilities

        text = p_delay if isinstance(p_delay, str) else ",".join(str(p) for p in p_delay)
        ps = parse_probabilities(text, option="{p_delay}")
    # A plug-in is loaded now (a load error is one line before anything is written); the
    # campaigns name it as traces do (a file's path made absolute).
    plugins = [(spec, make_resolver(spec).name) for spec in ([plugin] if isinstance(plugin, str) else plugin)]
    if mixed:
        from checkers.explore import kernel

        why = kernel.unavailable()
        if why is not None:
            raise OptionError(f"{{mixed}} runs on the compiled kernel: {why}")
    holds_prob = None
    if holds:
        from checkers.probability.base import parse_probability

        holds_prob = parse_probability(str(holds_p), option="{holds_p}")
    # Everything is checked before anything is created: a refused run leaves no report
    # directory and no store behind.
    out = check_output_dir(output, option="{output}")
    if scheduler is not None:
        parse_scheduler_address(scheduler)
    check_distinct(outputs={"{store}": store, "{output}": output}, inputs={"{lattice}": _path_input(lattice)})
    show = show_progress(progress)
    if store is not None:
        check_store_path(store, option="{store}")
    executor = make_executor(workers=workers, scheduler=scheduler, total=10**9)
    results = None
    try:
        if store is not None:
            results = ResultStore(store)
        out.mkdir(parents=True, exist_ok=True)
    except BaseException:
        executor.close()
        if results is not None:
            results.close()
        raise
    oracle_workers = workers or local_cores()
    specs = default_specs(ns, slow_sample=samples["slow_sample"], variants=variants, large_ns=large,
                          large_sample=samples["large_sample"])
    specs += [Spec(label=label, resolver=name, n=k, group="plugin") for k in ns for label, name in plugins]
    # One numbered bar per step, so a newcomer sees how far the whole report is.
    steps = (len(ns) if oracle else 0) + (len(ns) if mip_sample > 0 else 0) + len(specs) \
        + (len(ns) if fuels else 0) + (len(ns) * len(ROBUSTNESS_RESOLVERS) if robustness else 0) \
        + (len(ns) if mixed else 0) + (len(ns) * len(HOLD_VARIANTS) if holds else 0)
    step = iter(range(1, steps + 1))

    def label(text: str) -> str:
        return f"[{next(step)}/{steps}] {text}"

    runs: list[RunSummary] = []
    plain_mip: dict[str, Any] = {}
    robustness_rows: list[dict[str, Any]] = []
    mixed_rows: list[dict[str, Any]] = []
    holds_rows: list[Any] = []
    oracles: dict[int, Any] = {}
    try:
        if oracle:
            for k in ns:
                oracles[k] = oracle_records(lat, k, fuel=fuel, min_len=min_len, sample=samples["slow_sample"], seed=seed,
                                            workers=oracle_workers, show=show, desc=label(f"N={k} MIP oracle"))
        if mip_sample > 0:
            for k in ns:
                plain_mip[str(k)] = plain_mip_seconds(lat, k, fuel=fuel, min_len=min_len, k=mip_sample, seed=seed,
                                                      show=show, desc=label(f"N={k} plain MIP (timing)"))
        for spec in specs:
            runs.append(run_spec(spec, lattice=lat, fuel=fuel, min_len=min_len, seed=seed, out=out,
                                 executor=executor, store=results,
                                 oracle=oracles.get(spec.n) if spec.group == "main" else None,
                                 show=show, fuels=fuels if spec.group == "main" else (),
                                 desc=label(f"N={spec.n} {spec.label}")))
        if fuels:
            for i, run in enumerate(runs):
                if run.group == "main" and run.fuel_curve is None:  # fuel-dependent: strategic
                    runs[i] = replace(run, fuel_curve=strategic_curve(
                        lat, run.n, fuels=fuels, min_len=min_len, sample=samples["fuel_sample"], seed=seed,
                        show=show, desc=label(f"N={run.n} {run.label} fuel curve")))
        if robustness:
            for k in ns:
                for name in ROBUSTNESS_RESOLVERS:
                    robustness_rows.append(robustness_row(
                        lat, name, k, fuel=fuel, min_len=min_len, sample=samples["robustness_sample"],
                        seed=seed, show=show, desc=label(f"N={k} {name} robustness")).as_dict())
        if mixed:
            from checkers.report.compare import mixed_row

            for k in ns:
                print(label(f"N={k} mixed equipage and one lost round (kernel)"), file=sys.stderr)
                mixed_rows.append(mixed_row(lat, k, fuel=fuel, min_len=min_len))
        if holds:
            assert holds_prob is not None  # parsed above
            holds_sample_k = samples["holds_sample"]
            for k in ns:
                for text, name, rules, with_holds in HOLD_VARIANTS:
                    if show:
                        print(label(f"N={k} {text}"), file=sys.stderr)
                    holds_rows.append(holds_row(
                        lat, text, name, rules, with_holds, k, fuel=fuel, min_len=min_len,
                        sample=holds_sample_k, seed=seed, p=holds_prob,
                        p_sample=200 if holds_sample_k is None else min(200, holds_sample_k)))
    finally:
        executor.close()
        if results is not None:
            results.close()
    context: dict[str, Any] = {
        "mixed": mixed_rows,
        "command": command if command is not None else _call_text(call),
        "plain_mip": plain_mip,
        "notes": [note] if isinstance(note, str) else list(note),
        "robustness": robustness_rows,
        "lattice": lat.spec, "fuel": fuel, "min_len": min_len, "n": ns, "large_n": large,
        "note": "Compute times are wall-clock per configuration of the resolution alone (simulate engine), "
                "measured on whatever machine ran the command; only their ratios are meaningful.",
        "variants_note": "Variants and larger N are checked with the same campaign layer; the implicit runs without "
                         "look-ahead use the explicit-state engine (same results as the simulator, faster), so their "
                         "compute times are not comparable and are not reported.",
    }
    index = render_report(out, runs, ns=ns, context=context)
    if ps is not None:
        from checkers.report.compare import probability_section

        probability_section(out, index, lat, ns=ns, ps=ps, fuel=fuel, min_len=min_len, sample=samples["p_sample"],
                            seed=seed, workers=workers, show=show)
    if holds_rows:
        import json

        from checkers.atomic import write_text
        from checkers.report.holds import holds_section

        holds_section(index, holds_rows)
        write_text(out / "holds.json", json.dumps([r.as_dict() for r in holds_rows], indent=1) + "\n")
    claims = evaluate_claims(runs, ns, plain_mip)
    undecided = {k: sum(r.optimal_status == MIP_UNKNOWN for r in o["records"].values()) for k, o in oracles.items()}
    verdict, reasons = comparison_status(runs, undecided=undecided, fuel=fuel)
    files = sorted(str(p) for p in out.rglob("*") if p.is_file() and p.stat().st_mtime >= started - 1)
    return ComparisonReport(
        output=str(output), index=str(index),
        claims=tuple({"text": c.text, "holds": c.holds, "verdict": c.verdict, "evidence": c.evidence} for c in claims),
        runs=tuple({"label": r.label, "resolver": r.resolver, "n": r.n, "group": r.group, "set": r.set,
                    "configurations": r.configurations, "outcomes": dict(r.metrics["outcomes"])} for r in runs),
        undecided=undecided, verdict=verdict, reasons=tuple(reasons), files=tuple(files), context=context)
