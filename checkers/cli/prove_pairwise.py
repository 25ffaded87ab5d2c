"""``prove-pairwise``: Z3 proves the pairwise implicit rules safe (or refutes them)."""

from __future__ import annotations

import argparse
import json
import sys

from models.errors import OptionError
from proofs.pairwise import PairwiseResult, counterexample_run, prove_pairwise, trace_lattice
from proofs.verdicts import COUNTEREXAMPLE, PROVED
from resolvers.rules import load_rules

from checkers.cli.common import (
    EXIT_INTERRUPTED,
    Parser,
    emit,
    entry_point,
    fuel_value,
)
from checkers.cli.proofs_common import add_where, proof_exit, where
from checkers.interrupts import is_interrupt
from checkers.traces.format import run_to_trace, write_trace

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


def _format(result: PairwiseResult) -> str:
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
    return "\n".join(lines)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    lattice = where(args)  # outputs refused now, not after the proof
    if lattice is not None and lattice.size < 2:
        # no state of two aircraft at distinct vertices exists: "proved" would be vacuous
        raise OptionError(f"--lattice {lattice.spec} has {lattice.size} vertex: two aircraft need two distinct "
                          "vertices, so there is nothing to prove (hex:1 is the smallest hex lattice)")
    rules = load_rules(args.rules)
    try:
        result = prove_pairwise(lattice=lattice, rules=rules, timeout=args.timeout)
    except BaseException as exc:  # Z3's "interrupted from keyboard" included, and ctypes.ArgumentError once interrupted
        if not is_interrupt(exc):
            raise
        if args.json:
            emit(json.dumps({"status": "interrupted", "rules": rules.name, "trace": None}))
        else:
            emit(f"prove-pairwise: rules {rules.name!r}: interrupted before every obligation was decided: not proved")
        print("prove-pairwise: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    trace_path = None
    cex = next((o for o in result.obligations if o.counterexample is not None), None)
    if cex is not None and args.trace_out:
        lat = lattice if lattice is not None else trace_lattice(cex.counterexample)
        run = counterexample_run(cex.counterexample, lattice=lat, rules=rules, fuel=args.fuel)
        # start=True: the solver's state is named even when it is its plans' t = 0 state
        # (which state Z3 returns is its model's choice; see tests/test_proofs_pairwise.py)
        trace = run_to_trace(run, resolver="implicit", rules=rules.to_dict(), decisions=True, start=True)
        trace["property"] = {"obligation": cex.name, "claim": cex.description, "geometry": result.geometry}
        write_trace(args.trace_out, trace)  # complete, or not at all (a temporary file renamed into place)
        trace_path = args.trace_out
    if args.json:
        emit(json.dumps({**result.to_json(), "trace": trace_path}))
    else:
        emit(_format(result))
        if trace_path:
            emit(f"counterexample trace written to {trace_path} (replay: check-trace {trace_path})")
    return proof_exit(result.status, proved=PROVED, refuted=COUNTEREXAMPLE)


main = entry_point("prove-pairwise", _main)

if __name__ == "__main__":
    sys.exit(main())
