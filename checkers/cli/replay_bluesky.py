"""``replay-bluesky``: fly a trace (or a configuration) in BlueSky and report its conflicts.

Same inputs and placement options as ``export-scenario``.  Runs BlueSky headless (no GUI,
no network), with conflict detection on and resolution off, and reports the pairs BlueSky
detects in conflict and in loss of separation, with their times and the minimum distance
BlueSky's aircraft reached, next to the closest approach of our straight segments
(:mod:`models.geometry`).  Exit 1 if BlueSky reports a loss of separation, 0 if not.
"""

from __future__ import annotations

import argparse
import sys

from checkers.api import replay_bluesky
from checkers.cli.common import EXIT_HOLDS, EXIT_VIOLATION, Parser, emit, entry_point, positive_float
from checkers.cli.export_scenario import add_inputs, input_options

__all__ = ["main", "build_parser"]

EPILOG = """\
exit status: 0 BlueSky reports no loss of separation, 1 it reports one, 2 usage or input
error (BlueSky not installed: pip install 'aam-verify[bluesky]'; a trace BlueSky cannot
fly; non-positive --spacing; --pz not below --spacing), 130 interrupted.

The first run parses BlueSky's navigation data once (several seconds) into
~/.cache/aam-verify/bluesky ($XDG_CACHE_HOME), BlueSky's working directory.

examples:
  replay-bluesky traces/loss_of_separation-00007961.json
  replay-bluesky --n 3 --index 100 --pz 100 --json
"""


def build_parser() -> Parser:
    p = Parser(prog="replay-bluesky", description=__doc__.split("\n\n")[0].replace("``", "").rstrip(".") + ".",
               epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_inputs(p)
    p.add_argument("--dt", type=positive_float, default=0.5, metavar="S",
                   help="BlueSky's simulation time step in seconds (default 0.5)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--verbose", action="store_true", help="show BlueSky's own messages on stderr")
    return p


def _replay(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = replay_bluesky(**input_options(args), dt=args.dt, verbose=args.verbose)
    emit(report.to_json() if args.json else report.text())
    return EXIT_VIOLATION if report.bluesky_los_pairs else EXIT_HOLDS


main = entry_point("replay-bluesky", _replay)

if __name__ == "__main__":
    sys.exit(main())
