"""``prove-step``: Z3 proves that from every state of K aircraft the next step keeps separation."""

from __future__ import annotations

import argparse
import sys

from checkers.api import StepReport, prove_step
from checkers.cli.common import Parser, entry_point, int_at_least, nonnegative_int
from checkers.cli.proofs_common import add_where, proof_exit, reachability_lines
from checkers.vocabulary import HOLDS, VIOLATION

__all__ = ["main", "build_parser"]

DESCRIPTION = """\
Prove with Z3 that from every state of K airborne aircraft (any positions at distinct
vertices, any headings and destinations, reachable or not) the next step of the implicit
rules has no vertex or swap conflict and every move is a lattice edge. With K >= 3 the
re-choice and fallback lists are exercised. K = 2 is the pairwise theorem.

A counterexample state is classified: reachable (the configuration and time that reach
it are given) or not reachable from any K-aircraft configuration (exhaustive backward
search with the executable resolver; on the plane bounded by --horizon steps). While the
counterexamples found are unreachable, each is blocked and the solver asked again, up
to --max-counterexamples.
"""

EPILOG = """\
exit status: 0 proved, 1 counterexample (the one-step claim is false; written as a
replayable trace with a "start" state by --trace-out), 2 usage or input error, 3 the
solver answered unknown or timed out.

examples:
  prove-step --n 3
  prove-step --n 4 --unbounded
  prove-step --n 3 --lattice hex:3 --history 1 --max-counterexamples 50 --trace-out cex.json
"""


def build_parser() -> Parser:
    p = Parser(prog="prove-step", description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int_at_least(2), default=3, metavar="K", help="number of airborne aircraft (default 3)")
    add_where(p)
    p.add_argument("--max-counterexamples", type=int_at_least(1), default=20, metavar="M",
                   help="block unreachable counterexamples and re-solve, up to M states (default 20)")
    p.add_argument("--history", type=nonnegative_int, default=0, metavar="J",
                   help="search only states with a J-step past or reached from a configuration within J steps "
                        "(true of every reachable state; finite lattices; default 0)")
    p.add_argument("--no-classify", action="store_true", help="do not classify counterexamples (report the first)")
    p.add_argument("--horizon", type=int_at_least(1), default=6, metavar="H", help="plane: backward search depth (default 6)")
    p.add_argument("--min-len", type=int_at_least(1), default=4, metavar="L", help="minimum plan length of a configuration (default 4)")
    p.add_argument("--fuel", type=int_at_least(1), default=20, metavar="F", help="fuel of the runs written (default 20)")
    p.add_argument("--trace-out", metavar="FILE", help="write the counterexample (the reachable one if found) as an aam-trace/1 trace")
    return p


def _format(report: StepReport) -> str:
    r = report.result
    lines = [f"prove-step: rules {r.rules.name!r} on {r.geometry}: {r.claim}"]
    shown = [c for i, c in enumerate(r.counterexamples) if i < 3 or c is r.reachable]
    for i, c in enumerate(r.counterexamples):
        if c not in shown:
            continue
        lines.append(f"  counterexample {i + 1} (solver {c.seconds:.2f} s):")
        lines += [f"      {line}" for line in c.state.describe()]
        lines += reachability_lines(c.reachability)
    if len(shown) < len(r.counterexamples):
        verdicts = {}
        for c in r.counterexamples:
            key = c.reachability.verdict if c.reachability else "not classified"
            verdicts[key] = verdicts.get(key, 0) + 1
        lines.append(f"  {len(r.counterexamples)} counterexample states in all: "
                     + ", ".join(f"{v} {k}" for k, v in sorted(verdicts.items())) + " (--json lists every one)")
    if report.verdict == HOLDS:
        lines.append(f"proved (solver time {r.seconds:.2f} s)")
    elif report.verdict == VIOLATION:
        reach = r.reachable
        if reach is not None:
            what = "a reachable counterexample"
        elif r.exhausted:
            what = f"counterexamples, all {len(r.counterexamples)} unreachable, and no other exists"
        elif any(c.reachability for c in r.counterexamples):
            what = f"counterexample; none of the {len(r.counterexamples)} found is known to be reachable"
        else:
            what = r.status  # counterexample
        lines.append(f"counterexample: {what} (solver time {r.seconds:.2f} s)")
    else:
        lines.append(f"unknown: {r.reason} (solver time {r.seconds:.2f} s)")
    for path in report.traces:
        lines.append(f"trace written to {path} (replay: check-trace {path})")
    return "\n".join(lines)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = prove_step(args.n, lattice=args.lattice, unbounded=args.unbounded, rules=args.rules, timeout=args.timeout,
                        max_counterexamples=args.max_counterexamples, history=args.history,
                        classify=not args.no_classify, horizon=args.horizon, min_len=args.min_len, fuel=args.fuel,
                        trace_out=args.trace_out, smt2=args.smt2)
    print(report.to_json() if args.json else _format(report))
    return proof_exit(report.verdict)


main = entry_point("prove-step", _main)

if __name__ == "__main__":
    sys.exit(main())
