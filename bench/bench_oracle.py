"""Benchmark: oracle throughput (strategic optimum of every configuration) on hex:2.

Prints, per N: configurations, how each optimum was proved (shortest paths, the
``Σ dist + 1`` bound, the MIP), statuses, mean MIP solve time, total wall time and
configurations per second, on ``--workers`` processes.  A benchmark, not a test:
numbers depend on the machine and its load (the target is all N = 4 in under 15 min).

    python3 bench/bench_oracle.py --n 3 4 [--workers 2] [--solver cbc|highs] [--sample K]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace

from checkers.campaigns.executors import local_cores
from checkers.campaigns.oracle import oracle_stream


def bench(n: int, *, lattice: str, fuel: int, workers: int, solver: str, sample: int | None) -> dict:
    space = ConfigurationSpace(parse_lattice(lattice), n)
    indices = space.sample_indices(sample, 0) if sample else range(len(space))
    methods: Counter = Counter()
    statuses: Counter = Counter()
    mip_seconds = 0.0
    optimum_total = 0
    start = time.perf_counter()
    for rec in oracle_stream(space, indices, fuel=fuel, solver=solver, workers=workers):
        methods[rec.method] += 1
        statuses[rec.optimal_status] += 1
        mip_seconds += rec.mip_seconds
        optimum_total += rec.optimal_sum or 0
    wall = time.perf_counter() - start
    mips = methods.get("mip", 0)
    return {
        "lattice": lattice,
        "n": n,
        "configurations": len(indices),
        "workers": workers,
        "solver": solver,
        "methods": dict(methods),
        "statuses": dict(statuses),
        "mip_solves": mips,
        "mip_seconds_mean": mip_seconds / mips if mips else 0.0,
        "optimal_sum_total": optimum_total,
        "wall_seconds": wall,
        "configurations_per_second": len(indices) / wall,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[3, 4])
    p.add_argument("--lattice", default="hex:2")
    p.add_argument("--fuel", type=int, default=20)
    p.add_argument("--workers", type=int, default=local_cores())
    p.add_argument("--solver", default="cbc", choices=("cbc", "highs"))
    p.add_argument("--sample", type=int, help="only K configurations (seed 0)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    for n in args.n:
        r = bench(n, lattice=args.lattice, fuel=args.fuel, workers=args.workers, solver=args.solver, sample=args.sample)
        if args.json:
            print(json.dumps(r), flush=True)
            continue
        m = r["methods"]
        print(
            f"N={n} {r['configurations']:>8,} configurations, {r['workers']} workers, {r['solver']}: "
            f"shortest-paths {m.get('shortest-paths', 0):,}, bound {m.get('bound', 0):,}, MIP {r['mip_solves']:,} "
            f"(mean {1000 * r['mip_seconds_mean']:.1f} ms); statuses {r['statuses']}; "
            f"wall {r['wall_seconds']:.1f} s ({r['configurations_per_second']:.0f} cfg/s)",
            flush=True,
        )


if __name__ == "__main__":
    main()
