"""``check-safety``: check every traffic configuration for loss of separation and fuel emergency."""

from __future__ import annotations

import json
import sys
from dataclasses import fields

from models.dynamics import FUEL_EMERGENCY, LATE, LIVELOCK, LOSS_OF_SEPARATION, SAFE
from models.errors import OptionError
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.plugin import RECHECK_ONE_IN
from resolvers.registry import RESOLVERS

from checkers.api import SafetyOptions, disturbance_from, record_json, run_safety
from checkers.api.safety import equipped_list
from checkers.cli import FLAGS
from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INCONCLUSIVE,
    EXIT_INTERRUPTED,
    EXIT_VIOLATION,
    FUEL_HELP,
    Parser,
    emit,
    entry_point,
    fuel_value,
    nonnegative_int,
    positive_float,
    positive_int,
)
from checkers.engines import ENGINES, HOLDS, UNKNOWN, VIOLATION, load_builtin
from checkers.limits import check_delays
from checkers.progress import show_progress
from checkers.vocabulary import spell

__all__ = ["main", "build_parser", "record_json"]

DESCRIPTION = """\
Check every traffic configuration of N aircraft on a lattice airspace for loss of
separation and fuel emergency, under one conflict resolver (SPEC §2-§8).

Each configuration is flown from t = 0 (one edge per step, no holds) until every aircraft
has landed, two lose separation (same vertex, or a swap along an edge), or the fuel runs
out.  Fuel emergencies are split into livelock (the collective state repeats) and late.

With --delays K or --noncompliant, each configuration is also checked in an imperfect
world (SPEC §10): under every schedule of at most K delays (an aircraft a step late, the
worst case), or with one aircraft ignoring its resolver.  The verdict is then about
robustness; the undisturbed outcomes are still reported.
"""

EPILOG = """\
exit status: 0 no violation, 1 a loss of separation or fuel emergency was found (with
--delays/--noncompliant/--lost-messages/--equipped mixed: some configuration is not robust; with --smc --max-p-los: 0 accepted,
1 rejected, 3 undecided),
2 usage or input error, 3 inconclusive: an engine answered unknown (--engine smt: Z3), or a
run contradicts the proven optimum (--oracle: a bug), 130 interrupted.

examples:
  check-safety --n 3
  check-safety --n 4 --json --results n4.jsonl --traces traces/
  check-safety --n 6 --sample 2000 --seed 1
  check-safety --n 3 --rules my-rules.toml --lattice para:5x4
  check-safety --n 5 --store n5.sqlite          # kill it and run it again: it resumes
  check-safety --n 6 --delays 1 --store n6-delays.sqlite   # robustness, resumable too
  check-safety --n 6 --scheduler tcp://127.0.0.1:8786
  check-safety --n 4 --margins --json            # min_distance: how close the safe ones come (edges)
  check-safety --n 4 --min-distance 0.87        # closer than 0.87 edge is a loss of separation
  check-safety --n 2 --delays 1 --traces witnesses/   # which configurations one delay breaks
  check-safety --n 3 --noncompliant any --json
  check-safety --n 2 --equipped mixed            # SPEC §13: one of two equipped, 210 of 1,050 lose separation
  check-safety --n 2 --resolver collaborative --lost-messages 1   # 234 of 1,050 not robust to one lost round
  check-safety --lattice hex:8 --n 40 --fuel 60 --smc --epsilon 0.01 --confidence 0.99   # docs/smc.md
  check-safety --n 6 --smc --max-p-los 0.01     # Wald's SPRT: exit 1, rejected
"""


