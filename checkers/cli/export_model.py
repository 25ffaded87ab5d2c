"""``export-model``: write the implicit rules' transition system for another model checker."""

from __future__ import annotations

import sys

from checkers.api import export_model
from checkers.api.export import FORMATS, LIVELOCK_MACRO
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

__all__ = ["build_parser", "main"]

DESCRIPTION = f"""\
Write the transition system of N aircraft under the implicit right-of-way rules (SPEC §3-§5)
as a model for another model checker, generated from the same lattice, navigation tables,
rule table and configurations as every other engine of the toolkit.

promela: one SPIN model with two checks. By default a loss of separation and a fuel
emergency are assertions; compiled with -D{LIVELOCK_MACRO} the time and the fuel leave the state and
a livelock is a non-progress cycle.  The initial state is a nondeterministic choice over
every configuration (in canonical order), or the one given by --index.

prism: one configuration (--index) under random delays (SPEC §10): each airborne aircraft
is a step late in each step with probability --p-delay; a DTMC with the labels "los",
"fuel" and "safe", for PRISM or Storm (P=? [F "los"]).  Its variables are the time, each
aircraft's vertex and heading, and how the run ended; the decided moves are comments
beside each command.  --resolver picks the resolver (default implicit).
"""

EPILOG = f"""\
examples:
  export-model --format promela --n 3 -o n3.pml
  spin -a n3.pml && gcc -O2 -DSAFETY -o pan pan.c && ./pan          # assertions
  spin -D{LIVELOCK_MACRO} -a n3.pml && gcc -O2 -DNP -o pan pan.c && ./pan -l   # non-progress cycles
  spin -t n3.pml                                                    # replay a trail
  export-model --format promela --n 4 --index 7961 --rules my-rules.toml -o c7961.pml
  export-model --format prism --n 2 --index 0 --p-delay 1/20 -o c0.prism
  export-model --format prism --parametric --n 2 --index 0 -o c0p.prism   # p undefined
  storm --prism c0.prism --prop 'P=? [F "los"]'                     # or prism c0.prism -pf ...

check-safety --engine spin runs both checks and turns SPIN's trail into a trace.
exit status: 0 written, 2 usage or input error (nothing written).
--json prints the figures (configurations, states, lines) as JSON, as checkers.export_model returns them.
"""


def build_parser() -> Parser:
    import argparse

    from checkers.cli.common import equipped_value

    p = Parser(prog="export-model", description=DESCRIPTION, epilog=EPILOG,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--format", required=True, choices=FORMATS, help="model language (promela: SPIN)")
    p.add_argument("--n", type=positive_int, required=True, metavar="N", help="number of aircraft")
    p.add_argument("--lattice", default="hex:2", metavar="SPEC",
                   help="hex:R, para:WxH or a JSON vertex file (default hex:2)")
    p.add_argument("--rules", metavar="FILE", help="right-of-way rules file (TOML or JSON); default the paper's")
    p.add_argument("--fuel", type=fuel_value, default=20, metavar="F", help=FUEL_HELP)
    p.add_argument("--min-len", type=positive_int, default=4, metavar="L",
                   help="minimum flight-plan length in edges (default 4)")
    p.add_argument("--index", type=nonnegative_int, metavar="I",
                   help="only configuration I (canonical index) instead of all of them")
    p.add_argument("--p-delay", metavar="P", help="prism: the delay probability, a decimal or a fraction (1/20)")
    p.add_argument("--parametric", action="store_true", help="prism: p as an undefined constant (a parametric DTMC "
                   "for Storm's or PRISM's parametric engine); not with --p-delay")
    p.add_argument("--resolver", default=None, metavar="NAME", help="prism: the conflict resolver (default implicit)")
    p.add_argument("--p-lost", metavar="Q", help="prism, instead of --p-delay (SPEC §13): each equipped airborne aircraft "
                   "loses its coordination round with probability Q per step; with --resolver collaborative or --equipped")
    p.add_argument("--equipped", type=equipped_value, metavar="LIST", help="prism: a mixed fleet (SPEC §13), the aircraft in LIST negotiate")
    p.add_argument("-o", "--output", metavar="FILE", help="write here instead of standard output")
    p.add_argument("--json", action="store_true", help="print what was written as JSON (the model itself too when "
                   "there is no -o) instead of the model or the line on stderr")
    return p


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = export_model(format=args.format, n=args.n, lattice=args.lattice, rules=args.rules, fuel=args.fuel,
                          min_len=args.min_len, index=args.index, p_delay=args.p_delay, parametric=args.parametric,
                          resolver=args.resolver, p_lost=args.p_lost,
                          equipped=args.equipped,
                          output=args.output, command="export-model " + " ".join(sys.argv[1:] if argv is None else argv))
    if args.json:
        emit(report.to_json())
    elif args.output is None:
        sys.stdout.write(report.model)
    else:
        print(f"export-model: {report.summary()}", file=sys.stderr)
    return EXIT_HOLDS


main = entry_point("export-model", _main)

if __name__ == "__main__":
    sys.exit(main())
