"""``export-scenario``: a counterexample trace (or any configuration) as a BlueSky scenario.

``export-scenario TRACE --format bluesky`` writes the ``.scn`` file BlueSky loads with
``IC FILE``: the lattice placed on a local tangent plane, one ``CRE`` per aircraft with
waypoints at its vertices, the speed that flies one edge per step, conflict detection on
with the chosen protected zone, resolution off.  ``--n N --index I`` exports configuration
``I`` instead (flown with ``--resolver`` / ``--rules`` / ``--fuel``), so that a safe
configuration can be flown too.  :mod:`checkers.bluesky.scenario` says how it is placed.

The input and placement options are shared with ``replay-bluesky`` (:func:`add_inputs`,
:func:`input_options`); :func:`checkers.api.export_scenario` does the work.
"""

from __future__ import annotations

import argparse
import sys

from checkers.api import export_scenario
from checkers.cli.common import (
    EXIT_HOLDS,
    FUEL_HELP,
    Parser,
    emit,
    entry_point,
    fuel_value,
    nonnegative_int,
    positive_int,
)

__all__ = ["main", "build_parser", "add_inputs", "input_options"]

EPILOG = """\
exit status: 0 written, 2 usage or input error (unreadable trace, a trace BlueSky cannot fly
such as a delay, non-positive --spacing or --step-seconds, --pz not below --spacing).

examples:
  check-safety --n 4 --traces traces/          # writes traces/loss_of_separation-00007961.json
  export-scenario traces/loss_of_separation-00007961.json -o n4-7961.scn
  export-scenario --n 3 --index 100 --spacing 500 --pz 100 -o safe.scn
  (in BlueSky: IC /path/to/n4-7961.scn)
"""


def add_inputs(p: argparse.ArgumentParser) -> None:
    """The trace-or-configuration input and the placement options (shared with replay-bluesky)."""
    p.add_argument("trace", nargs="?", metavar="TRACE", help="an aam-trace/1 file (check-safety --traces)")
    where = p.add_argument_group("a configuration instead of a trace")
    where.add_argument("--n", type=positive_int, metavar="N", help="number of aircraft (with --index)")
    where.add_argument("--index", type=nonnegative_int, metavar="I", help="canonical configuration index (SPEC §2)")
    where.add_argument("--lattice", default=None, metavar="SPEC", help="hex:R, para:WxH or a JSON vertex file (default hex:2)")
    where.add_argument("--resolver", default=None, metavar="NAME", help="conflict resolver (default implicit), or a plug-in module:Class or "
                       "path/to/file.py:Class (docs/plugins.md)")
    where.add_argument("--rules", metavar="FILE", help="right-of-way rules file for the implicit resolver")
    where.add_argument("--fuel", type=fuel_value, default=None, metavar="F", help=FUEL_HELP)
    where.add_argument("--min-len", type=int, default=None, metavar="L", help="minimum flight-plan length (default 4)")
    place = p.add_argument_group("placement")
    place.add_argument("--spacing", type=float, default=1000.0, metavar="METRES",
                       help="lattice edge length in metres (default 1000)")
    place.add_argument("--step-seconds", type=float, default=60.0, metavar="S",
                       help="duration of one step: one edge flown per step (default 60 s, i.e. 16.7 m/s by default)")
    place.add_argument("--pz", type=float, default=200.0, metavar="METRES",
                       help="protected-zone radius for BlueSky's conflict detection, in metres (default 200; "
                       "must be below --spacing)")


def input_options(args: argparse.Namespace) -> dict:
    """The input and placement options of :func:`add_inputs`, as the API takes them."""
    return {k: getattr(args, k) for k in ("trace", "n", "index", "lattice", "resolver", "rules", "fuel", "min_len",
                                          "spacing", "step_seconds", "pz")}


def build_parser() -> Parser:
    p = Parser(prog="export-scenario", description=__doc__.split("\n\n")[0].replace("``", "").rstrip(".") + ".",
               epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_inputs(p)
    p.add_argument("--format", choices=("bluesky",), default="bluesky", help="scenario format (default bluesky)")
    p.add_argument("-o", "--output", metavar="FILE.scn", help="write the scenario here (default: standard output)")
    p.add_argument("--json", action="store_true", help="print what was written as JSON (the scenario itself too when "
                   "there is no -o) instead of the scenario or the line on stderr")
    return p


def _export(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = export_scenario(**input_options(args), format=args.format, output=args.output)
    if args.json:
        emit(report.to_json())
    elif args.output is None:
        emit(report.scenario.rstrip("\n"))
    else:
        print(f"export-scenario: {report.summary()}", file=sys.stderr)
    return EXIT_HOLDS


main = entry_point("export-scenario", _export)

if __name__ == "__main__":
    sys.exit(main())
