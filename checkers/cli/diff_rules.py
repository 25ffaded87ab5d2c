"""``diff-rules``: what changed, configuration by configuration, from rule set A to rule set B."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from models.lattice import parse_lattice
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES, RightOfWay, load_rules

from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INTERRUPTED,
    EXIT_VIOLATION,
    FUEL_HELP,
    Parser,
    check_distinct,
    check_output_dir,
    entry_point,
    fuel_value,
    nonnegative_int,
    positive_int,
)
from checkers.design.diff import BROKEN, CHANGED, FIXED, diff_rules
from checkers.progress import progress_bar
from checkers.traces.writer import write_counterexample

__all__ = ["main", "build_parser", "rules_arg"]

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
    p.add_argument("--json", action="store_true", help="one JSON object on stdout (keys fixed, broken, changed, examples, ...)")
    p.add_argument("--examples", type=nonnegative_int, default=5, metavar="K", help="examples per class (default 5)")
    p.add_argument("--traces", metavar="DIR", help="write a replayable trace (under B) of each broken configuration")
    p.add_argument("--max-traces", type=positive_int, default=20, metavar="K", help="at most K traces (default 20)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    return p


def rules_arg(text: str) -> RightOfWay:
    """``default`` (the paper's table) or a rules file."""
    return DEFAULT_RULES if text == "default" else load_rules(text)


def _format(doc: dict) -> str:
    ineff = doc["inefficiency"]
    lines = [
        f"diff-rules: {doc['a']} -> {doc['b']} on {doc['lattice']}, N = {doc['n']}, "
        f"{doc['configurations']:,} configurations",
        f"  fixed    {doc['fixed']:>10,}  (A violates, B safe)",
        f"  broken   {doc['broken']:>10,}  (A safe, B violates)",
        f"  changed  {doc['changed']:>10,}  (both violate, differently)",
        f"  same     {doc['same']:>10,}  (both violate identically)",
        f"  safe     {doc['both_safe']:>10,}  (both safe)",
    ]
    if ineff["a"] is not None:
        lines.append(f"  inefficiency over the {doc['both_safe']:,} both keep safe: A {ineff['a']:.4f}, "
                     f"B {ineff['b']:.4f} ({ineff['difference']:+.4f}); B flies longer in {ineff['b_longer']:,}, "
                     f"shorter in {ineff['b_shorter']:,}")
    for cls in (BROKEN, FIXED, CHANGED):
        for ex in doc["examples"][cls]:
            lines.append(f"  {cls} example: configuration {ex['index']}: A {_side(ex['a'])}, B {_side(ex['b'])}")
    return "\n".join(lines)


def _side(side: dict) -> str:
    los = side.get("los")
    if los is None:
        return side["outcome"]
    return f"loss of separation at t = {los['t']} (aircraft {los['aircraft'][0]} and {los['aircraft'][1]}, {los['kind']})"


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    a, b = rules_arg(args.a), rules_arg(args.b)
    if a.name == b.name:
        # Both named alike (e.g. `default default`): tell them apart in the output.
        a, b = a.with_(name=f"A:{a.name}"), b.with_(name=f"B:{b.name}")
    lattice = parse_lattice(args.lattice)
    traces_dir = None
    if args.traces:
        traces_dir = Path(args.traces)
        check_output_dir(traces_dir, option="--traces")  # before the (long) comparison runs
        check_distinct(outputs={"--traces": traces_dir}, inputs={"A": args.a, "B": args.b, "--lattice": args.lattice})
    from models.traffic import ConfigurationSpace

    total = len(ConfigurationSpace(lattice, args.n, min_len=args.min_len))  # bad N: exit 2 here
    show = args.progress if args.progress is not None else sys.stderr.isatty()
    bar = progress_bar(total=2 * total, enabled=show, desc=f"N={args.n} A and B")
    try:
        diff = diff_rules(a, b, lattice=lattice, n=args.n, fuel=args.fuel, min_len=args.min_len,
                          max_examples=args.examples, max_broken=args.max_traces if traces_dir else 0,
                          on_finished=bar.update)
    except KeyboardInterrupt:
        print("diff-rules: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        bar.close()
    doc = diff.to_json()
    written = []
    if traces_dir is not None and diff.broken_results:
        traces_dir.mkdir(parents=True, exist_ok=True)
        resolver = ImplicitResolver(rules=b)
        for result in diff.broken_results:  # the one counterexample writer (re-simulates under B)
            path = write_counterexample(traces_dir, kind=result.violation, configuration=result.configuration,
                                        lattice=lattice, resolver=resolver, resolver_name="implicit",
                                        fuel=args.fuel, min_len=args.min_len)
            written.append(str(path))
    doc["traces"] = written
    print(json.dumps(doc) if args.json else _format(doc))
    if written and not args.json:
        print(f"  traces of broken configurations: {len(written)} in {traces_dir}")
    return EXIT_VIOLATION if diff.counts[BROKEN] else EXIT_HOLDS


main = entry_point("diff-rules", _main)

if __name__ == "__main__":
    sys.exit(main())
