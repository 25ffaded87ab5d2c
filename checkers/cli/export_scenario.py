"""``export-scenario``: a counterexample trace (or any configuration) as a BlueSky scenario.

``export-scenario TRACE --format bluesky`` writes the ``.scn`` file BlueSky loads with
``IC FILE``: the lattice placed on a local tangent plane, one ``CRE`` per aircraft with
waypoints at its vertices, the speed that flies one edge per step, conflict detection on
with the chosen protected zone, resolution off.  ``--n N --index I`` exports configuration
``I`` instead (flown with ``--resolver`` / ``--rules`` / ``--fuel``), so that a safe
configuration can be flown too.  :mod:`checkers.bluesky.scenario` says how it is placed.

The input and placement options are shared with ``replay-bluesky`` (:func:`add_inputs`,
:func:`load_input`).
"""

from __future__ import annotations

import argparse
import sys

from models.errors import OptionError

from checkers.cli.common import (
    EXIT_HOLDS,
    FUEL_HELP,
    AtomicText,
    Parser,
    check_distinct,
    check_output_file,
    emit,
    entry_point,
    fuel_value,
    nonnegative_int,
    positive_int,
)

__all__ = ["main", "add_inputs", "load_input", "input_files", "Input"]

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


class Input:
    """A parsed input: the trace document and what the scenario needs of it."""

    def __init__(self, trace, placement, source: str) -> None:
        from checkers.bluesky.scenario import flights_of

        self.trace = trace
        self.placement = placement
        self.source = source
        self.lattice = trace.lattice
        doc = trace.document
        from resolvers.registry import resolver_names

        # A stay is a hold (a hover) in a perfect-world trace of a resolver that holds (SPEC §11):
        # a hold option of the rules or the round, or a plug-in, which may answer "hold" (§12).
        hovers = doc.get("disturbance") is None and (
            (doc.get("rules") or {}).get("hold", "never") != "never" or bool((doc.get("resolver_options") or {}).get("holds"))
            or doc.get("resolver") not in resolver_names())
        self.flights = flights_of(trace.lattice, doc["steps"], trace.scenario.destinations, hovers=hovers)

    @property
    def end_time(self) -> float:
        return max(f.end for f in self.flights) * self.placement.step_seconds

    def lines(self):
        from checkers.bluesky.scenario import scenario_lines

        return scenario_lines(self.lattice, self.flights, self.placement)

    def header(self) -> list[str]:
        from checkers.bluesky.scenario import ACTYPE, ALTITUDE_FT, cas_from_tas

        pl, doc = self.placement, self.trace.document
        v = doc.get("violation")
        cas = cas_from_tas(pl.speed, ALTITUDE_FT * 0.3048)
        return [
            f"aam-verify scenario of {self.source}",
            f"lattice {doc['lattice']} ({self.lattice.size} vertices), resolver {doc['resolver']}, "
            f"{len(self.flights)} aircraft, outcome {doc.get('outcome')}"
            + (f" ({v['kind']} at t={v['t']}, aircraft {v.get('aircraft')})" if v else ""),
            f"spacing {pl.spacing:g} m, step {pl.step_seconds:g} s: ground speed {pl.speed:.3f} m/s "
            f"(CAS {cas:.3f} m/s at {ALTITUDE_FT:g} ft ISA, no wind), {ACTYPE}",
            f"tangent plane at {pl.reference[0]:.4f} N {pl.reference[1]:.4f} E (vertex (0, 0)); x east, y north",
            f"protected zone radius {pl.pz:g} m, look-ahead one step, resolution off",
            "aircraft k is ACk (k = the trace's aircraft number)",
        ]


def input_files(args) -> dict:
    """The files :func:`load_input` reads, by the option naming them (for :func:`check_distinct`:
    an output must not be one of them)."""
    return {"TRACE": args.trace, "--rules": args.rules, "--lattice": args.lattice}


def load_input(args, prog: str) -> Input:
    """The trace (or configuration) and placement of ``args``; one-line errors for bad input."""
    from checkers.bluesky.scenario import Placement
    from checkers.traces.format import load_trace, parse_trace

    placement = Placement(args.spacing, args.step_seconds, args.pz)  # OptionError when out of range
    config_options = {k: getattr(args, k) for k in ("n", "index", "lattice", "resolver", "rules", "fuel", "min_len")
                      if getattr(args, k) is not None}
    if args.trace is not None:
        if config_options:
            raise OptionError(f"give a TRACE or --n/--index, not both (--{min(config_options).replace('_', '-')})")
        return Input(load_trace(args.trace), placement, args.trace)
    if args.n is None or args.index is None:
        raise OptionError("give a TRACE file, or --n N --index I for a configuration")
    from models.lattice import parse_lattice
    from models.traffic import ConfigurationSpace
    from resolvers.registry import make_resolver
    from resolvers.rules import load_rules

    from checkers.traces.writer import counterexample_document

    lattice = parse_lattice(args.lattice or "hex:2")
    fuel = 20 if args.fuel is None else args.fuel
    min_len = 4 if args.min_len is None else args.min_len
    if fuel < 1 or min_len < 1:
        raise OptionError("--fuel and --min-len must be at least 1")
    space = ConfigurationSpace(lattice, args.n, min_len=min_len)
    if not 0 <= args.index < len(space):
        raise OptionError(f"--index {args.index} is outside the {len(space):,} configurations (0..{len(space) - 1:,})")
    name = args.resolver or "implicit"
    options = {"rules": load_rules(args.rules)} if args.rules is not None else {}
    if name == "strategic":
        options["fuel"] = fuel
    resolver = make_resolver(name, **options)
    doc = counterexample_document(lattice=lattice, configuration=space.unrank(args.index), resolver=resolver,
                                  resolver_name=name, fuel=fuel, min_len=min_len)
    return Input(parse_trace(doc, source=f"configuration {args.index}"), placement,
                 f"configuration {args.index} of N={args.n} on {lattice.spec} ({name})")


def build_parser() -> Parser:
    p = Parser(prog="export-scenario", description=__doc__.split("\n\n")[0].replace("``", "").rstrip(".") + ".",
               epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_inputs(p)
    p.add_argument("--format", choices=("bluesky",), default="bluesky", help="scenario format (default bluesky)")
    p.add_argument("-o", "--output", metavar="FILE.scn", help="write the scenario here (default: standard output)")
    return p


def _export(argv: list[str] | None = None) -> int:
    from checkers.bluesky.scenario import write_scenario_text

    args = build_parser().parse_args(argv)
    if args.output is not None:
        check_output_file(args.output, option="--output")
        check_distinct(outputs={"--output": args.output}, inputs=input_files(args))
    scenario = load_input(args, "export-scenario")
    text = write_scenario_text(scenario.lines(), header=scenario.header())
    if args.output is None:
        emit(text.rstrip("\n"))
        return EXIT_HOLDS
    with AtomicText(args.output, option="--output") as out:
        out.write(text)
    print(f"export-scenario: wrote {args.output} ({len(scenario.flights)} aircraft, "
          f"{scenario.end_time:g} s of flight)", file=sys.stderr)
    return EXIT_HOLDS


main = entry_point("export-scenario", _export)

if __name__ == "__main__":
    sys.exit(main())
