"""``show-trace``: look at a counterexample trace.

``show-trace FILE`` prints a time × aircraft table; ``-o out.png|out.svg`` draws it,
``--animate out.gif|out.html`` animates it.
"""

from __future__ import annotations

from models.errors import OptionError

from checkers.cli.common import EXIT_HOLDS, Parser, atomic_path, check_distinct, check_output_file, emit, entry_point
from checkers.traces.format import load_trace

__all__ = ["main", "show_trace_main"]


def _show(argv: list[str] | None = None) -> int:
    p = Parser(prog="show-trace", description="Show an aam-trace/1 counterexample: a table, a picture, an animation.")
    p.add_argument("trace", metavar="FILE")
    p.add_argument("-o", "--output", metavar="OUT.png|OUT.svg", help="draw the lattice with every path")
    p.add_argument("--animate", metavar="OUT.gif|OUT.html", help="one frame per time step (GIF, or HTML with a slider)")
    args = p.parse_args(argv)
    for option, path, kinds in (("-o", args.output, (".png", ".svg")), ("--animate", args.animate, (".gif", ".html"))):
        if path is not None and not path.lower().endswith(kinds):
            raise OptionError(f"{path}: the file name must end in {' or '.join(kinds)}")
        if path is not None:  # before anything is read or drawn: /proc/x.png, a missing directory
            check_output_file(path, option=option)
    check_distinct(outputs={"-o": args.output, "--animate": args.animate}, inputs={"the trace": args.trace})
    doc = load_trace(args.trace).document
    from checkers.traces import draw

    if args.output is None and args.animate is None:
        emit(draw.text_table(doc))
        return EXIT_HOLDS
    if args.output is not None:  # drawn into a temporary file, renamed into place when complete
        with atomic_path(args.output, option="-o") as tmp:
            draw.draw_trace(doc, tmp)
        emit(f"show-trace: wrote {args.output}")
    if args.animate is not None:
        make = draw.animate_gif if args.animate.lower().endswith(".gif") else draw.html_slider
        with atomic_path(args.animate, option="--animate") as tmp:
            make(doc, tmp)
        emit(f"show-trace: wrote {args.animate}")
    return EXIT_HOLDS


main = show_trace_main = entry_point("show-trace", _show)