def build_parser() -> Parser:
    import argparse

    p = Parser(
        prog="check-safety",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--n", type=n_values, default=(3,), metavar="N",
                   help="number of aircraft (default 3); a range 2-12 or a comma list 3,5,7 checks each N in turn: "
                   "one row per N, with --json a JSON list of summaries")
    p.add_argument(
        "--lattice",
        default="hex:2",
        metavar="SPEC",
        help="hex:R, para:WxH or a JSON vertex file (default hex:2, the paper's 19 vertices)",
    )
    p.add_argument(
        "--resolver",
        default="implicit",
        metavar="NAME",
        help=f"conflict resolver: {', '.join(sorted(RESOLVERS))} (default implicit), or a plug-in (SPEC §12, "
             "docs/plugins.md): module:Class, path/to/file.py:Class or a name in the entry-point group "
             f"aam_verify.resolvers. A plug-in runs on the explicit and simulate engines (auto picks explicit; "
             f"kernel, smt and spin refuse it); it is asked once per distinct state, and one state in "
             f"{RECHECK_ONE_IN} (a fixed sample: those whose key hashes to 0 mod {RECHECK_ONE_IN}) is asked twice. "
             "A plug-in error (a move off the lattice, a missing or extra aircraft, a bad value, an exception in "
             "decide, two answers for one state) is one line, exit 2",
    )
    p.add_argument("--rules", metavar="FILE", help="right-of-way rules file (TOML or JSON) for the implicit resolver")
    p.add_argument(
        "--holds", action="store_true",
        help="holds (hover, SPEC §11) for the collaborative resolvers (a hold is every aircraft's last option) and "
             "the strategic MIP (waiting arcs); the implicit rules hold by their rules file's key hold = "
             "\"fallback\" or \"give_way\" (default off; with the implicit resolver: exit 2)",
    )
    p.add_argument("--fuel", type=fuel_value, default=20, metavar="F",
                   help=FUEL_HELP + " (SPEC §3).  The default is meaningless on a lattice whose diameter exceeds it "
                        "(hex:11 and larger): plans longer than the fuel cannot land even alone, and the summary "
                        "says so (fuel_note)")
    p.add_argument(
        "--min-len", type=positive_int, default=4, metavar="L", help="minimum flight-plan length in edges (default 4)"
    )
    load_builtin()
    from checkers.engines.base import EXPLORER_MAX_CONFIGURATIONS
    from checkers.engines.kernel import SMALL as KERNEL_FROM

    p.add_argument(
        "--engine",
        default="auto",
        metavar="NAME",
        help="how to check: "
        + "; ".join(f"{name}: {e.description}" for name, e in ENGINES.items())
        + "; or auto (default): the first of "
        + ", ".join(name for name, e in ENGINES.items() if e.automatic)
        + f" that can run the check and suits it (the compiled kernel for the implicit rules from {KERNEL_FROM:,} "
        "configurations on; the vectorised explorer for a resolver that has it, locally, without --store, up to "
        f"{EXPLORER_MAX_CONFIGURATIONS:,} configurations; else simulate).  auto prints its "
        "choice and why it skipped the others on stderr (engine_choice in --json)",
    )
    p.add_argument(
        "--depth",
        type=positive_int,
        metavar="K",
        help="with --engine smt: bounded model checking with Z3 up to K steps (default: the fuel)",
    )
    p.add_argument(
        "--smt-search",
        choices=("configurations", "symbolic"),
        default=None,
        help="with --engine smt: one query per configuration (configurations, the default), or all "
        "configurations at once per depth (symbolic, for small depths)",
    )
    p.add_argument(
        "--delays", type=integer_or_text, default=None, metavar="K",
        help="worst case under every schedule of at most K delays (1 <= K <= N x fuel; a delayed aircraft stays on its vertex for "
        "one step, SPEC §10): exit 1 if some configuration is not robust.  --json adds 'disturbance' and "
        "'robustness'; --results records add each configuration's canonical 'witness' schedules; --traces writes "
        "witness traces (the explicit-state explorer branches on every delay)",
    )
    p.add_argument(
        "--noncompliant", type=integer_or_text, default=None, metavar="any|I",
        help="one non-compliant aircraft (it flies its nominal moves whatever its resolver decides, SPEC §10): "
        "each aircraft in turn (any) or aircraft I; exit 1 if some configuration is not robust.  --results records "
        "add one outcome per aircraft ('noncompliant')",
    )
    p.add_argument(
        "--equipped", type=equipped_value, default=None, metavar="LIST|mixed",
        help="a mixed fleet (SPEC §13): the aircraft in LIST (indices in priority order, such as 0,2) negotiate "
        "(collaborative round), the others follow the implicit rules, taking part in the round with their nominal "
        "move only.  mixed: every non-empty proper subset in turn, exit 1 if some configuration fails under some "
        "set (--json 'robustness' with 'by_set', one entry per set in bit-mask order: set m holds aircraft k when "
        "bit k of m is set, m = 1 .. 2^N - 2; the undisturbed 'outcomes' are those of the fleet with nobody "
        "equipped).  With --resolver implicit (the default) or collaborative, the same result; a LIST naming "
        "every aircraft is the collaborative resolver.  --rules sets the implicit rules of the unequipped",
    )
    p.add_argument(
        "--lost-messages", type=integer_or_text, default=None, metavar="K",
        help="worst case under every schedule of at most K lost coordination rounds (SPEC §13: an equipped "
        "aircraft that loses its round decides, and is treated, as unequipped for that step); with --resolver "
        "collaborative (everyone equipped) or --equipped LIST.  Same shape as --delays: exit 1 if some "
        "configuration is not robust, 'robustness', record 'witness', witness traces.  Not with --delays or "
        "--noncompliant (SPEC §13 defines no schedule of both)",
    )
    p.add_argument("--json", action="store_true", help="print only the JSON summary on stdout")
    p.add_argument("--results", metavar="FILE.jsonl", help="write one JSON record per configuration")
    p.add_argument("--traces", metavar="DIR", help="write counterexample traces (aam-trace/1) into DIR")
    p.add_argument(
        "--max-traces",
        type=nonnegative_int,
        default=None,
        metavar="K",
        help="with --traces: traces per violation kind (loss_of_separation, livelock, fuel_emergency); default 5",
    )
    p.add_argument("--sample", type=positive_int, metavar="K", help="check K configurations drawn without replacement")
    p.add_argument("--seed", type=int, default=None, metavar="S", help="seed of --sample (default 0)")
    p.add_argument(
        "--workers", type=positive_int, metavar="K", help="local worker processes (default: every local core)"
    )
    p.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler instead of local cores"
    )
    p.add_argument(
        "--store", metavar="FILE",
        help="SQLite file the results are written to as they arrive, chunk by chunk; rerun with the same options to "
             "resume (finished chunks are not recomputed, even after a kill).  The kernel's summaries keep per chunk "
             "its tally and its violations' indices, packed (about the kernel's speed); per-configuration records "
             "are kept only with --results/--oracle, and a store kept without them refuses a resume that asks for "
             "them.  "
             "With --delays/--noncompliant each chunk also keeps its robustness figures and its non-robust "
             "configurations (summaries only: no --results)",
    )
    p.add_argument(
        "--all-priorities",
        action="store_true",
        help="check every priority order the aircraft might have agreed on (explicit-state explorer); "
        "report which orders fail",
    )
    p.add_argument(
        "--oracle",
        action="store_true",
        help="also compute the strategic optimum of every configuration (SPEC §7) and each run's gap to it",
    )
    p.add_argument(
        "--solver", default=None, choices=("cbc", "highs"),
        help="MIP solver of the strategic resolver and --oracle (default cbc)",
    )
    p.add_argument(
        "--time-limit", type=positive_float, default=None, metavar="S",
        help="with the strategic resolver or --oracle: seconds per MIP solve; a solve stopped by it is "
        "reported as unknown (default 60)",
    )
    p.add_argument(
        "--margins", action="store_true",
        help="measure continuous separation margins: each --results record gets min_distance (the closest two "
        "airborne aircraft came along their straight segments, in edge lengths) and the summary the smallest over "
        "the safe configurations (min_distance, min_distance_count).  Opt-in because it costs the compiled kernel "
        "10-46%% more time, the simulator about 40%% (bench/bench_margins.py); see docs/margins.md",
    )
    p.add_argument(
        "--min-distance", type=min_distance_value, default=None, metavar="D",
        help="also count as a loss of separation two aircraft closer than D edge lengths (0 < D <= 1) along their "
        "segments, although lattice-separated (los.kind \"distance\"); lattice separation alone guarantees 1/2 "
        "(prove-margin).  Works without --margins; the SMT and SPIN engines refuse it",
    )
    _smc_arguments(p)
    prog = p.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show progress")
    prog.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")
    return p


