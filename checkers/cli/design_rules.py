"""``design-rules``: search a space of right-of-way tables for the safest, most efficient one."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from models.errors import OptionError
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace

from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_INTERRUPTED,
    EXIT_VIOLATION,
    FUEL_HELP,
    Parser,
    check_distinct,
    check_output_dir,
    check_output_file,
    entry_point,
    fuel_value,
    int_at_least,
    nonnegative_int,
    positive_int,
    sample_size,
)
from checkers.design.output import fmt_evaluation, fmt_mixing, fmt_robustness, write_outputs
from checkers.design.search import DesignStore, run_search
from checkers.design.space import builtin_space, default_space, load_space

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
    return p


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.space and args.space.startswith("builtin:"):
        space = builtin_space(args.space.split(":", 1)[1])
    else:
        space = load_space(args.space) if args.space else default_space()
    if args.show_space:
        sizes = space.size_by_block()
        for block, k in sizes.items():
            print(f"{block}: {k}")
        print(f"distinct tables: {len(space.candidates())}")
        return EXIT_HOLDS
    if not args.out:
        raise OptionError("-o/--out DIR is required (where the ranking is written)")
    out = Path(args.out)
    # Refused now, not after half an hour of search: /proc/x, a file, a folder that takes no files.
    check_output_dir(out, option="-o")
    if args.store:
        check_output_file(args.store, option="--store")
    check_distinct(outputs={"-o": out, "--store": args.store},
                   inputs={"--space": args.space, "--lattice": args.lattice})
    ns = sorted(set(args.n))
    lattice = parse_lattice(args.lattice)
    for n in ns:
        ConfigurationSpace(lattice, n, min_len=args.min_len)  # N too large for the lattice: exit 2 now
    keep = list(args.keep) + [args.keep[-1]] * max(0, len(ns) - 1 - len(args.keep))
    if args.limit is not None:
        cands = space.candidates()[: args.limit]
        space = _Limited(space, cands)
    store = DesignStore(args.store) if args.store else None
    try:
        result = run_search(space, lattice=lattice, ns=ns, fuel=args.fuel, min_len=args.min_len, keep=keep[: len(ns) - 1],
                            store=store, progress=(sys.stderr.isatty() if args.progress is None else args.progress) and not args.quiet,
                            proof_timeout=float(args.proof_timeout), generic_max_n=args.generic_max_n,
                            robustness=args.robustness, robustness_sample=args.robustness_sample, robustness_seed=args.seed,
                            mixing=args.mixing)
    except KeyboardInterrupt:
        print("design-rules: interrupted; nothing written" + (f" (progress kept in {args.store})" if store else ""),
              file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if store:
            store.close()
    write_outputs(result, out)
    best = result.best
    last = ns[-1]
    print(f"design-rules: {len(result.ranked)} candidates, {sum(r.pruned for r in result.ranked)} pruned by the "
          f"pairwise proof, {len(result.reached(last))} evaluated at N = {last}; {result.seconds:.0f} s; wrote {out}/index.md")
    if best is None:
        print("design-rules: no candidate survived the pairwise proof")
        return EXIT_VIOLATION
    cells = ", ".join(f"N = {n}: {fmt_evaluation(best.evaluations.get(n))}" for n in ns)
    print(f"best: {best.candidate.name} ({best.candidate.label}); {cells} (losses / fuel emergencies / inefficiency)")
    for n in ns:
        b = result.best_at(n)
        if b is not None and b is not best:
            print(f"fewest violations at N = {n}: {b.candidate.name} ({b.candidate.label}); "
                  f"{fmt_evaluation(b.evaluations[n])}")
    robust = result.most_robust()
    if robust:
        top = robust[0]
        figures = ", ".join(f"N = {n}: {fmt_robustness(top.robustness[n])}" for n in sorted(top.robustness))
        print(f"most delay-robust: {top.candidate.name} ({top.candidate.label}); not robust to one delay {figures}; "
              "undisturbed " + ", ".join(f"N = {n}: {fmt_evaluation(top.evaluations.get(n))}" for n in ns))
    mixing = result.best_mixing()
    if mixing:
        top = mixing[0]
        figures = ", ".join(f"N = {n}: {fmt_mixing(top.mixing[n])}" for n in sorted(top.mixing))
        print(f"best mixing: {top.candidate.name} ({top.candidate.label}); fail mixed {figures}")
    clean = all(e.violations == 0 for e in best.evaluations.values()) and last in best.evaluations
    return EXIT_HOLDS if clean else EXIT_VIOLATION


class _Limited:
    """A space cut to its first candidates (``--limit``): same name, blocks and description."""

    def __init__(self, space, cands) -> None:
        self._space, self._cands = space, cands
        self.name, self.description, self.source = space.name, space.description, space.source

    def candidates(self):
        return list(self._cands)

    def size_by_block(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for c in self._cands:
            out[c.block] = out.get(c.block, 0) + 1
        return out


main = entry_point("design-rules", _main)

if __name__ == "__main__":
    sys.exit(main())
