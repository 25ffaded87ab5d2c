"""``check-safety``: check every traffic configuration for loss of separation and fuel emergency."""

from __future__ import annotations

import json
import sys

from checkers.api import SafetyOptions, record_json, run_safety
from checkers.api.safety import SafetyHelp, run_safety_series, safety_help, show_progress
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
    equipped_value,
    fuel_value,
    nonnegative_int,
    positive_float,
    positive_int,
)
from checkers.cli.safety_text import format_rows, format_smc, format_summary
from checkers.vocabulary import HOLDS, VIOLATION, spell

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

    facts = safety_help()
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
        help=f"conflict resolver: {', '.join(facts.resolvers)} (default implicit), or a plug-in (SPEC §12, "
             "docs/plugins.md): module:Class, path/to/file.py:Class or a name in the entry-point group "
             f"aam_verify.resolvers. A plug-in runs on the explicit and simulate engines (auto picks explicit; "
             f"kernel, smt and spin refuse it); it is asked once per distinct state, and one state in "
             f"{facts.recheck_one_in} (a fixed sample: those whose key hashes to 0 mod {facts.recheck_one_in}) is "
             "asked twice. "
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
    p.add_argument(
        "--engine",
        default="auto",
        metavar="NAME",
        help="how to check: "
        + "; ".join(f"{name}: {description}" for name, description, _ in facts.engines)
        + "; or auto (default): the first of "
        + ", ".join(name for name, _, automatic in facts.engines if automatic)
        + f" that can run the check and suits it (the compiled kernel for the implicit rules from {facts.kernel_from:,} "
        "configurations on; the vectorised explorer for a resolver that has it, locally, without --store, up to "
        f"{facts.explorer_max:,} configurations; else simulate).  auto prints its "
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
    _smc_arguments(p, facts)
    prog = p.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show progress")
    prog.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")
    return p


def _smc_arguments(p, facts: SafetyHelp) -> None:
    """The ``--smc`` options (docs/smc.md); their values are checked by :func:`checkers.api.resolve_safety`."""
    g = p.add_argument_group(
        "statistical model checking (--smc, docs/smc.md)",
        f"independent uniform configurations of the whole space (any size), drawn in chunks of {facts.smc_chunk:,} seeded "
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
                   help=f"the sample budget of --smc (default {facts.smc_max_samples:,})")


def min_distance_value(text: str) -> float:
    """``--min-distance D``: a number (argparse type); the API refuses one outside ``0 < D ≤ 1``."""
    import argparse

    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of edge lengths in (0, 1], got {text!r}") from None


def integer_or_text(text: str) -> int | str:
    """``--delays`` and ``--noncompliant``: the integer ``text`` spells, else ``text`` itself
    (``any``; anything else the API refuses with the option's own message)."""
    try:
        return int(text)
    except ValueError:  # not an integer, or more digits than Python reads
        return text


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
    options = _options(args)
    if len(args.n) > 1:  # one check per N: one row each, or a JSON list
        summaries: list[dict] = []
        codes = [_print(args, report, collect=summaries) for report in run_safety_series(options, args.n)]
        emit(json.dumps(summaries) if args.json else format_rows(summaries))
        return next((c for c in (EXIT_INTERRUPTED, EXIT_INCONCLUSIVE, EXIT_VIOLATION) if c in codes), EXIT_HOLDS)
    return _print(args, run_safety(options))


def _options(args) -> SafetyOptions:
    """The parsed options as the API's :class:`SafetyOptions` (the first N; progress by the one progress rule)."""
    from dataclasses import fields

    given = {f.name: getattr(args, f.name) for f in fields(SafetyOptions) if f.name not in ("n", "progress")}
    return SafetyOptions(**given, n=args.n[0], progress=show_progress(args.progress, json_output=args.json))


def _summary_json(report) -> dict:
    """``report.to_dict()``, the engine choice's reasons naming options as this command's flags."""
    summary = report.to_dict()
    if "engine_choice" in summary:
        summary["engine_choice"]["skipped"] = [{"engine": name, "reason": spell(why, FLAGS)}
                                               for name, why in report.choice.passed_over]
    return summary


def _print(args, report, *, collect: list | None = None) -> int:
    """Print one check's ``report`` (or append its summary to ``collect``); its exit status."""
    if report.options.smc:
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
        emit(format_summary(report, summary, sample_text))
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


def _smc_exit(args, report, collect) -> int:
    """Print an ``--smc`` summary; its exit status (docs/smc.md)."""
    summary = _summary_json(report)
    if collect is not None:
        collect.append(summary)
    else:
        emit(json.dumps(summary) if args.json else format_smc(summary))
    if not summary["complete"]:
        return EXIT_INTERRUPTED
    return {HOLDS: EXIT_HOLDS, VIOLATION: EXIT_VIOLATION}.get(summary["verdict"], EXIT_INCONCLUSIVE)


main = entry_point("check-safety", _main)

if __name__ == "__main__":
    sys.exit(main())
