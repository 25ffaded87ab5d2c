"""Campaign-layer throughput: in-process vs local pool vs Dask LocalCluster, and the store.

Prints configurations per second for the implicit resolver over every N=4 configuration
of hex:2 (122,415).  Usage: ``python3 bench/bench_campaigns.py [--n 4] [--workers 2]``.
Numbers depend on the machine and on what else runs on it; this prints, never asserts.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.campaigns.executors import DaskExecutor, InlineExecutor, LocalExecutor, run_campaign
from checkers.campaigns.jobs import Job
from checkers.campaigns.store import ResultStore
from checkers.results import Tally


def timed(label: str, job: Job, indices, **kw) -> None:
    lattice = parse_lattice("hex:2")
    tally = Tally(lattice)
    start = time.perf_counter()
    for r in run_campaign(job, indices, **kw):
        tally.add(r)
    dt = time.perf_counter() - start
    o = tally.outcomes
    print(f"{label:<34} {dt:8.2f} s  {len(indices) / dt:10,.0f} cfg/s   safe {o['safe']:,}  LoS {o['loss_of_separation']:,}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    lattice = parse_lattice("hex:2")
    indices = range(len(ConfigurationSpace(lattice, args.n)))
    job = Job.of(lattice=lattice, n=args.n, min_len=4, fuel=20, resolver_name="implicit",
                 resolver=make_resolver("implicit"))
    print(f"implicit, hex:2, N={args.n}: {len(indices):,} configurations")
    timed("in-process", job, indices, executor=InlineExecutor())
    pool = LocalExecutor(workers=args.workers)
    try:
        timed(f"local pool, {args.workers} workers", job, indices, executor=pool)
    finally:
        pool.close()
    with tempfile.TemporaryDirectory() as tmp:
        with ResultStore(Path(tmp) / "s.sqlite") as store:
            timed("in-process + SQLite store", job, indices, store=store)
            timed("read back from the store", job, indices, store=store)
    from distributed import LocalCluster

    with LocalCluster(n_workers=args.workers, threads_per_worker=1, host="127.0.0.1", dashboard_address=None) as cl:
        dask = DaskExecutor(address=cl.scheduler_address)
        try:
            timed(f"Dask LocalCluster, {args.workers} processes", job, indices, executor=dask)
        finally:
            dask.close()


if __name__ == "__main__":
    main()