def _smc_arguments(p) -> None:
    """The ``--smc`` options (docs/smc.md); their values are checked by :func:`checkers.smc.run.smc_options`."""
    from checkers.smc.run import DEFAULT_MAX_SAMPLES
    from checkers.smc.sampler import CHUNK

    g = p.add_argument_group(
        "statistical model checking (--smc, docs/smc.md)",
        f"independent uniform configurations of the whole space (any size), drawn in chunks of {CHUNK:,} seeded "
        "by --seed S and the chunk number, so the figures do not depend on the number of workers (--scheduler, "
        "--store resumes).  Exit status: with --epsilon or --relative-error 1 if a sampled configuration violates, "
        "else 0; with --max-p-los 0 accepted, 1 rejected, 3 undecided within --max-samples.  --json adds 'estimate'")
    g.add_argument("--smc", action="store_true", help="statistical model checking with one of the three modes below")
    g.add_argument("--confidence", metavar="C", default=None,
                   help="confidence of every --smc mode, 0 < C < 1 (default 0.95); the SPRT's alpha = beta = 1 - C")
    g.add_argument("--epsilon", metavar="E", default=None,
                   help="intervals of half-width E (0 < E < 1) for P(LoS) and P(FE), each with coverage >= C, from "
                        "the Okamoto (Chernoff-Hoeffding) sample size ceil(ln(2/(1-C)) / (2 E^2)) fixed in advance")
    g.add_argument("--max-p-los", metavar="R", default=None,
                   help="Wald's SPRT of P(LoS) <= R (0 < R < 1): exit 0 accepted, 1 rejected, 3 undecided")
    g.add_argument("--indifference", metavar="D", default=None,
                   help="with --max-p-los: the indifference region [R - D, R + D] (default D = R/10)")
    g.add_argument("--relative-error", metavar="Q", default=None,
                   help="for rare events: an interval [lo, hi] of P(LoS) with hi - lo <= 2 Q p (0 < Q < 1), coverage "
                        ">= C (sequential Clopper-Pearson, union bound over doubling checkpoints); not with --epsilon")
    g.add_argument("--max-samples", type=positive_int, default=None, metavar="K",
                   help=f"the sample budget of --smc (default {DEFAULT_MAX_SAMPLES:,})")


