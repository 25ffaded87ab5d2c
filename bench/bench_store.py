"""What ``--store`` costs a kernel summary: whole-process wall time with and without it.

    python3 bench/bench_store.py                 # N = 6 on hex:2, local
    python3 bench/bench_store.py --n 6 7 --dask  # also through a Dask LocalCluster (--scheduler)

Each line runs ``python3 -m checkers --n N --engine kernel --json`` as a fresh process
(time.perf_counter around it, so numba's load and SQLite's writes are counted), once
without a store and once with a new ``--store`` file, checks that both report the same
outcomes, and prints the ratio (the issue's target: at most 1.3).  ``--repeat R`` takes
the best of R runs of each.  On a shared machine the times are upper bounds.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(argv: list[str]) -> tuple[float, dict]:
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "checkers", *argv, "--json", "--no-progress"], cwd=ROOT,
                         capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    seconds = time.perf_counter() - start
    if out.returncode not in (0, 1):
        raise SystemExit(f"bench_store: {' '.join(argv)} exited {out.returncode}: {out.stderr.strip()}")
    return seconds, json.loads(out.stdout)


def _best(argv: list[str], repeat: int, store: bool) -> tuple[float, dict]:
    best = None
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            extra = ["--store", str(Path(tmp) / "s.sqlite")] if store else []
            got = _run(argv + extra)
        if best is None or got[0] < best[0]:
            best = got
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[6])
    p.add_argument("--lattice", default="hex:2")
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--dask", action="store_true", help="also through a Dask LocalCluster (2 worker processes)")
    p.add_argument("--dask-only", action="store_true", help="only through the Dask LocalCluster")
    args = p.parse_args()
    _run(["--n", "2", "--engine", "kernel"])  # numba's cache warm before anything is timed
    modes = [] if args.dask_only else [("local", [])]
    cluster = None
    if args.dask or args.dask_only:
        from distributed import LocalCluster

        # The workers unpickle our chunk functions: they import the installed package, as this process does.
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, protocol="tcp", host="127.0.0.1",
                               dashboard_address=None)
        modes.append(("dask", ["--scheduler", cluster.scheduler_address]))
    print(f"{'N':>3} {'mode':<6} {'configurations':>14} {'violations':>11} {'no store s':>11} {'store s':>9} {'ratio':>6}")
    try:
        for n in args.n:
            for mode, extra in modes:
                argv = ["--lattice", args.lattice, "--n", str(n), "--engine", "kernel", *extra]
                plain_s, plain = _best(argv, args.repeat, store=False)
                store_s, stored = _best(argv, args.repeat, store=True)
                if plain["outcomes"] != stored["outcomes"] or plain["first_violation"] != stored["first_violation"]:
                    raise SystemExit(f"bench_store: N={n} {mode}: the stored run disagrees with the plain run")
                violations = stored["outcomes"]["loss_of_separation"] + stored["outcomes"]["fuel_emergency"]
                print(f"{n:>3} {mode:<6} {stored['configurations']:>14,} {violations:>11,} {plain_s:>11.2f} "
                      f"{store_s:>9.2f} {store_s / plain_s:>6.2f}", flush=True)
    finally:
        if cluster is not None:
            cluster.close()


if __name__ == "__main__":
    main()
