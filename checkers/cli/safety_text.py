"""The readable summaries of ``check-safety``: text of a :class:`checkers.api.SafetyReport`.

Formatting only: every figure comes from the report (its ``to_dict()`` summary, and the
engine's own lines, :meth:`~checkers.api.SafetyReport.engine_lines`).  The robustness lines
(SPEC §10, §13) are those of the summary's ``disturbance`` and ``robustness`` keys.
"""

from __future__ import annotations

from typing import Any

from checkers.vocabulary import HOLDS, VIOLATION

__all__ = ["format_summary", "format_smc", "format_rows", "robust_lines", "robust_headline", "robust_interrupted",
           "disturbance_words"]

SAFE, LOSS_OF_SEPARATION, FUEL_EMERGENCY, LIVELOCK, LATE = "safe", "loss_of_separation", "fuel_emergency", "livelock", "late"


def format_smc(summary: dict) -> str:
    """The readable summary of an ``--smc`` run."""
    e = summary["estimate"]
    s = summary["smc"]
    lines = [
        f"check-safety --smc: {summary['resolver']} resolver on {summary['lattice']} ({summary['vertices']} vertices), "
        f"N={summary['n']}, fuel {summary['fuel']}, minimum plan length {summary['min_len']}",
        f"  space                {summary['space']:,} configurations",
        f"  samples              {e['samples']:>10,}  (independent uniform, seed {summary['seed']}, {s['chunks_flown']} "
        f"chunk(s) flown, {s['chunks_stored']} read from the store; {summary['engine']})",
    ]
    lines += _format_tally(summary)
    if summary.get("robustness") is not None:
        lines += robust_lines(summary)
    what = "not robust: " if summary.get("robustness") is not None else ""

    def interval(x) -> str:
        return "n/a" if x is None else f"[{x[0]:.6g}, {x[1]:.6g}]"

    if e["p_loss_of_separation"] is not None:
        lines.append(f"  P({what}LoS)            {e['p_loss_of_separation']:>10.6g}  {interval(e['interval'])} at "
                     f"confidence {e['confidence']}")
        lines.append(f"  P({what}FE)             {e['p_fuel_emergency']:>10.6g}  {interval(e['interval_fe'])}")
    lines.append(f"  method               {e['method']}")
    if "test" in e:
        t = e["test"]
        lines.append(f"  SPRT                 {t['hypothesis']}: {t['decision'].upper()} (indifference "
                     f"[{t['p0']:.6g}, {t['p1']:.6g}], log-likelihood ratio {t['llr']:.3f})")
    if "plain_samples" in e:
        plain = "n/a" if e["plain_samples"] is None else f"{e['plain_samples']:,}"
        lines.append(f"  relative error       {'reached' if e['reached'] else 'NOT reached within --max-samples'}; "
                     f"plain Monte Carlo would need about {plain} samples for the same guarantee")
    lines += _fuel_lines(summary)
    lines.append(f"  elapsed              {summary['elapsed_seconds']:>10.2f} s")
    if not summary["complete"]:
        lines.append("INTERRUPTED: the estimate covers the samples flown before the interrupt")
    elif s["mode"] == "max_p_los":
        lines.append({"holds": "HOLDS (SPRT accepted)", "violation": "VIOLATION (SPRT rejected)"}.get(
            summary["verdict"], "UNKNOWN: the SPRT did not decide within --max-samples"))
    elif summary["verdict"] == "violation":
        lines.append(f"VIOLATION: a sampled configuration violates; first at configuration {summary['first_violation']}")
    else:
        lines.append("HOLDS: no loss of separation and no fuel emergency in any configuration sampled")
    return "\n".join(lines)


def _fuel_lines(summary: dict) -> list[str]:
    note = summary.get("fuel_note")
    return [] if note is None else [f"  NOTE                 {note}"]


def _requested(summary: dict) -> int:
    """How many configurations the check was asked for: the sample's, or the space's."""
    return summary["sample"]["k"] if summary.get("sample") else summary.get("space", 0)


