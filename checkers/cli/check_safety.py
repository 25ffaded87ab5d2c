"""``check-safety``: check every traffic configuration for loss of separation and fuel emergency."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from models.dynamics import FUEL_EMERGENCY, LATE, LIVELOCK, LOSS_OF_SEPARATION, SAFE
from models.errors import OptionError
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import RESOLVERS, make_resolver
from resolvers.rules import load_rules

from checkers.results import Tally, run_configuration
from checkers.explore.chunks import ENGINES
from checkers.campaigns.jobs import Job
from checkers.campaigns.executors import make_executor, run_campaign
from checkers.progress import progress_bar
from checkers.cli.common import EXIT_HOLDS, EXIT_VIOLATION, Parser, entry_point, nonnegative_int, positive_int
from checkers.campaigns.oracle import OracleTally, gap_fields
from checkers.traces.format import los_json, run_to_trace, trace_filename, write_trace

__all__ = ["main", "build_parser", "record_json"]

DESCRIPTION = """\
Check every traffic configuration of N aircraft on a lattice airspace for loss of
separation and fuel emergency, under one conflict resolver (SPEC §2-§8).

Each configuration is flown from t = 0 (one edge per step, no holds) until every aircraft
has landed, two lose separation (same vertex, or a swap along an edge), or the fuel runs
out.  Fuel emergencies are split into livelock (the collective state repeats) and late.
"""

EPILOG = """\
exit status: 0 no violation, 1 a loss of separation or fuel emergency was found,
2 usage or input error, 3 inconclusive: Z3 answered unknown (--engine smt), or a run
contradicts the proven optimum (--oracle: a bug).

examples:
  check-safety --n 3
  check-safety --n 4 --json --results n4.jsonl --traces traces/
  check-safety --n 6 --sample 2000 --seed 1
  check-safety --n 3 --rules my-rules.toml --lattice para:5x4
  check-safety --n 5 --store n5.sqlite          # kill it and run it again: it resumes
  check-safety --n 6 --scheduler tcp://127.0.0.1:8786
