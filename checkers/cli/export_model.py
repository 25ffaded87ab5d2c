"""``export-model``: write the implicit rules' transition system for another model checker."""

from __future__ import annotations

import sys

from models.errors import OptionError
from models.lattice import parse_lattice
from resolvers.rules import load_rules

from checkers.cli.common import (
    EXIT_HOLDS,
    FUEL_HELP,
    Parser,
    check_distinct,
    check_output_file,
    entry_point,
    fuel_value,
    nonnegative_int,
    positive_int,
    write_text,
)
from checkers.explore.spin.promela import LIVELOCK_MACRO, promela_model

__all__ = ["build_parser", "main"]

FORMATS = ("promela", "prism")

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
"""


def build_parser() -> Parser:
    import argparse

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
    p.add_argument("--equipped", metavar="LIST", help="prism: a mixed fleet (SPEC §13), the aircraft in LIST negotiate")
    p.add_argument("-o", "--output", metavar="FILE", help="write here instead of standard output")
    return p


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.output is not None:  # refused before the model is built, and never over an input
        check_output_file(args.output, option="-o")
        check_distinct(outputs={"-o": args.output}, inputs={"--rules": args.rules, "--lattice": args.lattice})
    if args.format == "prism":
        return _prism(args, argv)
    if (args.p_delay is not None or args.resolver is not None or args.parametric or args.p_lost is not None
            or args.equipped is not None):
        raise OptionError("--p-delay, --p-lost, --equipped, --parametric and --resolver are for --format prism (the "
                          "Promela model is the implicit rules')")
    lattice = parse_lattice(args.lattice)
    rules = load_rules(args.rules)
    command = "export-model " + " ".join(sys.argv[1:] if argv is None else argv)
    model = promela_model(lattice=lattice, n=args.n, rules=rules, fuel=args.fuel, min_len=args.min_len,
                          indices=None if args.index is None else [args.index], command=command)
    if args.output is None:
        sys.stdout.write(model.text)
        return EXIT_HOLDS
    write_text(args.output, model.text, option="-o")  # whole or not at all
    print(f"export-model: wrote {args.output} ({model.configurations:,} configuration"
          f"{'s' if model.configurations != 1 else ''}, {model.text.count(chr(10)):,} lines)", file=sys.stderr)
    return EXIT_HOLDS


def _prism(args, argv) -> int:
    """``--format prism``: one configuration's DTMC under random delays (:mod:`checkers.probability.prism`)."""
    from models.errors import ConfigurationError
    from models.state import Scenario
    from models.traffic import ConfigurationSpace
    from resolvers.registry import make_resolver

    from checkers.probability.base import parse_probability
    from checkers.probability.chain import compiled_chain, compiled_refusal, reference_chain
    from checkers.probability.prism import prism_model

    if args.p_lost is not None:  # SPEC §13: the probability is the loss probability
        if args.p_delay is not None or args.parametric:
            raise OptionError("--p-lost is the model's one probability: no --p-delay or --parametric with it")
        args.p_delay = args.p_lost
    if args.parametric and args.p_delay is not None:
        raise OptionError("--parametric leaves p undefined: it takes no --p-delay")
    if args.p_delay is None and not args.parametric:
        raise OptionError("--format prism needs --p-delay P (the delay probability, e.g. 0.05 or 1/20) or --parametric")
    if args.index is None:
        raise OptionError("--format prism writes one configuration: give --index I")
    p = None if args.parametric else parse_probability(args.p_delay)
    lattice = parse_lattice(args.lattice)
    space = ConfigurationSpace(lattice, args.n, min_len=args.min_len)
    if args.index >= len(space):
        raise ConfigurationError(f"--index {args.index}: N={args.n} has {len(space):,} configurations (0..{len(space) - 1})")
    name = args.resolver or "implicit"
    options = {"rules": load_rules(args.rules)} if args.rules is not None else {}
    if name == "strategic":
        options["fuel"] = args.fuel
    if args.equipped is not None or args.p_lost is not None:  # a mixed fleet: check-probability's one reading
        from checkers.cli.check_probability import _resolver as fleet

        args.resolver, args.n = name, space.n
        resolver = fleet(args)
    else:
        resolver = make_resolver(name, **options)
    scenario = Scenario.of(lattice, space.unrank(args.index))
    if args.p_lost is not None:
        chain = reference_chain(scenario, resolver.coordinated(scenario), fuel=args.fuel)
    elif compiled_refusal(resolver, lattice, args.n) is None:
        chain = compiled_chain(scenario, resolver, fuel=args.fuel)
    else:
        chain = reference_chain(scenario, resolver.disturbed_policy(scenario), fuel=args.fuel)
    command = "export-model " + " ".join(sys.argv[1:] if argv is None else argv)
    text = prism_model(chain, p, lattice=lattice, index=args.index, resolver_name=name, command=command)
    if args.output is None:
        sys.stdout.write(text)
        return EXIT_HOLDS
    write_text(args.output, text, option="-o")  # whole or not at all
    print(f"export-model: wrote {args.output} (configuration {args.index}, {chain.states + 3:,} states, "
          f"{text.count(chr(10)):,} lines)", file=sys.stderr)
    return EXIT_HOLDS


main = entry_point("export-model", _main)

if __name__ == "__main__":
    sys.exit(main())