def _format_smc(summary: dict) -> str:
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
        from checkers.robustness.engine import robust_lines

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


def _format_summary(summary: dict, sample: str, report, *, max_violations: int = 5) -> str:
    n = summary.get("configurations", 0)
    lines = [
        f"check-safety: {summary['resolver']} resolver on {summary['lattice']} ({summary['vertices']} vertices), "
        f"N={summary['n']}, fuel {summary['fuel']}, minimum plan length {summary['min_len']}",
        f"  configurations       {n:>10,}  ({sample})",
    ]
    if report.tally is not None:
        lines += _format_tally(summary)
    lines.append(f"  elapsed              {summary['elapsed_seconds']:>10.2f} s")
    lines += _fuel_lines(summary)
    lines += _engine_lines(summary, report, max_violations)
    robust = summary.get("robustness") is not None
    if robust:
        from checkers.robustness.engine import robust_lines

        lines += robust_lines(summary)
    if summary.get("oracle"):
        lines += _format_oracle(summary["oracle"])
    if summary.get("traces"):
        lines.append(f"  traces written       {len(summary['traces']):>10}  ({summary['traces_dir']})")
    if not report.complete and robust:  # two passes, two counts: say both (robust_interrupted)
        from checkers.robustness.engine import robust_interrupted

        lines.append(robust_interrupted(summary, _requested(summary)))
    elif not report.complete and report.verdict != VIOLATION:  # never HOLDS (nor UNKNOWN) for a partial run
        lines.append(f"INTERRUPTED: no violation in the {n:,} configurations checked before the interrupt; no verdict")
    elif robust:
        from checkers.robustness.engine import robust_headline

        lines.append(robust_headline(summary, summary.get("first_violation")))
    elif "spin" in report.stats:
        lines.append(_spin_headline(report.verdict, report.stats["spin"], summary["fuel"]))
    elif report.depth is not None:
        lines.append(_BOUNDED_HEADLINES[report.verdict].format(depth=report.depth))
    elif report.verdict == VIOLATION and report.tally is None:
        lines.append(f"VIOLATION ({summary['engine']})")
    elif report.verdict == VIOLATION:
        o = summary["outcomes"]
        first = summary.get("first_violation")
        lines.append(f"VIOLATION: {o[LOSS_OF_SEPARATION]:,} loss of separation, {o[FUEL_EMERGENCY]:,} fuel emergency"
                     + (f"; first at configuration {first}" if first is not None else ""))
    elif report.verdict == HOLDS:
        lines.append("HOLDS: no loss of separation and no fuel emergency in any configuration checked")
    else:
        lines.append("UNKNOWN: the check was inconclusive")
    return "\n".join(lines)


