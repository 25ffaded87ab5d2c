"""The ``spin`` engine: the implicit rules in Promela, checked by SPIN, asked for by name.

A verdict engine.  It writes the model (:mod:`checkers.explore.spin.promela`: the initial
state a nondeterministic choice over every requested configuration), runs SPIN's two
checks (:mod:`checkers.explore.spin.runner`) in a temporary folder and reports:

* ``verdict``: ``violation`` if the safety check found an assertion violation (a loss of
  separation, or someone airborne after the fuel) or the livelock check a non-progress
  cycle; ``holds`` if both searched their whole state space and found nothing;
  ``unknown`` if a search was cut short (memory, depth) or a trail does not replay;
* ``traces``: one ``aam-trace/1`` document per trail (:mod:`checkers.explore.spin.trail`:
  the trail's configuration re-simulated, checked state by state against the trail);
* ``stats["spin"]``: SPIN's own figures per check (states stored, matched, transitions,
  memory, pan's time, compile time).

SPIN stops at its first error, so a violation comes with one counterexample per check,
not a tally (``Report.tally`` is ``None``); ``check-safety --engine explicit`` counts.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from checkers.engines.base import (
    HOLDS,
    UNKNOWN,
    VIOLATION,
    Engine,
    OnResult,
    ReadyTrace,
    Report,
    Request,
    margin_refusal,
    plugin_refusal,
    register,
)

__all__ = ["MAX_LISTED", "SpinEngine"]

#: A sample is written as one branch per configuration; past this many, use the whole space.
MAX_LISTED = 50_000


class SpinEngine(Engine):
    name = "spin"
    description = ("SPIN model checker on the implicit rules written in Promela (verdict only; with "
                   "--delays/--noncompliant the figures of SPEC §10; apt-get install spin)")
    automatic = False
    #: The disturbances of SPEC §10 the Promela model encodes (nondeterministic delays with a
    #: budget; a non-compliant aircraft, fixed or each in turn).
    disturbances = frozenset({"delay", "noncompliant"})

    def unavailable(self) -> str | None:
        from checkers.explore.spin.runner import spin_unavailable

        return spin_unavailable()

    def refuses(self, request: Request) -> str | None:
        from checkers.explore.spin.promela import NONE

        if (why := plugin_refusal(request, "Promela model")) is not None:
            return why
        if request.resolver_name != "implicit" or not hasattr(request.resolver, "rules"):
            return f"encodes the implicit resolver only, not {request.resolver_name!r}"
        if request.resolver.rules.lookahead != 1:
            return "the Promela model encodes lookahead = 1 only; rules with lookahead = 2 are not supported"
        if (why := margin_refusal(request, "Promela")) is not None:
            return why
        if request.records:
            return "answers whether a violation exists: no per-configuration records ({records})"
        if not request.local:
            return "runs SPIN on this machine: no {store}, {scheduler} or {workers}"
        if request.lattice.size >= NONE:
            return f"the Promela model holds a vertex in a byte: at most {NONE - 1} vertices, not {request.lattice.size}"
        if request.fuel >= NONE:
            return f"the Promela model holds the time in a byte: fuel at most {NONE - 1}, not {request.fuel}"
        if not request.exhaustive and request.total > MAX_LISTED:
            return f"a sample is written one branch per configuration: at most {MAX_LISTED:,}, not {request.total:,}"
        return None

    def run(self, request: Request, *, on_result: OnResult | None = None) -> Report:
        disturbance = request.disturbance
        if disturbance is not None:
            return _run_disturbed(request, disturbance)
        from checkers.explore.spin.promela import promela_model
        from checkers.explore.spin.runner import CHECKS, run_check
        from checkers.explore.spin.trail import (
            TrailMismatch,
            parse_trail,
            run_from_trail,
        )
        from checkers.traces.format import run_to_trace

        rules = request.resolver.rules
        model = promela_model(lattice=request.lattice, n=request.n, rules=rules, fuel=request.fuel,
                              min_len=request.min_len, indices=None if request.exhaustive else request.indices)
        checks: dict[str, dict] = {}
        traces: list[ReadyTrace] = []
        found: list[dict] = []
        problems: list[str] = []
        complete = True
        with tempfile.TemporaryDirectory(prefix="aam-spin-") as tmp:
            try:
                for check in CHECKS:
                    if request.progress:
                        print(f"check-safety: spin: {check} check of {model.configurations:,} configurations "
                              "(spin -a, gcc, pan) ...", file=sys.stderr)
                    result = run_check(model, check=check, workdir=Path(tmp) / check)
                    entry = {**result.stats.as_dict(), "error": result.error}
                    checks[check] = entry
                    if result.error is None:
                        continue
                    if result.trail_output is None:
                        problems.append(f"{check} check: pan reported {result.error!r} but wrote no trail")
                        continue
                    try:
                        run = run_from_trail(parse_trail(result.trail_output), lattice=request.lattice,
                                             space=request.space, rules=rules, fuel=request.fuel,
                                             error=result.error)
                    except TrailMismatch as exc:
                        problems.append(f"{check} check: {exc}")
                        continue
                    doc = run_to_trace(run, resolver=request.resolver_name, rules=request.resolver.describe(),
                                       min_len=request.min_len, options=request.resolver.options())
                    kind = doc["violation"]["kind"]
                    index = run.scenario.configuration.index
                    traces.append(ReadyTrace(kind, doc, index))
                    entry["counterexample"] = {"kind": kind, "index": index, "t": doc["violation"]["t"],
                                               "cycle_start": run.cycle_start, "steps": len(doc["steps"])}
                    found.append({"check": check, **entry["counterexample"]})
            except KeyboardInterrupt:
                complete = False
        cut = [c for c, e in checks.items() if not e["complete"] or not e["exhaustive"]]
        if problems:
            verdict = UNKNOWN
        elif found:
            verdict = VIOLATION
        elif cut or not complete or len(checks) < len(CHECKS):
            verdict = UNKNOWN
        else:
            verdict = HOLDS
        stats = {"spin": {"version": _version(), "configurations": model.configurations,
                          "model_lines": model.text.count("\n"), "checks": checks, "counterexamples": found,
                          "problems": problems}}
        return Report(None, None, {}, traces=traces, stats=stats, verdict=verdict, complete=complete)

    def stats_lines(self, request: Request, report: Report) -> list[str]:
        spin = report.stats.get("spin")
        if spin is None:
            return []
        lines = []
        for check, e in spin["checks"].items():
            what = e["error"] or _NOTHING[check]
            lines.append(
                f"  SPIN {check:<9}  {e['states_stored']:>10,}  states stored, {e['transitions']:,} transitions, "
                f"{e['memory_mb']:.1f} MiB, pan {e['pan_seconds']:.2f} s + compile {e['compile_seconds']:.1f} s: {what}"
                + ("" if e["exhaustive"] else " (bitstate: NOT exhaustive)")
            )
        for f in spin["counterexamples"]:
            extra = f", cycle back to t = {f['cycle_start']}" if f["cycle_start"] is not None else ""
            lines.append(f"  counterexample ({f['check']}): {f['kind']} in configuration {f['index']} at t = {f['t']}"
                         f"{extra} (SPIN's trail, replayed by the simulator)")
        for p in spin["problems"]:
            lines.append(f"  INCONSISTENT: {p}")
        return lines

    def headline(self, request: Request, report: Report) -> str | None:
        spin = report.stats.get("spin")
        if spin is None:
            return None
        found, problems = spin["counterexamples"], spin["problems"]
        cut = [c for c, e in spin["checks"].items() if not e["complete"] or not e["exhaustive"]]
        if problems:
            return "UNKNOWN: SPIN and the simulator disagree (a bug in one encoding): " + problems[0]
        if report.verdict == VIOLATION:
            kinds = ", ".join(f"{f['kind']} (configuration {f['index']})" for f in found)
            return f"VIOLATION (SPIN): {kinds}; SPIN stops at its first error per check, so this is not a count"
        if report.verdict == UNKNOWN:
            return ("UNKNOWN: SPIN's search was cut short (" + ", ".join(cut) + " check); see the warnings in --json"
                    if cut else "UNKNOWN: the SPIN run was interrupted")
        return (f"HOLDS (SPIN, exhaustive): no loss of separation, no fuel emergency within {request.fuel} steps and "
                f"no livelock (non-progress cycle) in any of the {spin['configurations']:,} configurations")


#: What a check that found nothing says.
_NOTHING = {"safety": "no assertion violation", "livelock": "no non-progress cycle"}


def _run_disturbed(request: Request, disturbance) -> Report:
    """SPEC §10 with SPIN: which configurations some schedule / non-compliant aircraft breaks
    (the counting search), one witness trace from pan's trail, the reference's canonical
    witnesses of the first violating configurations (:mod:`checkers.explore.spin.disturbed`)."""
    from checkers.explore.spin.disturbed import first_witnesses, spin_robustness
    from checkers.explore.spin.trail import TrailMismatch

    rules = request.resolver.rules
    if request.progress:
        print(f"check-safety: spin: {disturbance.as_dict()} over {request.total:,} configurations "
              "(spin -a, gcc, pan: a counting and a safety search) ...", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="aam-spin-") as tmp:
        found = spin_robustness(space=request.space, rules=rules, fuel=request.fuel, disturbance=disturbance,
                                indices=None if request.exhaustive else request.indices, workdir=Path(tmp))
    problems = list(found.problems)
    try:
        witnesses = first_witnesses(space=request.space, rules=rules, fuel=request.fuel, disturbance=disturbance,
                                    indices=found.indices, limit=max(request.max_violations, 1))
    except TrailMismatch as exc:
        problems.append(str(exc))
        witnesses = {}
    bad = found.not_robust
    verdict = UNKNOWN if problems else VIOLATION if bad else HOLDS
    traces, counterexamples = [], []
    if found.trace is not None:
        doc = found.trace
        traces.append(ReadyTrace(doc["violation"]["kind"], doc, doc["index"]))
        counterexamples.append({"check": "safety", "kind": doc["violation"]["kind"], "index": doc["index"],
                                "t": doc["violation"]["t"], "cycle_start": None, "steps": len(doc["steps"]),
                                "disturbance": doc["disturbance"]})
    stats = {"disturbance": disturbance.as_dict(), "robustness": found.robustness(),
             "spin": {"version": _version(), "configurations": found.configurations, "checks": found.stats,
                      "counterexamples": counterexamples, "problems": problems}}
    return Report(None, bad[0] if bad else None, {}, traces=traces, stats=stats, verdict=verdict,
                  witnesses=witnesses)


def _version() -> str | None:
    try:
        out = subprocess.run(["spin", "-V"], capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        return None
    return out or None


register(SpinEngine())
