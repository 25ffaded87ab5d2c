"""Designing and comparing right-of-way tables: ``design-rules`` and ``diff-rules`` as functions."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from models.errors import OptionError

from checkers import limits
from checkers.api._common import (
    CommandReport,
    _lattice,
    _path_input,
    _progress,
    _refusing_unknown_options,
    _sample,
    _whole,
)
from checkers.vocabulary import HOLDS, VIOLATION

__all__ = ["DesignReport", "DiffReport", "design_rules", "diff_rules"]


# -- the checks both functions share ------------------------------------------------------------
# -- diff-rules ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class DiffReport(CommandReport):
    """What changed from rule set A to rule set B, configuration by configuration (``diff-rules``).

    ``document`` is the comparison as :meth:`checkers.design.diff.RuleDiff.to_json` gives it
    (counts per class, examples, inefficiency over the configurations both keep safe);
    ``traces`` the trace files written under ``traces_dir`` (one per broken configuration,
    at most ``max_traces``).  :meth:`to_dict` is ``diff-rules --json``, :meth:`text` its text.
    """

    document: dict[str, Any]
    traces: tuple[str, ...] = ()
    traces_dir: str | None = None

    @property
    def verdict(self) -> str:
        """``violation`` if some configuration broke (B violates where A was safe), else ``holds``."""
        return VIOLATION if self.document["broken"] else HOLDS

    def to_dict(self) -> dict[str, Any]:
        return {**self.document, "traces": list(self.traces)}

    def text(self) -> str:
        """What ``diff-rules`` prints without ``--json``."""
        doc = self.document
        ineff = doc["inefficiency"]
        lines = [
            f"diff-rules: {doc['a']} -> {doc['b']} on {doc['lattice']}, N = {doc['n']}, "
            f"{doc['configurations']:,} configurations",
            f"  fixed    {doc['fixed']:>10,}  (A violates, B safe)",
            f"  broken   {doc['broken']:>10,}  (A safe, B violates)",
            f"  changed  {doc['changed']:>10,}  (both violate, differently)",
            f"  same     {doc['same']:>10,}  (both violate identically)",
            f"  safe     {doc['both_safe']:>10,}  (both safe)",
        ]
        if ineff["a"] is not None:
            lines.append(f"  inefficiency over the {doc['both_safe']:,} both keep safe: A {ineff['a']:.4f}, "
                         f"B {ineff['b']:.4f} ({ineff['difference']:+.4f}); B flies longer in {ineff['b_longer']:,}, "
                         f"shorter in {ineff['b_shorter']:,}")
        for cls in ("broken", "fixed", "changed"):
            for ex in doc["examples"][cls]:
                lines.append(f"  {cls} example: configuration {ex['index']}: A {_side(ex['a'])}, B {_side(ex['b'])}")
        if self.traces:
            lines.append(f"  traces of broken configurations: {len(self.traces)} in {self.traces_dir}")
        return "\n".join(lines)


def _side(side: dict[str, Any]) -> str:
    los = side.get("los")
    if los is None:
        return str(side["outcome"])
    return f"loss of separation at t = {los['t']} (aircraft {los['aircraft'][0]} and {los['aircraft'][1]}, {los['kind']})"


def _rules(value: Any, name: str) -> Any:
    """A rule set option: ``default`` (the paper's table), a rules file, or a :class:`RightOfWay`."""
    from resolvers.rules import DEFAULT_RULES, RightOfWay, load_rules

    if isinstance(value, RightOfWay):
        return value
    if isinstance(value, (str, Path)):
        return DEFAULT_RULES if str(value) == "default" else load_rules(value)
    raise OptionError(f"{{{name}}} must be 'default', a rules file or a RightOfWay, not {type(value).__name__}")


@_refusing_unknown_options
def diff_rules(a: Any, b: Any, *, n: int, lattice: Any = "hex:2", fuel: int = 20, min_len: int = 4,
               examples: int = 5, traces: str | Path | None = None, max_traces: int = 20,
               progress: bool | None = None) -> DiffReport:
    """Fly every configuration of ``n`` aircraft under rule sets ``a`` and ``b`` and classify each:
    ``diff-rules`` as a function.

    Parameters
    ----------
    a, b : str, Path or RightOfWay
        The two rule sets: ``"default"`` (the paper's table), a rules file (TOML/JSON) or a table.
    n : int
        Number of aircraft (≥ 1).
    lattice : str, Path or Lattice, default "hex:2"
        ``hex:R``, ``para:WxH``, a JSON vertex file or a lattice.
    fuel, min_len : int
        Edges an aircraft may fly (default 20) and the minimum flight-plan length (default 4).
    examples : int, default 5
        Examples kept per class (fixed, broken, changed).
    traces : str or Path, optional
        A directory to write a replayable trace (under B) of each broken configuration into.
    max_traces : int, default 20
        At most this many traces.
    progress : bool, optional
        A progress bar on stderr (default: when stderr is a terminal).

    Returns
    -------
    DiffReport
        Its :meth:`~DiffReport.to_dict` is ``diff-rules --json``; ``verdict`` is ``violation``
        if some configuration broke.

    Raises
    ------
    OptionError
        An option out of range, or a ``traces`` directory that cannot be written (refused
        before the comparison runs: nothing is written).
    RulesError, LatticeError, ConfigurationError
        A rules file or lattice that does not load, an ``n`` too large for the lattice.

    Examples
    --------
    >>> from checkers import diff_rules
    >>> report = diff_rules("default", "default", n=2)  # doctest: +SKIP
    >>> report.to_dict()["both_safe"]  # doctest: +SKIP
    1050
    """
    from models.traffic import ConfigurationSpace
    from resolvers.implicit import ImplicitResolver

    from checkers.atomic import check_distinct, check_output_dir
    from checkers.design.diff import diff_rules as _diff
    from checkers.progress import progress_bar
    from checkers.traces.writer import write_counterexample

    rules_a, rules_b = _rules(a, "a"), _rules(b, "b")
    if rules_a.name == rules_b.name:
        # Both named alike (e.g. `default default`): tell them apart in the output.
        rules_a, rules_b = rules_a.with_(name=f"A:{rules_a.name}"), rules_b.with_(name=f"B:{rules_b.name}")
    for name, value, minimum in (("n", n, 1), ("fuel", fuel, 1), ("min_len", min_len, 1), ("examples", examples, 0),
                                 ("max_traces", max_traces, 1)):
        _whole(value, name, minimum)
    show = _progress(progress)
    lat = _lattice(lattice)
    traces_dir = None
    if traces is not None:
        traces_dir = Path(traces)
        check_output_dir(traces_dir, option="{traces}")  # before the (long) comparison runs
        check_distinct(outputs={"{traces}": traces_dir},
                       inputs={"{a}": _path_input(a), "{b}": _path_input(b), "{lattice}": _path_input(lattice)})
    total = len(ConfigurationSpace(lat, n, min_len=min_len))  # bad N: refused here
    bar = progress_bar(total=2 * total, enabled=show, desc=f"N={n} A and B")
    try:
        diff = _diff(rules_a, rules_b, lattice=lat, n=n, fuel=fuel, min_len=min_len, max_examples=examples,
                     max_broken=max_traces if traces_dir else 0, on_finished=bar.update)
    finally:
        bar.close()
    written: list[str] = []
    if traces_dir is not None and diff.broken_results:
        traces_dir.mkdir(parents=True, exist_ok=True)
        resolver = ImplicitResolver(rules=rules_b)
        for result in diff.broken_results:  # the one counterexample writer (re-simulates under B)
            assert result.violation is not None  # broken: B violates
            path = write_counterexample(traces_dir, kind=result.violation, configuration=result.configuration,
                                        lattice=lat, resolver=resolver, resolver_name="implicit",
                                        fuel=fuel, min_len=min_len)
            written.append(str(path))
    return DiffReport(document=diff.to_json(), traces=tuple(written),
                      traces_dir=None if traces_dir is None else str(traces_dir))


# -- design-rules -------------------------------------------------------------------------------
@dataclass(frozen=True)
class DesignReport(CommandReport):
    """The ranking of a space of right-of-way tables (``design-rules``), or the space's size
    (``show_space=True``).

    ``result`` is the search (:class:`checkers.design.search.SearchResult`, ``None`` for
    ``show_space``), ``out`` the directory written, ``files`` the files written into it,
    ``space_sizes`` the candidates per block and ``distinct`` the distinct tables of the
    space.  :meth:`to_dict` is ``design-rules --json``, :meth:`text` its text.
    """

    space: str
    space_sizes: dict[str, int]
    distinct: int
    result: Any = None
    out: str | None = None
    files: tuple[str, ...] = ()

    @property
    def verdict(self) -> str:
        """``holds`` if the best table has no violation at any N evaluated (including the last),
        else ``violation`` (also when no candidate survived the proof); ``holds`` for ``show_space``."""
        if self.result is None:
            return HOLDS
        best, last = self.result.best, self.result.ns[-1]
        if best is None:
            return VIOLATION
        clean = all(e.violations == 0 for e in best.evaluations.values()) and last in best.evaluations
        return HOLDS if clean else VIOLATION

    def to_dict(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"space": self.space, "blocks": dict(self.space_sizes), "distinct": self.distinct}
        res = self.result
        if res is None:
            return doc
        robust, mixing = res.most_robust(), res.best_mixing()
        return {
            **doc,
            "lattice": res.lattice.spec, "n": list(res.ns), "fuel": res.fuel, "min_len": res.min_len,
            "keep": list(res.keep),
            "candidates": len(res.ranked), "pruned": sum(r.pruned for r in res.ranked),
            "evaluated": {str(n): len(res.reached(n)) for n in res.ns},
            "configurations": {str(n): k for n, k in sorted(res.configurations.items())},
            "from_store": res.from_store, "seconds": res.seconds,
            "best": _candidate(res.best),
            "best_at": {str(n): _candidate(res.best_at(n)) for n in res.ns},
            "most_robust": _candidate(robust[0]) if robust else None,
            "best_mixing": _candidate(mixing[0]) if mixing else None,
            "verdict": self.verdict, "out": self.out, "files": list(self.files),
        }

    def text(self) -> str:
        """What ``design-rules`` prints."""
        from checkers.design.output import fmt_evaluation, fmt_mixing, fmt_robustness

        res = self.result
        if res is None:
            return "\n".join([*(f"{block}: {k}" for block, k in self.space_sizes.items()),
                              f"distinct tables: {self.distinct}"])
        ns, best = res.ns, res.best
        last = ns[-1]
        lines = [f"design-rules: {len(res.ranked)} candidates, {sum(r.pruned for r in res.ranked)} pruned by the "
                 f"pairwise proof, {len(res.reached(last))} evaluated at N = {last}; {res.seconds:.0f} s; "
                 f"wrote {self.out}/index.md"]
        if best is None:
            return "\n".join([*lines, "design-rules: no candidate survived the pairwise proof"])
        cells = ", ".join(f"N = {n}: {fmt_evaluation(best.evaluations.get(n))}" for n in ns)
        lines.append(f"best: {best.candidate.name} ({best.candidate.label}); {cells} "
                     "(losses / fuel emergencies / inefficiency)")
        for n in ns:
            b = res.best_at(n)
            if b is not None and b is not best:
                lines.append(f"fewest violations at N = {n}: {b.candidate.name} ({b.candidate.label}); "
                             f"{fmt_evaluation(b.evaluations[n])}")
        robust = res.most_robust()
        if robust:
            top = robust[0]
            figures = ", ".join(f"N = {n}: {fmt_robustness(top.robustness[n])}" for n in sorted(top.robustness))
            lines.append(f"most delay-robust: {top.candidate.name} ({top.candidate.label}); not robust to one delay "
                         f"{figures}; undisturbed "
                         + ", ".join(f"N = {n}: {fmt_evaluation(top.evaluations.get(n))}" for n in ns))
        mixing = res.best_mixing()
        if mixing:
            top = mixing[0]
            figures = ", ".join(f"N = {n}: {fmt_mixing(top.mixing[n])}" for n in sorted(top.mixing))
            lines.append(f"best mixing: {top.candidate.name} ({top.candidate.label}); fail mixed {figures}")
        return "\n".join(lines)


def _candidate(r: Any) -> dict[str, Any] | None:
    """A ranked candidate's figures for :meth:`DesignReport.to_dict` (its full record is in candidates.jsonl)."""
    if r is None:
        return None
    return {"name": r.candidate.name, "label": r.candidate.label, "proof": r.proof["status"],
            "evaluations": {str(n): e.to_json() for n, e in sorted(r.evaluations.items())},
            "robustness": {str(n): e.to_json() for n, e in sorted(r.robustness.items())},
            "mixing": {str(n): e.to_json() for n, e in sorted(r.mixing.items())}}


def _space(space: Any) -> Any:
    """The rule space option: ``None`` (the built-in default), ``builtin:NAME`` or a TOML/JSON file."""
    from checkers.design.space import RuleSpace, builtin_space, default_space, load_space

    if space is None:
        return default_space()
    if isinstance(space, RuleSpace):
        return space
    if isinstance(space, (str, Path)):
        text = str(space)
        return builtin_space(text.split(":", 1)[1]) if text.startswith("builtin:") else load_space(text)
    raise OptionError(f"{{space}} must be a space file, builtin:NAME or a RuleSpace, not {type(space).__name__}")


@_refusing_unknown_options
def design_rules(*, n: int | Sequence[int] = (3, 4), out: str | Path | None = None, space: Any = None,
                 store: str | Path | None = None, keep: int | Sequence[int] = (200, 25), lattice: Any = "hex:2",
                 fuel: int = 20, min_len: int = 4, proof_timeout: int = 60, generic_max_n: int = 4,
                 robustness: bool = False, mixing: bool = False, robustness_sample: int | None = 500, seed: int = 0,
                 limit: int | None = None, show_space: bool = False, progress: bool | None = None,
                 quiet: bool = False) -> DesignReport:
    """Search a space of right-of-way tables for the safest, most efficient one: ``design-rules``
    as a function.

    Every candidate is first put to the Z3 pairwise proof (a refuted one is pruned); the
    survivors are evaluated exhaustively at the smallest N, and the ``keep`` best there go on
    to the next N.  The ranking, figures and best tables are written into ``out``
    (``index.md``, ``pareto.png``, ``candidates.jsonl``, ``best-K.toml``), all renamed into
    place together once written.

    Parameters
    ----------
    n : int or sequence of int, default (3, 4)
        Numbers of aircraft (each ≥ 2), evaluated in increasing order.
    out : str or Path
        The output directory (created if missing); required unless ``show_space``.
    space : str, Path or RuleSpace, optional
        A rule space file (TOML/JSON), ``builtin:robustness``, ``builtin:holds``; default the built-in space.
    store : str or Path, optional
        An SQLite cache of proofs and evaluations: a rerun resumes from it.
    keep : int or sequence of int, default (200, 25)
        At most K candidates advance from each N to the next, one K per step (the last repeats).
    lattice : str, Path or Lattice, default "hex:2"
    fuel, min_len : int
        Edges an aircraft may fly (default 20), the minimum flight-plan length (default 4).
    proof_timeout : int, default 60
        Seconds per Z3 obligation (unknown is recorded, never pruned).
    generic_max_n : int, default 4
        Tables no fast engine runs (no-following) are evaluated up to this N only.
    robustness, mixing : bool
        Also count the configurations not robust to one delay / failing under some mix.
    robustness_sample : int or None, default 500
        Configurations per table and N for ``robustness`` (``None``: every one).
    seed : int, default 0
        Seed of the ``robustness`` sample.
    limit : int, optional
        Only the first K candidates of the space.
    show_space : bool
        Only the space's blocks and size: no search, nothing written.
    progress : bool, optional
        Progress bars on stderr (default: when stderr is a terminal); ``quiet=True`` is ``progress=False``.

    Returns
    -------
    DesignReport
        Its :meth:`~DesignReport.to_dict` is ``design-rules --json``; ``verdict`` is ``holds``
        if the best table has no violation at any N evaluated.

    Raises
    ------
    OptionError
        An option out of range, no ``out``, an ``out`` or ``store`` that cannot be written
        (refused before the search: nothing is written).
    RulesError, LatticeError, ConfigurationError
        A space file or lattice that does not load, an N too large for the lattice.

    Examples
    --------
    >>> from checkers import design_rules
    >>> design_rules(show_space=True, space="builtin:robustness").distinct
    91
    >>> report = design_rules(n=[2], out="design", limit=2)  # doctest: +SKIP
    """
    from models.traffic import ConfigurationSpace

    from checkers.atomic import check_distinct, check_output_dir, check_output_file
    from checkers.design.output import write_outputs
    from checkers.design.search import DesignStore, run_search
    from checkers.design.space import LimitedSpace

    rule_space = _space(space)
    if limits.flag(show_space, name="show_space"):
        return DesignReport(space=rule_space.name, space_sizes=rule_space.size_by_block(),
                            distinct=len(rule_space.candidates()))
    if out is None or str(out) == "":
        raise OptionError("{out:DIR} is required (where the ranking is written)")
    ns = sorted(set([n] if isinstance(n, int) else list(n)))
    keeps = [keep] if isinstance(keep, int) else list(keep)
    for name, values, minimum in (("n", ns, 2), ("keep", keeps, 1)):
        if not values:
            raise OptionError(f"{{{name}}} needs at least one value")
        for value in values:
            _whole(value, name, minimum)
    for name, value, minimum in (("fuel", fuel, 1), ("min_len", min_len, 1), ("proof_timeout", proof_timeout, 1),
                                 ("generic_max_n", generic_max_n, 1)):
        _whole(value, name, minimum)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise OptionError(f"{{seed}} must be a whole number, not {limits.brief(seed)}")
    robustness_sample = _sample(robustness_sample, "robustness_sample")
    if limit is not None:
        _whole(limit, "limit", 0)
    for name, flag in (("robustness", robustness), ("mixing", mixing), ("quiet", quiet)):
        limits.flag(flag, name=name)
    show = _progress(progress) and not quiet
    # Refused now, not after half an hour of search: /proc/x, a file, a folder that takes no files.
    out_dir = Path(out)
    check_output_dir(out_dir, option="{out}")
    if store:
        check_output_file(store, option="{store}")
    check_distinct(outputs={"{out}": out_dir, "{store}": store or None},
                   inputs={"{space}": _path_input(space), "{lattice}": _path_input(lattice)})
    lat = _lattice(lattice)
    for k in ns:
        ConfigurationSpace(lat, k, min_len=min_len)  # N too large for the lattice: refused now
    keeps += [keeps[-1]] * max(0, len(ns) - 1 - len(keeps))
    searched = rule_space if limit is None else LimitedSpace(rule_space, rule_space.candidates()[:limit])
    design_store = DesignStore(store) if store else None
    try:
        result = run_search(searched, lattice=lat, ns=ns, fuel=fuel, min_len=min_len, keep=keeps[: len(ns) - 1],
                            store=design_store, progress=show, proof_timeout=float(proof_timeout),
                            generic_max_n=generic_max_n, robustness=robustness, robustness_sample=robustness_sample,
                            robustness_seed=seed, mixing=mixing)
    finally:
        if design_store:
            design_store.close()
    written = write_outputs(result, out_dir)
    return DesignReport(space=rule_space.name, space_sizes=searched.size_by_block(),
                        distinct=len(searched.candidates()), result=result, out=str(out_dir),
                        files=tuple(str(p) for p in written))
