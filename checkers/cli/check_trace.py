"""``check-trace``: replay a counterexample trace.

``check-trace FILE`` exits 0 only if replaying the trace with its executable resolver
reproduces every step and the violation exactly, 1 with the first difference if it does
not (a tampered trace), 2 with a one-line reason if the file does not parse.
"""

from __future__ import annotations

import sys

from models.errors import InvalidMoveError
from checkers.cli.common import EXIT_HOLDS, EXIT_VIOLATION, Parser, emit, entry_point, one_line
from checkers.traces.format import load_trace, replay

__all__ = ["main", "check_trace_main"]


def _check(argv: list[str] | None = None) -> int:
    p = Parser(prog="check-trace", description="Replay an aam-trace/1 counterexample with the executable resolver.",
               epilog="exit status: 0 reproduces exactly, 1 does not replay, 2 does not parse")
    p.add_argument("trace", metavar="FILE")
    p.add_argument("--quiet", "-q", action="store_true", help="no output, only the exit status")
    args = p.parse_args(argv)
    trace = load_trace(args.trace)
    v = trace.document.get("violation")
    try:
        problems = replay(trace)
    except InvalidMoveError as exc:  # the resolver's bug: reproduced if that is what the trace records
        if v is not None and v.get("kind") == "invalid_move":
            if not args.quiet:
                emit(f"check-trace: {args.trace} reproduces: invalid move at t={v['t']}: {one_line(exc)}")
            return EXIT_HOLDS
        problems = [f"the resolver made an invalid move: {one_line(exc)}"]
    if problems:
        if not args.quiet:
            print(f"check-trace: {args.trace} does not replay: {one_line(problems[0])}", file=sys.stderr)
        return EXIT_VIOLATION
    if not args.quiet:
        what = "no violation" if v is None else f"{v['kind']} at t={v['t']}"
        if v and v.get("kind") == "livelock":
            what += f", cycle back to state {v['cycle_start']}"
        emit(f"check-trace: {args.trace} reproduces: {len(trace.document['steps'])} states, {what}")
    return EXIT_HOLDS


main = check_trace_main = entry_point("check-trace", _check)

if __name__ == "__main__":
    sys.exit(main())