def format_summary(report: Any, summary: dict, sample: str) -> str:
    """The readable summary of one check: ``report`` (a :class:`~checkers.api.SafetyReport`), its
    ``summary`` as printed (``--json``'s), ``sample`` what was checked (``exhaustive``, ...)."""
    engine = report.engine_report  # the engine's own Report: its tally, verdict and completeness
    n = summary.get("configurations", 0)
    lines = [
        f"check-safety: {summary['resolver']} resolver on {summary['lattice']} ({summary['vertices']} vertices), "
        f"N={summary['n']}, fuel {summary['fuel']}, minimum plan length {summary['min_len']}",
        f"  configurations       {n:>10,}  ({sample})",
    ]
    if engine.tally is not None:
        lines += _format_tally(summary)
    lines.append(f"  elapsed              {summary['elapsed_seconds']:>10.2f} s")
    lines += _fuel_lines(summary)
    lines += report.engine_lines()
    robust = summary.get("robustness") is not None
    if robust:
        lines += robust_lines(summary)
    if summary.get("oracle"):
        lines += _format_oracle(summary["oracle"])
    if summary.get("traces"):
        lines.append(f"  traces written       {len(summary['traces']):>10}  ({summary['traces_dir']})")
    headline = report.engine_headline()
    if not engine.complete and robust:  # two passes, two counts: say both (robust_interrupted)
        lines.append(robust_interrupted(summary, _requested(summary)))
    elif not engine.complete and engine.verdict != VIOLATION:  # never HOLDS (nor UNKNOWN) for a partial run
        lines.append(f"INTERRUPTED: no violation in the {n:,} configurations checked before the interrupt; no verdict")
    elif robust:
        lines.append(robust_headline(summary, summary.get("first_violation")))
    elif headline is not None:  # the engine's own verdict line (bounded, exhaustive, cut short)
        lines.append(headline)
    elif engine.verdict == VIOLATION and engine.tally is None:
        lines.append(f"VIOLATION ({summary['engine']})")
    elif engine.verdict == VIOLATION:
        o = summary["outcomes"]
        first = summary.get("first_violation")
        lines.append(f"VIOLATION: {o[LOSS_OF_SEPARATION]:,} loss of separation, {o[FUEL_EMERGENCY]:,} fuel emergency"
                     + (f"; first at configuration {first}" if first is not None else ""))
    elif engine.verdict == HOLDS:
        lines.append("HOLDS: no loss of separation and no fuel emergency in any configuration checked")
    else:
        lines.append("UNKNOWN: the check was inconclusive")
    return "\n".join(lines)


def _format_tally(summary: dict) -> list[str]:
    o = summary["outcomes"]
    n = summary["configurations"]

    def pct(k: int) -> str:
        return f"{100 * k / n:8.3f} %" if n else ""

    ineff = summary["inefficiency"]
    return [
        f"  safe                 {o[SAFE]:>10,}  {pct(o[SAFE])}",
        f"  loss of separation   {o[LOSS_OF_SEPARATION]:>10,}  {pct(o[LOSS_OF_SEPARATION])}",
        f"  fuel emergency       {o[FUEL_EMERGENCY]:>10,}  {pct(o[FUEL_EMERGENCY])}"
        f"  (livelock {o[LIVELOCK]:,}, late {o[LATE]:,})",
        f"  mean inefficiency    {ineff:>10.4f}" if ineff is not None else "  mean inefficiency           n/a",
        f"  compute / config     {1000 * summary['compute_seconds_mean']:>10.3f} ms",
        *_margin_lines(summary),
    ]


def _margin_lines(summary: dict) -> list[str]:
    """``--margins`` / ``--min-distance`` lines of the readable summary."""
    lines = []
    if summary.get("min_distance_rule") is not None:
        lines.append(f"  min-distance rule    {summary['min_distance_rule']:>10.4f} edge  (closer is a loss of separation)")
    if "min_distance" in summary:
        md = summary["min_distance"]
        lines.append("  min distance (safe)         n/a" if md is None else
                     f"  min distance (safe)  {md:>10.4f} edge  (reached by {summary['min_distance_count']:,} safe "
                     "configurations)")
    return lines


