"""``prove-pairwise``: Z3 proves the pairwise implicit rules safe (or refutes them)."""

from __future__ import annotations

import argparse
import sys

from checkers.api import PairwiseProof, prove_pairwise
from checkers.cli.common import Parser, emit, entry_point, fuel_value
from checkers.cli.proofs_common import add_where, proof_exit
from checkers.vocabulary import INTERRUPTED

__all__ = ["main", "build_parser"]

DESCRIPTION = """\
Prove with Z3 that the implicit right-of-way rules keep any two aircraft separated.

For every state of two airborne aircraft at distinct vertices (any positions, headings
and destinations, reachable or not) two obligations are checked:
  separation  the next step has no vertex or swap conflict and both moves are edges;
  give_way    in every conflict of nominal moves exactly one aircraft gives way.
The rules are read from the same table as the executable resolver.
"""

EPILOG = """\
exit status: 0 proved, 1 counterexample found (written as a replayable trace with
--trace-out), 2 usage or input error, 3 the solver answered unknown or timed out.

examples:
  prove-pairwise
  prove-pairwise --unbounded
  prove-pairwise --lattice para:5x4 --rules my-rules.toml --trace-out cex.json
"""


def build_parser() -> Parser:
    p = Parser(
        prog="prove-pairwise",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_where(p, timeout=120.0, smt2=False)
    p.add_argument("--fuel", type=fuel_value, default=20, metavar="F", help="fuel of the counterexample trace's run (default 20)")
    p.add_argument("--trace-out", metavar="FILE", help="write the counterexample as an aam-trace/1 trace")
    return p


def _format(report: PairwiseProof) -> str:
    result = report.result
    if report.status == INTERRUPTED:
        return f"prove-pairwise: rules {report.rules.name!r}: interrupted before every obligation was decided: not proved"
    lines = [
        f"prove-pairwise: rules {result.rules.name!r} on {result.geometry}: every state of two airborne "
        "aircraft at distinct vertices, any headings and destinations"
    ]
    for o in result.obligations:
        lines.append(f"  {o.status:<14} {o.name:<10} {o.description}  ({o.seconds:.2f} s)")
        if o.counterexample is not None:
            for k, (p, h, d) in enumerate(zip(o.counterexample.positions, o.counterexample.headings, o.counterexample.dests)):
                lines.append(f"      aircraft {k} (priority {k}): at {list(p)}, heading {60 * h}°, destination {list(d)}")
        if o.reason:
            lines.append(f"      solver: {o.reason}")
    lines.append(f"{result.status} (solver time {result.seconds:.2f} s)")
    if report.trace:
        lines.append(f"counterexample trace written to {report.trace} (replay: check-trace {report.trace})")
    return "\n".join(lines)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = prove_pairwise(lattice=args.lattice, unbounded=args.unbounded, rules=args.rules, timeout=args.timeout,
                            fuel=args.fuel, trace_out=args.trace_out)
    emit(report.to_json() if args.json else _format(report))
    if report.status == INTERRUPTED:
        print("prove-pairwise: interrupted", file=sys.stderr)
    return proof_exit(report.verdict)


main = entry_point("prove-pairwise", _main)

if __name__ == "__main__":
    sys.exit(main())
