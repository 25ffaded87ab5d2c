"""The paper's comparison of resolvers as a function: ``compare-resolvers``."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

from models.errors import OptionError

from checkers import limits
from checkers.api._common import CommandReport, _lattice, _path_input, _progress, _refusing_unknown_options, _sample, _whole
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

    Raises
    ------
    KeyError
        A run without ``metrics["outcomes"]`` (not a campaign's summary).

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
    return sorted({_whole(v, name, 1) for v in values})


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

    from checkers.atomic import check_distinct, check_output_dir
    from checkers.campaigns.executors import parse_scheduler_address
    from checkers.campaigns.store import check_store_path
    from checkers.report.fuel import fuel_loads

    started = time.time()  # the files the call writes are those changed since
    if output is None or str(output) == "":
        raise OptionError("{output:DIR} is required (the directory of the report)")
    for name, value in (("oracle", oracle), ("variants", variants), ("fuel_curve", fuel_curve),
                        ("robustness", robustness), ("mixed", mixed), ("holds", holds)):
        limits.flag(value, name=name)
    lat = _lattice(lattice)
    ns, large = _ns(n, "n", empty=False), _ns(large_n, "large_n", empty=True)
    _whole(fuel, "fuel", 1)
    _whole(min_len, "min_len", 1)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise OptionError(f"{{seed}} must be a whole number, not {seed!r}")
    samples = {name: _sample(value, name) for name, value in (
        ("slow_sample", slow_sample), ("large_sample", large_sample), ("fuel_sample", fuel_sample),
        ("p_sample", p_sample), ("robustness_sample", robustness_sample), ("holds_sample", holds_sample))}
    if workers is not None:
        _whole(workers, "workers", 1)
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
    plugins = tuple((spec, make_resolver(spec).name) for spec in ([plugin] if isinstance(plugin, str) else plugin))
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
    if store is not None:
        check_store_path(store, option="{store}")
    plan = _Plan(lattice=lat, ns=tuple(ns), large=tuple(large), fuel=fuel, min_len=min_len, seed=seed, samples=samples,
                 oracle=oracle, mip_sample=mip_sample, variants=variants, fuels=tuple(fuels), ps=ps, plugins=plugins,
                 robustness=robustness, mixed=mixed, holds_p=holds_prob, out=out, workers=workers,
                 scheduler=scheduler, store=store, show=_progress(progress),
                 notes=(note,) if isinstance(note, str) else tuple(note),
                 command=command if command is not None else _call_text(
                     dict(n=n, output=output, lattice=lattice, fuel=fuel, min_len=min_len)))
    return _report(plan, _campaigns(plan), started=started)


@dataclass(frozen=True)
class _Plan:
    """:func:`compare_resolvers`' options, checked and resolved: what its campaigns run."""

    lattice: Any
    ns: tuple[int, ...]
    large: tuple[int, ...]
    fuel: int
    min_len: int
    seed: int
    samples: dict[str, int | None]
    oracle: bool
    mip_sample: int
    variants: bool
    fuels: tuple[int, ...]
    ps: tuple[Any, ...] | None
    plugins: tuple[tuple[str, str], ...]
    robustness: bool
    mixed: bool
    holds_p: Any  # the holds section's delay probability; None: no holds section
    out: Path
    workers: int | None
    scheduler: str | None
    store: str | Path | None
    show: bool
    notes: tuple[str, ...]
    command: str


@dataclass(frozen=True)
class _Measured:
    """What :func:`_campaigns` measured, for the report."""

    runs: list[Any]
    oracles: dict[int, Any]
    plain_mip: dict[str, Any]
    robustness: list[dict[str, Any]]
    mixed: list[dict[str, Any]]
    holds: list[Any]