def _engine_lines(summary: dict, report, max_violations: int) -> list[str]:
    """The readable lines of an engine's own figures (``report.stats``), one block per key."""
    lines: list[str] = []
    stats = report.stats
    if "explorer" in stats:
        ex = stats["explorer"]
        lines += [
            f"  states generated     {ex['states_generated']:>10,}  distinct {ex['distinct_states']:,} "
            f"({ex.get('path', 'generic')} path)",
            f"  states / second      {ex['states_per_second']:>10,.0f}  peak memory {ex['peak_memory_mb']:.0f} MiB",
        ]
    if "kernel" in stats:
        lines.append(_kernel_line(stats["kernel"]))
    if "events_within_depth" in stats:
        lines += _smt_lines(summary, report, max_violations)
    if "spin" in stats:
        lines += _spin_lines(stats["spin"])
    return lines


def _kernel_line(k: dict) -> str:
    if "tasks" in k:  # summary tasks on a Dask cluster
        return (f"  kernel on Dask       {k['tasks']} summary tasks of {k['slice']:,} on {k['cluster_workers']} worker "
                f"thread(s), {k['us_per_configuration']:.2f} µs / configuration in the tasks")
    us = "no configuration" if k["us_per_configuration"] is None else f"{k['us_per_configuration']:.2f} µs / configuration"
    fallbacks = k.get("simulator_fallbacks")
    return (f"  kernel               {us}, {k['threads']} thread(s), peak memory {k['peak_memory_mb']:.0f} MiB"
            + (f", {fallbacks} run(s) handed to the simulator" if fallbacks else ""))


