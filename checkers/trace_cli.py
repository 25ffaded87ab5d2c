"""``check-trace`` and ``show-trace``: replay a counterexample, look at it.

``check-trace FILE`` exits 0 only if replaying the trace with its executable resolver
reproduces every step and the violation exactly, 1 with the first difference if it does
not (a tampered trace), 2 with a one-line reason if the file does not parse.
``show-trace FILE`` prints a time × aircraft table; ``-o out.png|out.svg`` draws it,
``--animate out.gif|out.html`` animates it.
"""

from __future__ import annotations

import sys

from models.errors import OptionError

from .cliutil import EXIT_HOLDS, EXIT_VIOLATION, Parser, entry_point
from .traces import load_trace, replay

__all__ = ["check_trace_main", "show_trace_main"]


def _check(argv: list[str] | None = None) -> int:
    p = Parser(prog="check-trace", description="Replay an aam-trace/1 counterexample with the executable resolver.",
               epilog="exit status: 0 reproduces exactly, 1 does not replay, 2 does not parse")
    p.add_argument("trace", metavar="FILE")
    p.add_argument("--quiet", "-q", action="store_true", help="no output, only the exit status")
    args = p.parse_args(argv)
    trace = load_trace(args.trace)
    problems = replay(trace)
    if problems:
        if not args.quiet:
            print(f"check-trace: {args.trace} does not replay: {problems[0]}", file=sys.stderr)
        return EXIT_VIOLATION
    if not args.quiet:
        v = trace.document.get("violation")
        what = "no violation" if v is None else f"{v['kind']} at t={v['t']}"
        if v and v.get("kind") == "livelock":
            what += f", cycle back to state {v['cycle_start']}"
        print(f"check-trace: {args.trace} reproduces: {len(trace.document['steps'])} states, {what}")
    return EXIT_HOLDS


def _show(argv: list[str] | None = None) -> int:
    p = Parser(prog="show-trace", description="Show an aam-trace/1 counterexample: a table, a picture, an animation.")
    p.add_argument("trace", metavar="FILE")
    p.add_argument("-o", "--output", metavar="OUT.png|OUT.svg", help="draw the lattice with every path")
    p.add_argument("--animate", metavar="OUT.gif|OUT.html", help="one frame per time step (GIF, or HTML with a slider)")
    args = p.parse_args(argv)
    for path, kinds in ((args.output, (".png", ".svg")), (args.animate, (".gif", ".html"))):
        if path is not None and not path.lower().endswith(kinds):
            raise OptionError(f"{path}: the file name must end in {' or '.join(kinds)}")
    doc = load_trace(args.trace).document
    from . import draw

    if args.output is None and args.animate is None:
        print(draw.text_table(doc))
        return EXIT_HOLDS
    if args.output is not None:
        print(f"show-trace: wrote {draw.draw_trace(doc, args.output)}")
    if args.animate is not None:
        make = draw.animate_gif if args.animate.lower().endswith(".gif") else draw.html_slider
        print(f"show-trace: wrote {make(doc, args.animate)}")
    return EXIT_HOLDS


check_trace_main = entry_point("check-trace", _check)
show_trace_main = entry_point("show-trace", _show)