def _campaigns(plan: _Plan) -> _Measured:
    """Run every campaign of ``plan`` (the MIP oracle, the resolvers and variants, the fuel curves,
    the robustness, mixed-fleet and holds rows), one numbered progress step each."""
    from checkers.campaigns.executors import local_cores, make_executor
    from checkers.campaigns.store import ResultStore
    from checkers.report.compare import ROBUSTNESS_RESOLVERS, Spec, default_specs, oracle_records, plain_mip_seconds
    from checkers.report.holds import HOLD_VARIANTS

    ns, samples = list(plan.ns), plan.samples
    executor = make_executor(workers=plan.workers, scheduler=plan.scheduler, total=10**9)
    results = None
    try:
        if plan.store is not None:
            results = ResultStore(plan.store)
        plan.out.mkdir(parents=True, exist_ok=True)
    except BaseException:
        executor.close()
        if results is not None:
            results.close()
        raise
    specs = default_specs(ns, slow_sample=samples["slow_sample"], variants=plan.variants, large_ns=list(plan.large),
                          large_sample=samples["large_sample"])
    specs += [Spec(label=label, resolver=name, n=k, group="plugin") for k in ns for label, name in plan.plugins]
    # One numbered bar per step, so a newcomer sees how far the whole report is.
    steps = (len(ns) if plan.oracle else 0) + (len(ns) if plan.mip_sample > 0 else 0) + len(specs) \
        + (len(ns) if plan.fuels else 0) + (len(ns) * len(ROBUSTNESS_RESOLVERS) if plan.robustness else 0) \
        + (len(ns) if plan.mixed else 0) + (len(ns) * len(HOLD_VARIANTS) if plan.holds_p is not None else 0)
    step = iter(range(1, steps + 1))

    def label(text: str) -> str:
        return f"[{next(step)}/{steps}] {text}"

    measured = _Measured(runs=[], oracles={}, plain_mip={}, robustness=[], mixed=[], holds=[])
    lat, fuel, min_len, seed, show = plan.lattice, plan.fuel, plan.min_len, plan.seed, plan.show
    try:
        if plan.oracle:
            for k in ns:
                measured.oracles[k] = oracle_records(lat, k, fuel=fuel, min_len=min_len, sample=samples["slow_sample"],
                                                     seed=seed, workers=plan.workers or local_cores(), show=show,
                                                     desc=label(f"N={k} MIP oracle"))
        if plan.mip_sample > 0:
            for k in ns:
                measured.plain_mip[str(k)] = plain_mip_seconds(lat, k, fuel=fuel, min_len=min_len, k=plan.mip_sample,
                                                               seed=seed, show=show,
                                                               desc=label(f"N={k} plain MIP (timing)"))
        _resolver_runs(plan, specs, measured, executor=executor, store=results, label=label)
        _sections(plan, measured, label=label)
    finally:
        executor.close()
        if results is not None:
            results.close()
    return measured


def _resolver_runs(plan: _Plan, specs: list[Any], measured: _Measured, *, executor: Any, store: Any,
                   label: Any) -> None:
    """The campaign of each spec, and strategic's fuel curve (it plans within its fuel: flown again)."""
    from checkers.report.compare import run_spec, strategic_curve

    runs = measured.runs
    for spec in specs:
        runs.append(run_spec(spec, lattice=plan.lattice, fuel=plan.fuel, min_len=plan.min_len, seed=plan.seed,
                             out=plan.out, executor=executor, store=store,
                             oracle=measured.oracles.get(spec.n) if spec.group == "main" else None,
                             show=plan.show, fuels=plan.fuels if spec.group == "main" else (),
                             desc=label(f"N={spec.n} {spec.label}")))
    if plan.fuels:
        for i, run in enumerate(runs):
            if run.group == "main" and run.fuel_curve is None:  # fuel-dependent: strategic
                runs[i] = replace(run, fuel_curve=strategic_curve(
                    plan.lattice, run.n, fuels=plan.fuels, min_len=plan.min_len, sample=plan.samples["fuel_sample"],
                    seed=plan.seed, show=plan.show, desc=label(f"N={run.n} {run.label} fuel curve")))