def _format_oracle(o: dict) -> list[str]:
    s = o["statuses"]
    methods = ", ".join(f"{k} {v:,}" for k, v in o["methods"].items())
    lines = [
        f"  oracle optimum       {s['optimal']:>10,}  optimal, {s['infeasible']:,} infeasible, {s['unknown']:,} unknown"
        f"  ({methods}; MIP mean {1000 * o['mip_seconds_mean']:.1f} ms)",
    ]
    if o["compared"]:
        lines.append(
            f"  gap to optimum       {o['gap_mean']:>10.4f}  mean over {o['compared']:,} safe runs, max {o['gap_max']}, "
            f"ratio {o['ratio_mean']:.4f}, {o['at_optimum']:,} at the optimum"
        )
    return lines


def format_rows(summaries: list[dict]) -> str:
    s0 = summaries[0]
    lines = [f"check-safety: {s0['resolver']} resolver on {s0['lattice']} ({s0['vertices']} vertices), fuel {s0['fuel']}, "
             f"minimum plan length {s0['min_len']}" + ("" if s0["sample"] is None else f", samples of {s0['sample']['k']:,}"),
             f"  {'N':>3} {'configurations':>15} {'safe':>13} {'loss of separation':>19} {'fuel emergency':>15} "
             f"{'inefficiency':>12}  {'engine':<9} {'elapsed':>9}"]
    bad = []
    for s in summaries:
        o = s.get("outcomes")
        ineff = "n/a" if s.get("inefficiency") is None else f"{s['inefficiency']:.4f}"
        cells = (f"{o['safe']:>13,} {o['loss_of_separation']:>19,} {o['fuel_emergency']:>15,}" if o
                 else f"{'-':>13} {'-':>19} {'-':>15}")
        lines.append(f"  {s['n']:>3} {s.get('configurations', 0):>15,} {cells} {ineff:>12}  {s['engine']:<9} "
                     f"{s['elapsed_seconds']:>7.2f} s")
        r = s.get("robustness")
        if r is not None:
            lines.append(f"  {'':>3} {'':>15} not robust to {_disturbance_words(s['disturbance'])}: "
                         f"{r['loss_of_separation']:,} loss of separation, {r['fuel_emergency']:,} fuel emergency, "
                         f"{r['robust']:,} robust")
        if s["verdict"] != "holds":
            if r is not None:
                bad.append(f"N={s['n']}: {r['configurations'] - r['robust']:,} not robust")
                continue
            bad.append(f"N={s['n']}: " + (f"{o['loss_of_separation']:,} loss of separation, {o['fuel_emergency']:,} "
                                          f"fuel emergency" if o else s["verdict"]))
    lines.append("VIOLATION: " + "; ".join(bad) if bad
                 else "HOLDS: no loss of separation and no fuel emergency at any N checked")
    return "\n".join(lines)


def _disturbance_words(d: dict) -> str:
    if d["kind"] in ("lost", "equipage"):
        return disturbance_words(d)
    if d["kind"] == "delay":
        return f"{d['budget']} delay{'s' if d['budget'] > 1 else ''}"
    return "non-compliance" + ("" if d["aircraft"] == "any" else f" of aircraft {d['aircraft']}")


def _set_text(equipped: list[int]) -> str:
    return "{" + ", ".join(map(str, equipped)) + "}"


def disturbance_words(d: dict) -> str:
    """A disturbance (``stats["disturbance"]``) of SPEC §13 in words, for summaries."""
    if d["kind"] == "lost":
        return f"at most {d['budget']} lost round{'s' if d['budget'] > 1 else ''}"
    return "every mixed equipage (each non-empty proper equipped set)"


def _what(d: dict) -> str:
    """What the verdict line says the configurations are (not) robust to."""
    if d["kind"] == "delay":
        return f"{d['budget']} delay{'s' if d['budget'] > 1 else ''}"
    if d["kind"] == "lost":
        return f"{d['budget']} lost round{'s' if d['budget'] > 1 else ''}"
    if d["kind"] == "equipage":
        return "mixed equipage"
    return "one non-compliant aircraft" + ("" if d["aircraft"] == "any" else f" ({d['aircraft']})")


