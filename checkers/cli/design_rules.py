"""``design-rules``: search a space of right-of-way tables for the safest, most efficient one."""

from __future__ import annotations

import argparse
import sys

from checkers.api import design_rules
from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INTERRUPTED,
    EXIT_VIOLATION,
    FUEL_HELP,
    Parser,
    entry_point,
    fuel_value,
    int_at_least,
    nonnegative_int,
    positive_int,
    sample_size,
)
from checkers.vocabulary import HOLDS

__all__ = ["main", "build_parser"]

DESCRIPTION = """\
Search a space of right-of-way tables of the implicit resolver (angle actions, head-on
set and reference, give-way turn, re-choice order and length, fallback, look-ahead).

Every candidate is first put to the Z3 pairwise proof on the lattice (two aircraft never
lose separation; exactly one gives way in every conflict): a refuted candidate is pruned.
The survivors are evaluated exhaustively at the smallest N, and only the --keep best there
(fewest violations, then least inefficiency) go on to the next, dearer N.  The ranking puts
safety with fewer aircraft first: violations at each N from the smallest up, then
inefficiency.  Writes into DIR:

  index.md          the ranking: losses / fuel emergencies / inefficiency per N, proof status
  pareto.png        violations against inefficiency, one panel per N
  candidates.jsonl  one record per candidate with its full rule table
  best-1.toml ...   the best tables as rules files (check-safety --rules DIR/best-1.toml)

The space is a TOML/JSON file of blocks of axes (docs/design.md); the default space
(--show-space prints its size) runs in about half an hour on hex:2 with --n 3 4 5.
"""

EPILOG = """\
exit status: 0 the best table has no violation at any N evaluated, 1 every table
reaching the last N violates there (the ranking is still written), 2 usage or input
error (nothing written), 130 interrupted (nothing written; --store keeps the progress).

examples:
  design-rules --n 3 4 -o design/
  design-rules --n 3 4 5 -o design/ --store design.sqlite     # interrupt and rerun: it resumes
  design-rules --n 3 4 -o out/ --space my-space.toml --keep 50
  design-rules --show-space
"""


def build_parser() -> Parser:
    p = Parser(prog="design-rules", description=DESCRIPTION, epilog=EPILOG,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int_at_least(2), nargs="+", default=[3, 4], metavar="N",
                   help="numbers of aircraft, evaluated in increasing order (default 3 4)")
    p.add_argument("-o", "--out", metavar="DIR", help="output directory (created if missing)")
    p.add_argument("--space", metavar="FILE",
                   help="rule space file (TOML or JSON; default: the built-in space); builtin:robustness is a space of "
                        "tables meant to tolerate delays (the no-following option of SPEC §5); builtin:holds crosses the hold "
                        "options (SPEC §11) with the rest of the table")
    p.add_argument("--store", metavar="FILE", help="SQLite cache of proofs and evaluations: a rerun resumes from it")
    p.add_argument("--keep", type=positive_int, nargs="+", default=[200, 25], metavar="K",
                   help="at most K candidates advance from each N to the next, one K per step "
                        "(default 200 25; the last K repeats): the fewest violations, then the least inefficiency")
    p.add_argument("--lattice", default="hex:2", metavar="SPEC", help="hex:R, para:WxH or a JSON vertex file (default hex:2)")
    p.add_argument("--fuel", type=fuel_value, default=20, metavar="F", help=FUEL_HELP)
    p.add_argument("--min-len", type=positive_int, default=4, metavar="L", help="minimum flight-plan length (default 4)")
    p.add_argument("--proof-timeout", type=positive_int, default=60, metavar="S",
                   help="seconds per Z3 obligation (default 60); unknown is recorded, never pruned")
    p.add_argument("--generic-max-n", type=positive_int, default=4, metavar="N",
                   help="evaluate tables that no fast engine (summary, kernel) runs up to N only (default 4); "
                        "today the no-following tables (following = give_way, as in builtin:robustness), which the "
                        "reference simulator flies one Python run per configuration (hex:2: ~5 s at N = 3, ~60 s at "
                        "N = 4). Look-ahead 2 tables run on the fast engines and are not limited")
    p.add_argument("--robustness", action="store_true",
                   help="also count, per table and N, the configurations not robust to one delay (SPEC §10), rank "
                        "them in index.md and draw them on pareto.png; by the branching explorer a table costs ~1.5 s at "
                        "N = 2 (exhaustive) and ~1-2 s per 500 configurations at N = 3 or 4 (measured, shared machine)")
    p.add_argument("--mixing", action="store_true",
                   help="also count, per table and N, the configurations that fail (loss of separation or fuel "
                        "emergency) under some non-empty proper equipped set when the unequipped fly the table "
                        "(check-safety --equipped mixed, SPEC §13), and rank them in index.md; exhaustive on the "
                        "compiled kernel, ~2-3 s per table at N = 4 (measured, shared machine); tables the kernel "
                        "does not fly (no-following) are recorded as not evaluated, with the reason")
    p.add_argument("--robustness-sample", type=sample_size, default=500, metavar="K",
                   help="configurations per table and N for --robustness where a space has more "
                        "(a seeded sample, --seed; default 500; 'all': exhaustive)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the --robustness sample (default 0)")
    p.add_argument("--limit", type=nonnegative_int, metavar="K", help="only the first K candidates of the space (a quick look)")
    p.add_argument("--show-space", action="store_true", help="print the space's blocks and size, and exit")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bars on stderr (default: when stderr is a terminal)")
    p.add_argument("--quiet", action="store_true", help="same as --no-progress")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object instead of the summary lines: the figures of the best tables, the "
                        "candidates pruned and evaluated per N, the files written (the to_dict() of "
                        "checkers.design_rules; with --show-space the space's blocks and size)")
    return p


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        report = design_rules(n=args.n, out=args.out, space=args.space, store=args.store, keep=args.keep,
                              lattice=args.lattice, fuel=args.fuel, min_len=args.min_len,
                              proof_timeout=args.proof_timeout, generic_max_n=args.generic_max_n,
                              robustness=args.robustness, mixing=args.mixing, robustness_sample=args.robustness_sample,
                              seed=args.seed, limit=args.limit, show_space=args.show_space, progress=args.progress,
                              quiet=args.quiet)
    except KeyboardInterrupt:
        print("design-rules: interrupted; nothing written" + (f" (progress kept in {args.store})" if args.store else ""),
              file=sys.stderr)
        return EXIT_INTERRUPTED
    print(report.to_json() if args.json else report.text())
    return EXIT_HOLDS if report.verdict == HOLDS else EXIT_VIOLATION


main = entry_point("design-rules", _main)

if __name__ == "__main__":
    sys.exit(main())