"""


def build_parser() -> Parser:
    import argparse

    p = Parser(
        prog="check-safety",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--n", type=positive_int, default=3, metavar="N", help="number of aircraft (default 3)")
    p.add_argument(
        "--lattice",
        default="hex:2",
        metavar="SPEC",
        help="hex:R, para:WxH or a JSON vertex file (default hex:2, the paper's 19 vertices)",
    )
    p.add_argument(
        "--resolver",
        default="implicit",
        metavar="NAME",
        help=f"conflict resolver: {', '.join(sorted(RESOLVERS))} (default implicit)",
    )
    p.add_argument("--rules", metavar="FILE", help="right-of-way rules file (TOML or JSON) for the implicit resolver")
    p.add_argument("--fuel", type=positive_int, default=20, metavar="F", help="edges an aircraft may fly (default 20)")
    p.add_argument(
        "--min-len", type=positive_int, default=4, metavar="L", help="minimum flight-plan length in edges (default 4)"
    )
    p.add_argument(
        "--engine",
        default="auto",
        metavar="NAME",
        help=f"how to check: {', '.join(sorted(ENGINES))}, smt (Z3 bounded model checking, see --depth), "
        "or auto (default): explicit where the resolver "
        "has the explorer's vectorised fast path, the run is local without --store and has at most "
        "4,000,000 configurations, else simulate",
    )
    p.add_argument(
        "--depth",
        type=positive_int,
        metavar="K",
        help="with --engine smt: bounded model checking with Z3 up to K steps (default: the fuel)",
    )
    p.add_argument(
        "--smt-search",
        choices=("configurations", "symbolic"),
        default="configurations",
        help="with --engine smt: one query per configuration (default), or all configurations "
        "at once per depth (for small depths)",
    )
    p.add_argument("--json", action="store_true", help="print only the JSON summary on stdout")
    p.add_argument("--results", metavar="FILE.jsonl", help="write one JSON record per configuration")
    p.add_argument("--traces", metavar="DIR", help="write counterexample traces (aam-trace/1) into DIR")
    p.add_argument(
        "--max-traces",
        type=nonnegative_int,
        default=5,
        metavar="K",
        help="traces per violation kind (loss_of_separation, livelock, fuel_emergency); default 5",
    )
    p.add_argument("--sample", type=positive_int, metavar="K", help="check K configurations drawn without replacement")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of --sample (default 0)")
    p.add_argument(
        "--workers", type=positive_int, metavar="K", help="local worker processes (default: every local core)"
    )
    p.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler instead of local cores"
    )
    p.add_argument(
        "--store", metavar="FILE", help="SQLite file the results are written to as they arrive; rerun to resume"
    )
    p.add_argument(
        "--all-priorities",
        action="store_true",
        help="check every priority order the aircraft might have agreed on (explicit-state explorer); "
        "report which orders fail",
    )
    p.add_argument(
        "--oracle",
        action="store_true",
        help="also compute the strategic optimum of every configuration (SPEC §7) and each run's gap to it",
    )
    p.add_argument(
        "--solver", default="cbc", choices=("cbc", "highs"),
        help="MIP solver of the strategic resolver and --oracle (default cbc)",
    )
    p.add_argument(
        "--time-limit", type=float, default=60.0, metavar="S",
        help="seconds per MIP solve; a solve stopped by it is reported as unknown (default 60)",
    )
    prog = p.add_mutually_exclusive_group()
    prog.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show progress")
    prog.add_argument("--no-progress", dest="progress", action="store_false", help="never show progress")
    return p


def record_json(result, lattice) -> dict:
    """One ``--results`` line (JSON Lines record) for a :class:`ConfigResult`."""
    conf = result.configuration
    return {
        "index": conf.index,
        "aircraft": [
            {"origin": list(lattice.coords[p.origin]), "destination": list(lattice.coords[p.destination]), "priority": k}
            for k, p in enumerate(conf.plans)
        ],
        "outcome": result.outcome,
        "subkind": result.subkind,
        "flown": list(result.flown),
        "los": None if result.los is None else los_json(lattice, result.los),
    }


def _format_summary(summary: dict, sample: str) -> str:
    o = summary["outcomes"]
    n = summary["configurations"]

    def pct(k: int) -> str:
        return f"{100 * k / n:8.3f} %" if n else ""

    ineff = summary["inefficiency"]
    lines = [
        f"check-safety: {summary['resolver']} resolver on {summary['lattice']} ({summary['vertices']} vertices), "
        f"N={summary['n']}, fuel {summary['fuel']}, minimum plan length {summary['min_len']}",
        f"  configurations       {n:>10,}  ({sample})",
        f"  safe                 {o[SAFE]:>10,}  {pct(o[SAFE])}",
        f"  loss of separation   {o[LOSS_OF_SEPARATION]:>10,}  {pct(o[LOSS_OF_SEPARATION])}",
        f"  fuel emergency       {o[FUEL_EMERGENCY]:>10,}  {pct(o[FUEL_EMERGENCY])}"
        f"  (livelock {o[LIVELOCK]:,}, late {o[LATE]:,})",
        f"  mean inefficiency    {ineff:>10.4f}" if ineff is not None else "  mean inefficiency           n/a",
        f"  compute / config     {1000 * summary['compute_seconds_mean']:>10.3f} ms",
        f"  elapsed              {summary['elapsed_seconds']:>10.2f} s",
    ]
    if summary.get("explorer"):
        ex = summary["explorer"]
        lines.append(f"  states generated     {ex['states_generated']:>10,}  distinct {ex['distinct_states']:,} "
                     f"({ex.get('path', 'generic')} path)")
        lines.append(f"  states / second      {ex['states_per_second']:>10,.0f}  peak memory {ex['peak_memory_mb']:.0f} MiB")
    if summary.get("oracle"):
        lines += _format_oracle(summary["oracle"])
    if summary.get("traces"):
        lines.append(f"  traces written       {len(summary['traces']):>10}  ({summary['traces_dir']})")
    if o[LOSS_OF_SEPARATION] or o[FUEL_EMERGENCY]:
        first = summary.get("first_violation")
        lines.append(f"VIOLATION: {o[LOSS_OF_SEPARATION]:,} loss of separation, {o[FUEL_EMERGENCY]:,} fuel emergency"
                     + (f"; first at configuration {first}" if first is not None else ""))
    else:
        lines.append("HOLDS: no loss of separation and no fuel emergency in any configuration checked")
    return "\n".join(lines)


def _format_oracle(o: dict) -> list[str]:
    s = o["statuses"]
    methods = ", ".join(f"{k} {v:,}" for k, v in o["methods"].items())
    lines = [
        f"  oracle optimum       {s['optimal']:>10,}  optimal, {s['infeasible']:,} infeasible, {s['unknown']:,} unknown"
        f"  ({methods}; MIP mean {1000 * o['mip_seconds_mean']:.1f} ms)",
    ]
    if o["compared"]:
        lines.append(
            f"  gap to optimum       {o['gap_mean']:>10.4f}  mean over {o['compared']:,} safe runs, max {o['gap_max']}, "
            f"ratio {o['ratio_mean']:.4f}, {o['at_optimum']:,} at the optimum"
        )
    return lines


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    started = time.perf_counter()
    lattice = parse_lattice(args.lattice)
    space = ConfigurationSpace(lattice, args.n, min_len=args.min_len)
    if args.engine == "smt":  # SMT bounded model checking (proofs.bmc); z3 is imported only here
        from checkers.cli.smt import check_safety_smt

        return check_safety_smt(args, lattice, space)
    if args.depth is not None:
        raise OptionError("--depth is an option of --engine smt")
    if args.engine not in ENGINES and args.engine != "auto":
        raise OptionError(f"unknown engine {args.engine!r} (available: {', '.join(sorted(ENGINES))})")
    options = {}
    if args.rules is not None:
        options["rules"] = load_rules(args.rules)
    if not args.time_limit > 0:
        raise OptionError(f"--time-limit must be a positive number of seconds, got {args.time_limit}")
    if args.resolver == "strategic":  # the planner must know the fuel it plans within
        options.update(fuel=args.fuel, solver=args.solver, time_limit=args.time_limit)
    resolver = make_resolver(args.resolver, **options)
    if args.sample is not None:
        indices = space.sample_indices(args.sample, args.seed)
        total, sample_text = len(indices), f"sample of {len(indices):,} of {len(space):,}, seed {args.seed}"
    else:
        indices, total, sample_text = range(len(space)), len(space), "exhaustive"
    if args.engine == "auto":
        args.engine = _auto_engine(args, lattice, resolver, total)
    job = Job.of(lattice=lattice, n=args.n, min_len=args.min_len, fuel=args.fuel, resolver_name=args.resolver,
                 resolver=resolver, engine=args.engine)
    traces_dir = _traces_dir(args.traces)
    if args.all_priorities:
        from checkers.cli.all_priorities import run_all_priorities

        confs = iter(space) if args.sample is None else (space.unrank(i) for i in indices)
        return run_all_priorities(args=args, lattice=lattice, configurations=confs, total=total,
                                  sample_text=sample_text, resolver=resolver, traces_dir=traces_dir, started=started)
    results_file = _open_output(args.results)
    store = _open_store(args.store)
    executor = make_executor(workers=args.workers, scheduler=args.scheduler, total=total)

    show = args.progress if args.progress is not None else (
        sys.stderr.isatty() and not (args.json and not sys.stdout.isatty())
    )
    tally = Tally(lattice)
    written: list[str] = []
    per_kind: dict[str, int] = {}
    first_violation = None
    rules_doc = resolver.describe()
    interrupted = False
    oracle = OracleTally() if args.oracle else None
    explorer_stats = None
    if args.engine == "explicit":
        from checkers.explore.explorer import Stats

        explorer_stats = Stats()
    bar = None

    def write_counterexample(kind: str, result) -> None:
        if traces_dir is None or per_kind.get(kind, 0) >= args.max_traces:
            return
        per_kind[kind] = per_kind.get(kind, 0) + 1
        run = result.run or run_configuration(lattice, result.configuration, resolver, fuel=args.fuel).run
        trace = run_to_trace(run, resolver=args.resolver, rules=rules_doc, min_len=args.min_len,
                             options=resolver.options())
        path = traces_dir / trace_filename(kind, result.index)
        write_trace(path, trace)
        written.append(str(path))

    try:
        # The explorer shares one visited set across all configurations: run it whole,
        # in-process, rather than in campaign chunks.
        in_process = args.engine == "explicit" and store is None and args.scheduler is None
        fast = None
        if in_process:
            bar = progress_bar(total=total, enabled=show, desc=f"N={args.n} {args.resolver} explorer")
        if in_process and results_file is None and oracle is None:
            # Summary only: the vectorised path never builds a Python object per configuration.
            from checkers.explore.fast_summary import summarise

            fast = summarise(space, resolver, fuel=args.fuel, indices=None if args.sample is None else indices,
                             stats=explorer_stats, on_finished=bar.update)
        if fast is not None:
            tally, first_violation = fast.tally, fast.first_violation
            if traces_dir is not None:
                firsts = sorted((int(i), kind) for kind, idx in fast.violations.items() for i in idx[: args.max_traces])
                for i, kind in firsts:
                    write_counterexample(kind, run_configuration(lattice, space.unrank(i), resolver, fuel=args.fuel))
            stream = iter(())
        elif in_process:
            from checkers.explore.explicit import explicit_engine

            confs = iter(space) if args.sample is None else (space.unrank(i) for i in indices)
            stream = explicit_engine(lattice=lattice, configurations=confs, resolver=resolver, fuel=args.fuel,
                                     stats=explorer_stats, on_finished=bar.update)
        else:
            stream = run_campaign(job, indices, executor=executor, store=store, show_progress=show,
                                  desc=f"N={args.n} {args.resolver}")
        optima = _optima(args, space, indices, executor.workers) if oracle is not None else None
        for result in stream:
            tally.add(result)
            record = None
            if optima is not None:
                record = next(optima)
                oracle.add(result, record)
            if results_file is not None:
                line = record_json(result, lattice)
                if record is not None:
                    line.update(gap_fields(result, record))
                results_file.write(json.dumps(line) + "\n")
            kind = result.violation
            if kind is None:
                continue
            if first_violation is None:
                first_violation = result.index
            write_counterexample(kind, result)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if results_file is not None:
            results_file.close()
        executor.close()
        if bar is not None:
            bar.close()
        if store is not None:
            store.close()

    summary = {
        "lattice": lattice.spec,
        "n": args.n,
        "resolver": args.resolver,
        "fuel": args.fuel,
        "min_len": args.min_len,
        **tally.metrics(),
        "elapsed_seconds": time.perf_counter() - started,
        "vertices": lattice.size,
        "engine": args.engine,
        "rules": rules_doc.get("name") if isinstance(rules_doc, dict) else None,
        "space": len(space),
        "sample": None if args.sample is None else {"k": args.sample, "seed": args.seed},
        "first_violation": first_violation,
        "traces": written,
        "traces_dir": None if traces_dir is None else str(traces_dir),
        "complete": not interrupted,
        **({"explorer": explorer_stats.as_dict()} if explorer_stats is not None else {}),
        **({"oracle": oracle.summary()} if oracle is not None else {}),
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(_format_summary(summary, sample_text))
    if interrupted:
        print(f"check-safety: interrupted after {tally.configurations:,} of {total:,} configurations", file=sys.stderr)
        return 130
    if oracle is not None and oracle.errors:
        for message in oracle.errors[:10]:
            print(f"check-safety: error: oracle inconsistency: {message}", file=sys.stderr)
        return EXIT_INCONSISTENT
    return EXIT_VIOLATION if tally.violations else EXIT_HOLDS


#: --oracle found a run that beats the proven optimum: a bug somewhere, not a finding.
EXIT_INCONSISTENT = 3


def _optima(args, space, indices, workers: int):
    """The oracle records of ``indices``, in order, on as many local processes as the campaign."""
    from checkers.campaigns.oracle import oracle_stream

    return oracle_stream(space, indices, fuel=args.fuel, solver=args.solver, time_limit=args.time_limit,
                         workers=max(1, workers))


def _auto_engine(args, lattice, resolver, total: int) -> str:
    """The explorer where it is known to be faster (its vectorised path, one process, no
    store to resume), else the reference simulator through the campaign layer.  Both give
    the same results configuration by configuration (tests/test_explorer.py)."""
    from checkers.explore.explicit import fast_batch

    local = args.store is None and args.scheduler is None and args.workers is None
    # The explorer holds every distinct state in memory: ~3.7 GiB for the 3.5 million
    # configurations of N = 6 on hex:2.  Past EXPLORER_MAX_CONFIGURATIONS the simulator,
    # whose memory does not grow with the space, is the one that finishes.
    fits = total <= EXPLORER_MAX_CONFIGURATIONS
    return "explicit" if local and fits and fast_batch(lattice, resolver, args.n) is not None else "simulate"


EXPLORER_MAX_CONFIGURATIONS = 4_000_000


def _open_output(path: str | None):
    if path is None:
        return None
    try:
        return open(path, "w", buffering=1)
    except OSError as exc:
        raise OptionError(f"cannot write --results {path}: {exc.strerror}") from None


def _open_store(path: str | None):
    if path is None:
        return None
    from checkers.campaigns.store import ResultStore

    return ResultStore(path)


def _traces_dir(path: str | None) -> Path | None:
    if path is None:
        return None
    d = Path(path)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"cannot create --traces directory {path}: {exc.strerror}") from None
    return d


main = entry_point("check-safety", _main)

if __name__ == "__main__":
    sys.exit(main())