def _sections(plan: _Plan, measured: _Measured, *, label: Any) -> None:
    """The opt-in rows: robustness, the mixed fleet, the holds."""
    from checkers.report.compare import ROBUSTNESS_RESOLVERS, robustness_row
    from checkers.report.holds import HOLD_VARIANTS, holds_row

    lat, fuel, min_len, seed = plan.lattice, plan.fuel, plan.min_len, plan.seed
    if plan.robustness:
        for k in plan.ns:
            for name in ROBUSTNESS_RESOLVERS:
                measured.robustness.append(robustness_row(
                    lat, name, k, fuel=fuel, min_len=min_len, sample=plan.samples["robustness_sample"],
                    seed=seed, show=plan.show, desc=label(f"N={k} {name} robustness")).as_dict())
    if plan.mixed:
        from checkers.report.compare import mixed_row

        for k in plan.ns:
            print(label(f"N={k} mixed equipage and one lost round (kernel)"), file=sys.stderr)
            measured.mixed.append(mixed_row(lat, k, fuel=fuel, min_len=min_len))
    if plan.holds_p is not None:
        sample = plan.samples["holds_sample"]
        for k in plan.ns:
            for text, name, rules, with_holds in HOLD_VARIANTS:
                if plan.show:
                    print(label(f"N={k} {text}"), file=sys.stderr)
                measured.holds.append(holds_row(
                    lat, text, name, rules, with_holds, k, fuel=fuel, min_len=min_len, sample=sample, seed=seed,
                    p=plan.holds_p, p_sample=200 if sample is None else min(200, sample)))


def _report(plan: _Plan, measured: _Measured, *, started: float) -> ComparisonReport:
    """Write the report of what was measured (index.md, summary.json, figures; the probability
    and holds sections) and judge the claims."""
    from resolvers.strategic import UNKNOWN as MIP_UNKNOWN

    from checkers.report.claims import evaluate_claims, render_report

    ns, out = list(plan.ns), plan.out
    context: dict[str, Any] = {
        "mixed": measured.mixed,
        "command": plan.command,
        "plain_mip": measured.plain_mip,
        "notes": list(plan.notes),
        "robustness": measured.robustness,
        "lattice": plan.lattice.spec, "fuel": plan.fuel, "min_len": plan.min_len, "n": ns, "large_n": list(plan.large),
        "note": "Compute times are wall-clock per configuration of the resolution alone (simulate engine), "
                "measured on whatever machine ran the command; only their ratios are meaningful.",
        "variants_note": "Variants and larger N are checked with the same campaign layer; the implicit runs without "
                         "look-ahead use the explicit-state engine (same results as the simulator, faster), so their "
                         "compute times are not comparable and are not reported.",
    }
    index = render_report(out, measured.runs, ns=ns, context=context)
    if plan.ps is not None:
        from checkers.report.compare import probability_section

        probability_section(out, index, plan.lattice, ns=ns, ps=plan.ps, fuel=plan.fuel, min_len=plan.min_len,
                            sample=plan.samples["p_sample"], seed=plan.seed, workers=plan.workers, show=plan.show)
    if measured.holds:
        import json

        from checkers.atomic import write_text
        from checkers.report.holds import holds_section

        holds_section(index, measured.holds)
        write_text(out / "holds.json", json.dumps([r.as_dict() for r in measured.holds], indent=1) + "\n")
    claims = evaluate_claims(measured.runs, ns, measured.plain_mip)
    undecided = {k: sum(r.optimal_status == MIP_UNKNOWN for r in o["records"].values())
                 for k, o in measured.oracles.items()}
    verdict, reasons = comparison_status(measured.runs, undecided=undecided, fuel=plan.fuel)
    files = sorted(str(p) for p in out.rglob("*") if p.is_file() and p.stat().st_mtime >= started - 1)
    return ComparisonReport(
        output=str(out), index=str(index),
        claims=tuple({"text": c.text, "holds": c.holds, "verdict": c.verdict, "evidence": c.evidence} for c in claims),
        runs=tuple({"label": r.label, "resolver": r.resolver, "n": r.n, "group": r.group, "set": r.set,
                    "configurations": r.configurations, "outcomes": dict(r.metrics["outcomes"])} for r in measured.runs),
        undecided=undecided, verdict=verdict, reasons=tuple(reasons), files=tuple(files), context=context)
