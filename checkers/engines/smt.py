"""The ``smt`` engine: bounded model checking with Z3 (:mod:`proofs.bmc`), asked for by name.

A verdict engine: it reports events *within* ``depth`` steps (``options["depth"]``,
default the fuel): an ``unsat`` is a proof up to that depth, not a proof of safety
(docs/proofs.md).  ``options["smt_search"]``: ``"configurations"`` (one query per
configuration, the default) or ``"symbolic"`` (all configurations at once per depth, for
small depths; no sample).  Encodes the implicit resolver only.  ``Report.tally`` is
``None``; ``stats`` carries the SMT counts; each finding's run (the simulator's, checked
against the model) goes to ``Report.runs`` for the trace writer.  z3 is imported only here.
"""

from __future__ import annotations

from models.dynamics import FUEL_EMERGENCY, LIVELOCK, LOSS_OF_SEPARATION

from checkers.engines.base import (
    HOLDS,
    UNKNOWN,
    VIOLATION,
    Engine,
    OnResult,
    Report,
    Request,
    margin_refusal,
    plugin_refusal,
    register,
)
from checkers.interrupts import is_interrupt
from checkers.progress import progress

__all__ = ["SmtEngine", "SEARCHES"]

SEARCHES = ("configurations", "symbolic")


class SmtEngine(Engine):
    name = "smt"
    description = ("Z3 bounded model checking of the implicit rules up to --depth steps (verdict only); with "
                   "--delays/--noncompliant every run to the fuel, ~0.3-2.5 s per configuration at N = 2")
    automatic = False
    options = frozenset({"depth", "smt_search"})
    #: SPEC §10 with delay Booleans and a cardinality bound, or a non-compliance Boolean.
    disturbances = frozenset({"delay", "noncompliant"})

    def unavailable(self) -> str | None:
        try:
            import z3  # noqa: F401
        except ImportError:  # pragma: no cover - z3 is a declared dependency
            return "needs the Python package z3-solver"
        return None

    def refuses(self, request: Request) -> str | None:
        search = request.options.get("smt_search") or "configurations"
        if (why := plugin_refusal(request, "Z3 encoding")) is not None:
            return why
        if request.resolver_name != "implicit":
            return f"encodes the implicit resolver only, not {request.resolver_name!r}"
        if (why := margin_refusal(request, "SMT")) is not None:
            return why
        if search not in SEARCHES:
            return f"unknown search {search!r} (available: {', '.join(SEARCHES)})"
        if search == "symbolic" and not request.exhaustive:
            return "{smt_search} symbolic searches the whole space; it does not take {sample}"
        if request.records:
            return "answers whether a violation exists within the depth: no per-configuration records"
        if not request.local:
            return "runs in this process: no {store}, {scheduler} or {workers} (it has no campaign layer)"
        if request.disturbance is not None:
            if search != "configurations" or request.options.get("depth"):
                return ("under a disturbance it unrolls every run to the fuel, one configuration at a time: "
                        "no {depth}, no {smt_search} symbolic")
            if request.fuel > 40:
                return f"under a disturbance it unrolls {request.fuel} steps: at most 40 (a Z3 unrolling per step)"
        return None

    def run(self, request: Request, *, on_result: OnResult | None = None) -> Report:
        disturbance = request.disturbance
        if disturbance is not None:
            return _run_disturbed(request, disturbance)
        from proofs.bmc import INVALID_MOVE, bmc_configurations, bmc_symbolic

        kinds = (LOSS_OF_SEPARATION, LIVELOCK, INVALID_MOVE)
        rules = request.resolver.rules
        depth = request.options.get("depth") or request.fuel
        search = request.options.get("smt_search") or "configurations"
        space = request.space
        counts = {kind: 0 for kind in kinds}
        findings, unknown, solver_seconds, checked, complete = [], [], 0.0, 0, True
        if search == "symbolic":
            limit = max(request.max_violations, 1)
            try:
                result = bmc_symbolic(lattice=request.lattice, rules=rules, n=request.n, depth=depth,
                                      min_len=request.min_len, fuel=request.fuel, max_findings=limit)
            except BaseException as exc:  # Z3's own Ctrl-C included (checkers.interrupts): no depth is known decided
                if not is_interrupt(exc):
                    raise
                complete = False
            else:
                findings = list(result.findings)
                solver_seconds, checked = result.seconds, len(space)
                unknown = [f"depth {k}: {why}" for k, why in result.unknown]
        else:
            confs = (space.unrank(i) for i in request.indices)
            stream = bmc_configurations(lattice=request.lattice, rules=rules, configurations=confs, depth=depth,
                                        fuel=request.fuel)
            try:
                for _conf, finding, seconds in progress(stream, total=request.total, enabled=request.progress,
                                                        desc=f"N={request.n} smt"):
                    checked += 1
                    solver_seconds += seconds
                    if finding is not None:
                        findings.append(finding)
            except BaseException as exc:  # also ctypes.ArgumentError once interrupted (checkers.interrupts)
                if not is_interrupt(exc):
                    raise
                complete = False
        violations: dict[str, list[int]] = {}
        runs = {}
        for f in findings:
            counts[f.kind] += 1
            if f.run is not None:  # an invalid move has no run to draw (the simulator cannot fly it)
                violations.setdefault(f.kind, []).append(f.configuration.index)
                runs[f.configuration.index] = f.run
        stats = {
            "search": search,
            "depth": depth,
            "configurations": checked,
            "events_within_depth": counts,
            "findings": [{"kind": f.kind, "t": f.t, "index": f.configuration.index, "cycle_start": f.cycle_start}
                         for f in findings[:1000]],
            "unknown": unknown,
            "solver_seconds": solver_seconds,
        }
        verdict = VIOLATION if any(counts.values()) else UNKNOWN if unknown else HOLDS
        first = min((f.configuration.index for f in findings), default=None)
        return Report(None, first, violations, runs=runs, stats=stats, verdict=verdict, depth=depth, complete=complete)

    def stats_lines(self, request: Request, report: Report) -> list[str]:
        s = report.stats
        if "events_within_depth" not in s:  # under a disturbance: the robustness figures say it all
            return []
        c = s["events_within_depth"]
        set_text = None
        if s["search"] == "symbolic":
            set_text = (f"symbolic: all {request.space.count:,} at once, stops after {max(request.max_violations, 1)} "
                        "finding(s)" + ("" if report.complete else "; interrupted before the last depth"))
        lines = [f"  SMT search                {s['search']:>10}  (Z3, depth {s['depth']}"
                 + (f"; {set_text})" if set_text else ")")]
        lines += [
            f"  loss of separation        {c[LOSS_OF_SEPARATION]:>10,}  (first within {s['depth']} steps)",
            f"  livelock (lasso)          {c[LIVELOCK]:>10,}",
            f"  move off the lattice      {c['invalid_move']:>10,}",
            f"  solver time               {s['solver_seconds']:>10.2f} s",
        ]
        for f in s["findings"][:5]:
            lines.append(f"  found: {f['kind']} at t={f['t']} in configuration {f['index']}")
        for u in s["unknown"]:
            lines.append(f"  UNKNOWN {u}")
        return lines

    def headline(self, request: Request, report: Report) -> str | None:
        if report.depth is None or report.verdict is None:
            return None
        return _BOUNDED_HEADLINES[report.verdict].format(depth=report.depth)


