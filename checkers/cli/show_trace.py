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

import json
import sys
from pathlib import Path

from models.errors import OptionError

from checkers.cli.common import (
    EXIT_HOLDS,
    AtomicText,
    Parser,
    atomic_path,
    check_distinct,
    check_output_file,
    emit,
    entry_point,
    fuel_value,
)
from checkers.limits import MAX_FUEL
from checkers.traces.format import load_trace

__all__ = ["main", "show_trace_main"]

EPILOG = """examples:
  show-trace docs/traces/loss_of_separation-n4-00007961.json --explain
  show-trace docs/traces/loss_of_separation-n4-00007961.json --html 7961.html
  check-safety --n 4 --results n4.jsonl; show-trace --html n4.html --results n4.jsonl
The viewer: play/pause, ◀ ▶ or the arrow keys to step, the slider; hover or click an
aircraft for its plan and its decision at that step.  It needs no network."""


def _results_page(args) -> str:
    """The counterexamples of a results file, re-simulated with the options given."""
    from models.dynamics import SAFE, simulate
    from models.lattice import parse_lattice
    from models.state import Scenario
    from models.traffic import Configuration, FlightPlan
    from resolvers.registry import make_resolver
    from resolvers.rules import load_rules

    from checkers.traces import html
    from checkers.traces.format import parse_trace, run_to_trace

    lattice = parse_lattice(args.lattice)
    rules = load_rules(args.rules)
    resolver = make_resolver(args.resolver, **({"rules": rules} if args.resolver == "implicit" else {}))
    if hasattr(resolver, "fuel"):
        resolver = make_resolver(args.resolver, **{**resolver.options(), "fuel": args.fuel})
    rows, pages = [], {}
    try:
        lines = Path(args.results).read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise OptionError(f"cannot read results file {args.results}: {getattr(exc, 'strerror', exc)}") from None
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            if rec["outcome"] == SAFE:
                continue
            plans = tuple(FlightPlan(lattice.vertex(*a["origin"]), lattice.vertex(*a["destination"])) for a in rec["aircraft"])
            prios = [a.get("priority", k) for k, a in enumerate(rec["aircraft"])]
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise OptionError(f"{args.results}:{number}: not a check-safety --results record ({exc})") from None
        if len(rows) >= args.max:
            continue
        try:
            scenario = Scenario.of(lattice, Configuration(plans, rec.get("index")), prios)
        except (TypeError, ValueError) as exc:  # priorities not a permutation, a bad index
            raise OptionError(f"{args.results}:{number}: not a check-safety --results record ({exc})") from None
        run = simulate(scenario, resolver.policy(scenario), fuel=args.fuel)
        if run.outcome != rec["outcome"]:
            raise OptionError(f"{args.results}:{number}: configuration {rec.get('index')} is {run.outcome} with these "
                              f"options, the file says {rec['outcome']} (give the run's --lattice/--resolver/--rules/--fuel)")
        doc = run_to_trace(run, resolver=args.resolver, rules=resolver.describe(), options=resolver.options(), decisions=resolver)
        rows.append(rec)
        pages[rec["index"]] = html.viewer_page(parse_trace(json.loads(json.dumps(doc))))
    title = f"{args.results}: {len(rows)} counterexamples ({args.resolver}, {args.lattice}, fuel {args.fuel})"
    return html.results_page(rows, pages, title=title)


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
    args = p.parse_args(argv)
    outputs = (("-o", args.output, (".png", ".svg")), ("--animate", args.animate, (".gif", ".html")),
               ("--html", args.html, (".html", ".htm")))
    for option, path, kinds in outputs:
        if path is not None and not path.lower().endswith(kinds):
            raise OptionError(f"{path}: the file name must end in {' or '.join(kinds)}")
        if path is not None:  # before anything is read or drawn: /proc/x.png, a missing directory
            check_output_file(path, option=option)
    check_distinct(outputs={o: path for o, path, _ in outputs},
                   inputs={"the trace": args.trace, "--results": args.results, "--rules": args.rules,
                           "--lattice": args.lattice})
    if args.results is not None:
        if args.html is None or args.trace is not None or args.explain or args.output or args.animate:
            raise OptionError("--results goes with --html OUT.html only (no trace file)")
        if args.fuel < 1 or args.max < 1:
            raise OptionError("--fuel and --max must be ≥ 1")
        page = _results_page(args)
        with AtomicText(args.html, option="--html") as out:
            out.write(page)
        emit(f"show-trace: wrote {args.html}")
        return EXIT_HOLDS
    if args.trace is None:
        raise OptionError("a trace FILE is needed (or --html OUT.html --results R.jsonl)")
    trace = load_trace(args.trace)
    doc = trace.document
    from checkers.traces import draw

    if args.explain:
        from checkers.traces.explain import explain

        emit(explain(trace))
    if args.html is not None:
        from checkers.traces.html import viewer_page

        page = viewer_page(trace)
        with AtomicText(args.html, option="--html") as out:
            out.write(page)
        emit(f"show-trace: wrote {args.html}")
    if not (args.explain or args.html or args.output or args.animate):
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

if __name__ == "__main__":
    sys.exit(main())
