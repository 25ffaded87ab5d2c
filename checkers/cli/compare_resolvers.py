"""``compare-resolvers``: the paper's comparison, as a Markdown report with figures."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Sequence

from models.dynamics import LOSS_OF_SEPARATION
from models.errors import OptionError
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace

from checkers.campaigns.executors import make_executor, parse_scheduler_address
from checkers.campaigns.store import ResultStore, check_store_path
from checkers.progress import show_progress
from checkers.cli.common import (
    EXIT_HOLDS,
    EXIT_VIOLATION,
    Parser,
    check_distinct,
    check_output_dir,
    entry_point,
    positive_int,
)
from checkers.report.claims import RunSummary, evaluate_claims, render_report
from checkers.report.compare import _oracle, _plain_mip, default_specs, run_spec

__all__ = ["main", "build_parser"]


DESCRIPTION = """\
Compare the implicit, collaborative and strategic resolvers on the same exhaustive sets
of traffic configurations (the paper's Section 3, Figures 4-7), check the paper's claims
one by one, measure optimality gaps against the MIP oracle, rule-set variants, larger N
and equity, and write a Markdown report with PNG figures and counterexample traces.
"""

EPILOG = """\
exit status: 0 report written and no main resolver lost separation, 1 report written and
some main resolver lost separation or ran out of fuel, 2 usage or input error.

examples:
  compare-resolvers --n 3 4 -o report/
  compare-resolvers --n 3 4 --slow-sample 5000 --store campaign.sqlite -o docs/report
  compare-resolvers --n 3 --no-variants --large-n --scheduler tcp://127.0.0.1:8786 -o report/
"""


def build_parser() -> Parser:
    p = Parser(prog="compare-resolvers", description=DESCRIPTION, epilog=EPILOG,
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=positive_int, nargs="+", default=[3, 4], metavar="N", help="numbers of aircraft (default 3 4)")
    p.add_argument("--lattice", default="hex:2", metavar="SPEC", help="hex:R, para:WxH or a JSON vertex file (default hex:2)")
    p.add_argument("--fuel", type=positive_int, default=20, metavar="F", help="edges an aircraft may fly (default 20)")
    p.add_argument("--min-len", type=positive_int, default=4, metavar="L", help="minimum plan length (default 4)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="directory of the report (index.md, PNGs, traces)")
    p.add_argument("--slow-sample", type=positive_int, metavar="K",
                   help="strategic runs and the MIP oracle on a sample of K configurations per N (default exhaustive)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of every sample (default 0)")
    p.add_argument("--no-oracle", dest="oracle", action="store_false", help="skip the optimality gaps")
    p.add_argument("--mip-sample", type=int, default=20, metavar="K",
                   help="time the plain MIP (no shortcuts) on K configurations per N (default 20; 0 skips)")
    p.add_argument("--no-variants", dest="variants", action="store_false", help="skip the rule-set variants")
    p.add_argument("--large-n", type=positive_int, nargs="*", metavar="N", default=None,
                   help="larger N for implicit and collaborative (default 5 6 on hex:2, none elsewhere; empty: none)")
    p.add_argument("--large-sample", type=positive_int, metavar="K", help="collaborative at the larger N on a sample of K (implicit stays exhaustive: it has a fast engine)")
    p.add_argument("--note", action="append", default=[], metavar="TEXT",
                   help="a note for the report's Notes section (repeatable): the machine, the occasion")
    p.add_argument("--workers", type=positive_int, metavar="K", help="local worker processes (default: every local core)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run the campaigns on this Dask scheduler")
    p.add_argument("--store", metavar="FILE", help="SQLite results store; a rerun resumes and recomputes nothing stored")
    prog = p.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show progress")
    prog.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")
    return p


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    lattice = parse_lattice(args.lattice)
    ns = sorted(set(args.n))
    large = args.large_n if args.large_n is not None else ([5, 6] if lattice.spec == "hex:2" else [])
    for n in ns + list(large):
        ConfigurationSpace(lattice, n, min_len=args.min_len)  # fail early, one line, on an impossible N
    if args.mip_sample < 0:
        raise OptionError(f"--mip-sample must be ≥ 0, got {args.mip_sample}")
    # Everything is checked before anything is created: a refused run leaves no report
    # directory and no store behind.
    out = check_output_dir(args.output, option="-o")
    if args.scheduler is not None:
        parse_scheduler_address(args.scheduler)
    check_distinct(outputs={"--store": args.store, "-o": args.output}, inputs={"--lattice": args.lattice})
    show = show_progress(args.progress)
    store = None
    if args.store is not None:
        check_store_path(args.store)
    executor = make_executor(workers=args.workers, scheduler=args.scheduler, total=10**9)
    try:
        if args.store is not None:
            store = ResultStore(args.store)
        out.mkdir(parents=True, exist_ok=True)
    except BaseException:
        executor.close()
        if store is not None:
            store.close()
        raise
    from checkers.campaigns.executors import local_cores

    oracle_workers = args.workers or local_cores()
    runs: list[RunSummary] = []
    plain_mip: dict = {}
    try:
        oracles = {}
        if args.oracle:
            for n in ns:
                oracles[n] = _oracle(lattice, n, fuel=args.fuel, min_len=args.min_len, sample=args.slow_sample,
                                     seed=args.seed, workers=oracle_workers, show=show)
        plain_mip = {str(n): _plain_mip(lattice, n, fuel=args.fuel, min_len=args.min_len, k=args.mip_sample,
                                        seed=args.seed) for n in ns} if args.mip_sample > 0 else {}
        specs = default_specs(ns, slow_sample=args.slow_sample, variants=args.variants, large_ns=large,
                              large_sample=args.large_sample)
        for spec in specs:
            runs.append(run_spec(spec, lattice=lattice, fuel=args.fuel, min_len=args.min_len, seed=args.seed, out=out,
                                 executor=executor, store=store, oracle=oracles.get(spec.n) if spec.group == "main" else None,
                                 show=show))
    finally:
        executor.close()
        if store is not None:
            store.close()
    context = {
        "command": _command_line(argv if argv is not None else sys.argv[1:]),
        "plain_mip": plain_mip,
        "notes": list(args.note),
        "lattice": lattice.spec, "fuel": args.fuel, "min_len": args.min_len, "n": ns, "large_n": list(large),
        "note": "Compute times are wall-clock per configuration of the resolution alone (simulate engine), "
                "measured on whatever machine ran the command; only their ratios are meaningful.",
        "variants_note": "Variants and larger N are checked with the same campaign layer; the implicit runs without "
                         "look-ahead use the explicit-state engine (same results as the simulator, faster), so their "
                         "compute times are not comparable and are not reported.",
    }
    index = render_report(out, runs, ns=ns, context=context)
    print(f"compare-resolvers: report written to {index}")
    for claim in evaluate_claims(runs, ns, plain_mip):
        mark = {True: "holds", False: "DOES NOT HOLD", None: "not judged"}[claim.holds]
        print(f"  {mark:>13}  {claim.text}")
    bad = any(r.group == "main" and (r.metrics["outcomes"][LOSS_OF_SEPARATION] or r.metrics["outcomes"]["fuel_emergency"])
              for r in runs)
    return EXIT_VIOLATION if bad else EXIT_HOLDS


def _command_line(argv: Sequence[str]) -> str:
    """The command as typed, less its ``--note`` texts (they are printed under Notes)."""
    kept, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--note":
            skip = True
        elif not a.startswith("--note="):
            kept.append(a)
    return " ".join(["compare-resolvers", *map(shlex.quote, kept)])


main = entry_point("compare-resolvers", _main)

if __name__ == "__main__":
    sys.exit(main())