#: The verdict of a bounded search (``Report.depth``): nothing is claimed beyond the depth.
_BOUNDED_HEADLINES = {
    VIOLATION: "VIOLATION within {depth} steps",
    UNKNOWN: "UNKNOWN: the solver could not decide every query",
    HOLDS: "HOLDS up to depth {depth}: no loss of separation, livelock or invalid move within {depth} steps "
           "in any configuration checked (bounded: says nothing beyond)",
}


def _run_disturbed(request: Request, disturbance) -> Report:
    """SPEC §10 by Z3 BMC (:class:`proofs.bmc.DisturbedBmc`), one configuration at a time.

    Every configuration is asked whether some schedule of at most ``K`` delays (or each
    non-compliant aircraft) leads to a loss of separation or a fuel emergency; the first
    ``max_violations`` non-robust ones of each kind are asked again for their canonical
    witness (fewest delays, then lexicographic), which the report's witnesses carry.  Every
    answer was re-flown by the reference (``ConformanceError`` otherwise).
    """
    from models.disturbance import Delays
    from proofs.bmc import DisturbedBmc, SolverUnknown

    budget = disturbance.budget if isinstance(disturbance, Delays) else 0
    bmc = DisturbedBmc(lattice=request.lattice, rules=request.resolver.rules, n=request.n, fuel=request.fuel,
                       budget=budget)
    space = request.space
    kinds = (LOSS_OF_SEPARATION, FUEL_EMERGENCY)
    counts = dict.fromkeys(kinds, 0)
    tried = set(disturbance.candidates(request.n)) if budget == 0 else set()
    by_aircraft = [(dict.fromkeys(kinds, 0) if i in tried else None) for i in range(request.n)] if tried else None
    witnesses: dict[str, list] = {}
    robust = checked = 0
    first, unknown, complete = None, [], True
    limit = max(request.max_violations, 1)
    try:
        for index in progress(request.indices, total=request.total, enabled=request.progress,
                              desc=f"N={request.n} smt {disturbance.as_dict()['kind']}"):
            conf = space.unrank(index)
            try:
                answer = bmc.answer(conf, disturbance)
            except SolverUnknown as exc:
                unknown.append(f"configuration {index}: {exc}")
                continue
            result = answer.result()
            checked += 1
            robust += result.robust
            if not result.robust and first is None:
                first = index
            wanted = [k for k in kinds if getattr(result, k) and len(witnesses.get(k, ())) < limit]
            if wanted and budget:  # the canonical witness, for the first few only (it costs more queries)
                result = bmc.delays(conf, canonical=True).result()
            for kind in kinds:
                counts[kind] += bool(getattr(result, kind))
                if kind in wanted:
                    witnesses.setdefault(kind, []).append(result)
            for i, outcome in enumerate(result.noncompliant or ()):
                if outcome in kinds:
                    by_aircraft[i][outcome] += 1
    except BaseException as exc:  # also ctypes.ArgumentError once interrupted (checkers.interrupts)
        if not is_interrupt(exc):
            raise
        complete = False
    robustness = {"configurations": checked, **counts, "robust": robust}
    if by_aircraft is not None:
        robustness["by_aircraft"] = by_aircraft
    stats = {"disturbance": disturbance.as_dict(), "robustness": robustness, "search": "configurations",
             "depth": request.fuel, "unknown": unknown, "solver_seconds": bmc.seconds}
    verdict = VIOLATION if checked > robust else UNKNOWN if unknown else HOLDS
    return Report(None, first, {}, stats=stats, verdict=verdict, complete=complete, witnesses=witnesses)


register(SmtEngine())