def _smt_lines(summary: dict, report, max_violations: int) -> list[str]:
    s = report.stats
    c = s["events_within_depth"]
    set_text = None
    if s["search"] == "symbolic":
        set_text = (f"symbolic: all {summary['space']:,} at once, stops after {max(max_violations, 1)} "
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


#: The verdict of a bounded search (``Report.depth``): nothing is claimed beyond the depth.
_BOUNDED_HEADLINES = {
    VIOLATION: "VIOLATION within {depth} steps",
    UNKNOWN: "UNKNOWN: the solver could not decide every query",
    HOLDS: "HOLDS up to depth {depth}: no loss of separation, livelock or invalid move within {depth} steps "
           "in any configuration checked (bounded: says nothing beyond)",
}

_SPIN_NOTHING = {"safety": "no assertion violation", "livelock": "no non-progress cycle"}


def _spin_lines(spin: dict) -> list[str]:
    lines = []
    for check, e in spin["checks"].items():
        what = e["error"] or _SPIN_NOTHING[check]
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


def _spin_headline(verdict: str, spin: dict, fuel: int) -> str:
    found, problems = spin["counterexamples"], spin["problems"]
    cut = [c for c, e in spin["checks"].items() if not e["complete"] or not e["exhaustive"]]
    if problems:
        return "UNKNOWN: SPIN and the simulator disagree (a bug in one encoding): " + problems[0]
    if verdict == VIOLATION:
        kinds = ", ".join(f"{f['kind']} (configuration {f['index']})" for f in found)
        return f"VIOLATION (SPIN): {kinds}; SPIN stops at its first error per check, so this is not a count"
    if verdict == UNKNOWN:
        return ("UNKNOWN: SPIN's search was cut short (" + ", ".join(cut) + " check); see the warnings in --json"
                if cut else "UNKNOWN: the SPIN run was interrupted")
    return (f"HOLDS (SPIN, exhaustive): no loss of separation, no fuel emergency within {fuel} steps and no "
            f"livelock (non-progress cycle) in any of the {spin['configurations']:,} configurations")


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


def min_distance_value(text: str) -> float:
    """``--min-distance D``: ``0 < D ≤ 1`` (argparse type; one-line error otherwise)."""
    import argparse

    from models.geometry import parse_min_distance

    try:
        return parse_min_distance(text)
    except OptionError as exc:
        raise argparse.ArgumentTypeError(exc.spelled({"min_distance": ""}).strip()) from None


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


def integer_or_text(text: str) -> int | str:
    """``--delays`` and ``--noncompliant``: the integer ``text`` spells, else ``text`` itself
    (``any``; anything else the API refuses with the option's own message)."""
    try:
        return int(text)
    except ValueError:  # not an integer, or more digits than Python reads
        return text


def equipped_value(text: str) -> list[int] | str:
    """``--equipped``: ``mixed`` or a comma list of aircraft indices (``0,2``); the API checks
    them against N (an empty list, a duplicate or an index >= N is its one-line error)."""
    import argparse

    if text.strip() == "mixed":
        return "mixed"
    parts = [p.strip() for p in text.split(",")] if text.strip() else []
    try:
        return [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give 'mixed' or aircraft indices such as 0,2") from None


def n_values(text: str) -> tuple[int, ...]:
    """``--n``: N, a range ``A-B``, or a comma list of both (``2-12``, ``3,5,7``, ``2-4,8``)."""
    import argparse

    out: list[int] = []
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        try:
            a = positive_int(lo)
            b = positive_int(hi) if dash else a
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"{text!r}: {exc} (expected N, a range A-B or a comma list)") from None
        if b < a:
            raise argparse.ArgumentTypeError(f"{text!r}: the range {a}-{b} is empty")
        out.extend(range(a, b + 1))
    if len(set(out)) != len(out):
        raise argparse.ArgumentTypeError(f"{text!r} names an N twice")
    return tuple(out)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if len(args.n) > 1:
        return _each_n(args)
    args.n = args.n[0]
    return _check(args)


def _each_n(args) -> int:
    """``--n 2-12``: one check per N (traces in ``DIR/nN``), one row each or a JSON list."""
    import copy
    from pathlib import Path

    from models.errors import ConfigurationError

    for option in ("results", "store", "oracle", "all_priorities"):
        if getattr(args, option):
            raise OptionError(f"--{option.replace('_', '-')} takes one N at a time, not a list of N")
    lattice = parse_lattice(args.lattice)
    for n in args.n:  # every N is valid before anything runs
        disturbance_from(args.delays, args.noncompliant, n)
        if args.equipped is not None:
            equipped_list(args.equipped, n)
        if args.delays is not None:
            check_delays(args.delays, n=n, fuel=args.fuel)
        size = len(ConfigurationSpace(lattice, n, min_len=args.min_len))
        if args.sample is not None and args.sample > size:
            raise ConfigurationError(f"N={n}: sample size must be in 1..{size}, got {args.sample}")
    summaries: list[dict] = []
    codes = []
    for n in args.n:
        one = copy.copy(args)
        one.n = n
        if args.traces is not None:
            one.traces = str(Path(args.traces) / f"n{n}")
        codes.append(_check(one, collect=summaries))
        if codes[-1] == EXIT_INTERRUPTED:
            break
    emit(json.dumps(summaries) if args.json else _format_rows(summaries))
    return next((c for c in (EXIT_INTERRUPTED, EXIT_INCONCLUSIVE, EXIT_VIOLATION) if c in codes), EXIT_HOLDS)


def _format_rows(summaries: list[dict]) -> str:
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
        from checkers.robustness.engine import disturbance_words

        return disturbance_words(d)
    if d["kind"] == "delay":
        return f"{d['budget']} delay{'s' if d['budget'] > 1 else ''}"
    return "non-compliance" + ("" if d["aircraft"] == "any" else f" of aircraft {d['aircraft']}")


def _options(args) -> SafetyOptions:
    """The parsed options as the API's :class:`SafetyOptions` (progress by the one progress rule)."""
    given = {f.name: getattr(args, f.name) for f in fields(SafetyOptions) if f.name != "progress"}
    return SafetyOptions(**given, progress=show_progress(args.progress, json_output=args.json))


def _check(args, *, collect: list | None = None) -> int:
    """One N: the whole check (:func:`checkers.api.run_safety`); the summary is printed, or appended to ``collect``."""
    report = run_safety(_options(args))
    if args.smc:
        return _smc_exit(args, report, collect)
    if report.choice.automatic:  # with the result, after every input error (an error is one line on stderr)
        print(f"check-safety: {spell(report.choice.explain(), FLAGS)}", file=sys.stderr)
    name = report.engine
    if report.engine_report is None:
        emit(f"check-safety: INTERRUPTED before a verdict ({name} kept no partial result)")
        print(f"check-safety: interrupted ({name} kept no partial result)", file=sys.stderr)
        return EXIT_INTERRUPTED
    summary = _summary_json(report)
    o = report.options
    sample_text = ("exhaustive" if o.sample is None
                   else f"sample of {report.checked:,} of {report.space.count:,}, seed {o.seed}")
    if o.all_priorities:
        from checkers.cli.all_priorities import format_all_priorities

        emit(json.dumps(summary) if args.json else format_all_priorities(summary, sample_text))
        return EXIT_VIOLATION if report.verdict == VIOLATION else EXIT_HOLDS
    if collect is not None:
        collect.append(summary)
    elif args.json:
        emit(json.dumps(summary))
    else:
        emit(_format_summary(summary, sample_text, report.engine_report, max_violations=o.max_traces))
    if not report.complete:
        checked = summary.get("configurations", 0)
        if summary.get("robustness") is not None:  # the robustness search is the check: its count
            checked = summary["robustness"]["configurations"]
        print(f"check-safety: interrupted after {checked:,} of {report.checked:,} configurations", file=sys.stderr)
        return EXIT_INTERRUPTED
    if report.oracle_errors:
        for message in report.oracle_errors[:10]:
            print(f"check-safety: error: oracle inconsistency: {message}", file=sys.stderr)
        return EXIT_INCONCLUSIVE
    return {VIOLATION: EXIT_VIOLATION, HOLDS: EXIT_HOLDS}.get(report.verdict, EXIT_INCONCLUSIVE)


def _summary_json(report) -> dict:
    """``report.to_dict()``, the engine choice's reasons naming options as this command's flags."""
    summary = report.to_dict()
    if "engine_choice" in summary:
        summary["engine_choice"]["skipped"] = [{"engine": name, "reason": spell(why, FLAGS)}
                                               for name, why in report.choice.passed_over]
    return summary


def _smc_exit(args, report, collect) -> int:
    """Print an ``--smc`` summary; its exit status (docs/smc.md)."""
    summary = _summary_json(report)
    if collect is not None:
        collect.append(summary)
    else:
        emit(json.dumps(summary) if args.json else _format_smc(summary))
    if not summary["complete"]:
        return EXIT_INTERRUPTED
    return {"holds": EXIT_HOLDS, "violation": EXIT_VIOLATION}.get(summary["verdict"], EXIT_INCONCLUSIVE)


main = entry_point("check-safety", _main)

if __name__ == "__main__":
    sys.exit(main())