def robust_lines(stats: dict) -> list[str]:
    """The readable summary's lines of a summary's ``disturbance`` and ``robustness`` (SPEC §10, §13)."""
    d, r = stats["disturbance"], stats["robustness"]
    n = r["configurations"]

    def pct(k: int) -> str:
        return f"{100 * k / n:8.3f} %" if n else ""

    if d["kind"] == "delay":
        head = f"  under at most {d['budget']} delay{'s' if d['budget'] > 1 else ''} (worst case, SPEC §10):"
    elif d["kind"] in ("lost", "equipage"):
        head = f"  {disturbance_words(d)} (worst case, SPEC §13):"
    else:
        who = "each aircraft in turn" if d["aircraft"] == "any" else f"aircraft {d['aircraft']}"
        head = f"  with one non-compliant aircraft ({who}, SPEC §10):"
    lines = [head,
             f"    robust             {r['robust']:>10,}  {pct(r['robust'])}",
             f"    loss of separation {r[LOSS_OF_SEPARATION]:>10,}  {pct(r[LOSS_OF_SEPARATION])}",
             f"    fuel emergency     {r[FUEL_EMERGENCY]:>10,}  {pct(r[FUEL_EMERGENCY])}"]
    for i, x in enumerate(r.get("by_aircraft") or ()):
        if x is not None:
            lines.append(f"    aircraft {i} non-compliant: {x[LOSS_OF_SEPARATION]:,} loss of separation, "
                         f"{x[FUEL_EMERGENCY]:,} fuel emergency")
    for x in r.get("by_set") or ():
        lines.append(f"    equipped {_set_text(x['equipped'])}: {x[LOSS_OF_SEPARATION]:,} loss of separation, "
                     f"{x[FUEL_EMERGENCY]:,} fuel emergency")
    s = stats.get("robust_search")
    if s and d["kind"] != "equipage":  # mixed equipage flies one run per set: no branching search
        work = (f"{s['children']:,} children, {s['continuation_states']:,} continuation states"
                if s.get("path") == "vectorised" else f"{s['steps']:,} steps, {s['decisions']:,} decisions")
        lines.append(f"    search             {s['nodes']:>10,}  nodes, {work}, {s['search_seconds']:.2f} s "
                     f"({s.get('path', 'generic')} path)")
    return lines


def robust_interrupted(stats: dict, total: int) -> str:
    """The last line of an interrupted run under a disturbance: what each pass covered.

    The undisturbed pass (the table above it) and the robustness search run one after the
    other, so an interrupt leaves them at different counts: the line says both, and how
    many of the configurations searched are not robust, never "no violation" while the
    table shows losses (a configuration that fails undisturbed is not robust, its witness
    the empty schedule, once the search reaches it).
    """
    d, r = stats["disturbance"], stats["robustness"]
    what = _what(d)
    outcomes = stats.get("outcomes") or {}
    undisturbed = stats.get("configurations", 0)
    failed = outcomes.get(LOSS_OF_SEPARATION, 0) + outcomes.get(FUEL_EMERGENCY, 0)
    bad = r["configurations"] - r["robust"]
    return (f"INTERRUPTED: robustness to {what} checked for {r['configurations']:,} of {total:,} configurations "
            f"({bad:,} not robust); the undisturbed pass covered {undisturbed:,} ({failed:,} with a loss of "
            "separation or a fuel emergency); no verdict")


def robust_headline(stats: dict, first: int | None) -> str:
    """The verdict line under a disturbance."""
    d, r = stats["disturbance"], stats["robustness"]
    what = _what(d)
    bad = r["configurations"] - r["robust"]
    if bad:
        return (f"VIOLATION: {bad:,} of {r['configurations']:,} configurations are not robust to {what} "
                f"({r[LOSS_OF_SEPARATION]:,} loss of separation, {r[FUEL_EMERGENCY]:,} fuel emergency); "
                f"first at configuration {first}")
    return f"HOLDS: every configuration checked is robust to {what}"
