"""``show-trace``: look at a counterexample trace.

``show-trace FILE`` prints a time × aircraft table; ``--explain`` prints the causal chain
in words (from the trace's decisions, recomputed by re-simulating when it has none);
``--html out.html`` writes the interactive viewer (one self-contained page);
``-o out.png|out.svg`` draws it, ``--animate out.gif|out.html`` animates it (the HTML
animation is the older slider over pre-rendered PNG frames, kept for pictures).
``show-trace --html out.html --results r.jsonl`` writes one page listing the
counterexamples of a ``check-safety --results`` file, each opening its viewer.
"""

from __future__ import annotations

import sys

from checkers.api import show_trace
from checkers.cli.common import EXIT_HOLDS, Parser, emit, entry_point, fuel_value
from checkers.limits import MAX_FUEL

__all__ = ["main", "show_trace_main"]

EPILOG = """examples:
  show-trace docs/traces/loss_of_separation-n4-00007961.json --explain
  show-trace docs/traces/loss_of_separation-n4-00007961.json --html 7961.html
  check-safety --n 4 --results n4.jsonl; show-trace --html n4.html --results n4.jsonl
The viewer: play/pause, ◀ ▶ or the arrow keys to step, the slider; hover or click an
aircraft for its plan and its decision at that step.  It needs no network."""


def _show(argv: list[str] | None = None) -> int:
    p = Parser(prog="show-trace", description="Show an aam-trace/1 counterexample: a table, its explanation, "
               "an interactive page, a picture, an animation.", epilog=EPILOG)
    p.add_argument("trace", metavar="FILE", nargs="?", help="the trace (not needed with --results)")
    p.add_argument("--explain", action="store_true", help="print the causal chain in words, step by step up to the violation")
    p.add_argument("--html", metavar="OUT.html", help="write the interactive viewer (self-contained, works offline)")
    p.add_argument("--results", metavar="R.jsonl", help="with --html: a page listing the counterexamples of a check-safety "
                   "--results file (re-simulated with --lattice/--resolver/--rules/--fuel)")
    p.add_argument("--lattice", default="hex:2", help="with --results: the run's lattice (default hex:2)")
    p.add_argument("--resolver", default="implicit", help="with --results: the run's resolver (default implicit; a plug-in "
                   "module:Class or path/to/file.py:Class too, docs/plugins.md)")
    p.add_argument("--rules", metavar="FILE", help="with --results: the run's rules file (default the paper's table)")
    p.add_argument("--fuel", type=fuel_value, default=20, help="with --results: the run's fuel (default 20, at most "
                   f"{MAX_FUEL:,})")
    p.add_argument("--max", type=int, default=50, help="with --results: counterexamples on the page (default 50)")
    p.add_argument("-o", "--output", metavar="OUT.png|OUT.svg", help="draw the lattice with every path")
    p.add_argument("--animate", metavar="OUT.gif|OUT.html", help="one frame per time step (GIF, or HTML with a slider "
                   "over PNG frames; --html is the interactive page)")
    p.add_argument("--json", action="store_true", help="print what was shown and written as JSON (the table, the "
                   "explanation, the files)")
    args = p.parse_args(argv)
    report = show_trace(args.trace, explain=args.explain, html=args.html, results=args.results, lattice=args.lattice,
                        resolver=args.resolver, rules=args.rules, fuel=args.fuel, max=args.max, output=args.output,
                        animate=args.animate)
    if args.json:
        emit(report.to_json())
    else:
        for text in report.lines():
            emit(text)
    return EXIT_HOLDS


main = show_trace_main = entry_point("show-trace", _show)

if __name__ == "__main__":
    sys.exit(main())
