"""``diff-rules``: what changed, configuration by configuration, from rule set A to rule set B."""

from __future__ import annotations

import argparse
import sys

from checkers.api import diff_rules
from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INTERRUPTED,
    EXIT_VIOLATION,
    FUEL_HELP,
    Parser,
    entry_point,
    fuel_value,
    nonnegative_int,
    positive_int,
)
from checkers.vocabulary import VIOLATION

__all__ = ["main", "build_parser"]

DESCRIPTION = """\
Fly every configuration of N aircraft under right-of-way table A and under table B (the
implicit resolver) and say, configuration by configuration, what changed:

  fixed    A violates (loss of separation or fuel emergency), B is safe
  broken   A is safe, B violates
  changed  both violate, differently (another kind, or another first loss)

plus the inefficiency of A and B over the configurations both keep safe.  Either side may
be `default`, the paper's table.
"""

EPILOG = """\
exit status: 0 nothing broke, 1 at least one configuration broke (B violates where A was
safe), 2 usage or input error.

examples:
  diff-rules default examples/weak-rules.toml --n 2
  diff-rules default design/best-1.toml --n 4 --json
  diff-rules old.toml new.toml --n 3 --traces broken/
"""


def build_parser() -> Parser:
    p = Parser(prog="diff-rules", description=DESCRIPTION, epilog=EPILOG,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("a", metavar="A", help="rule set A: a rules file (TOML/JSON) or `default`")
    p.add_argument("b", metavar="B", help="rule set B: a rules file (TOML/JSON) or `default`")
    p.add_argument("--n", type=positive_int, required=True, metavar="N", help="number of aircraft")
    p.add_argument("--lattice", default="hex:2", metavar="SPEC", help="hex:R, para:WxH or a JSON vertex file (default hex:2)")
    p.add_argument("--fuel", type=fuel_value, default=20, metavar="F", help=FUEL_HELP)
    p.add_argument("--min-len", type=positive_int, default=4, metavar="L", help="minimum flight-plan length (default 4)")
    p.add_argument("--json", action="store_true",
                   help="one JSON object on stdout (keys fixed, broken, changed, examples, traces, ...): the "
                        "to_dict() of checkers.diff_rules")
    p.add_argument("--examples", type=nonnegative_int, default=5, metavar="K", help="examples per class (default 5)")
    p.add_argument("--traces", metavar="DIR", help="write a replayable trace (under B) of each broken configuration")
    p.add_argument("--max-traces", type=positive_int, default=20, metavar="K", help="at most K traces (default 20)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    return p


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        report = diff_rules(args.a, args.b, n=args.n, lattice=args.lattice, fuel=args.fuel, min_len=args.min_len,
                            examples=args.examples, traces=args.traces, max_traces=args.max_traces,
                            progress=args.progress)
    except KeyboardInterrupt:
        print("diff-rules: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(report.to_json() if args.json else report.text())
    return EXIT_VIOLATION if report.verdict == VIOLATION else EXIT_HOLDS


main = entry_point("diff-rules", _main)

if __name__ == "__main__":
    sys.exit(main())
