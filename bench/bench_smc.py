"""``check-safety --smc`` speed (docs/scale.md): samples per second, time per configuration
against N and the lattice's radius, memory, and the per-chunk cost on a Dask LocalCluster.

    python bench/bench_smc.py            # about three minutes on this machine
    python bench/bench_smc.py --quick    # the headline run only

Prints numbers; no timing is asserted anywhere (RULES: speed targets live here).
"""

from __future__ import annotations

import argparse
import json
import resource
import time

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver

from checkers import check_safety
from checkers.explore import kernel
from checkers.smc.sampler import CHUNK, SmcJob, fly_chunk, share_space


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def headline() -> dict:
    """hex:8, N = 40, fuel 60, epsilon 0.01 at C = 0.99 (26,492 samples), the kernel on every local core."""
    start = time.perf_counter()
    s = check_safety(40, lattice="hex:8", fuel=60, smc=True, epsilon=0.01, confidence=0.99, seed=1).to_dict()
    wall = time.perf_counter() - start
    e = s["estimate"]
    return {"run": "hex:8 N=40 fuel 60 --smc --epsilon 0.01 --confidence 0.99", "samples": e["samples"],
            "seconds": round(wall, 2), "samples_per_second": round(e["samples"] / wall),
            "p_los": e["p_loss_of_separation"], "interval": e["interval"], "p_fe": e["p_fuel_emergency"],
            "peak_memory_mib": round(_peak_mib())}


def per_configuration(radius: int, n: int, fuel: int, size: int = CHUNK) -> float:
    """Microseconds per configuration of one chunk on one thread (draw, unrank, fly, results)."""
    lattice = parse_lattice(f"hex:{radius}")
    space = ConfigurationSpace(lattice, n)
    job = SmcJob(lattice_spec=lattice.spec, vertices=tuple(lattice.coords), n=n, min_len=4, fuel=fuel,
                 resolver=ImplicitResolver(), engine="kernel", seed=1)
    share_space(job, space)
    fly_chunk(job, 0, size=64)  # the tables, built once per space
    start = time.perf_counter()
    fly_chunk(job, 1, size=size)
    return 1e6 * (time.perf_counter() - start) / size


def on_dask() -> dict:
    """Per-chunk cost on a LocalCluster of two single-threaded workers (hex:8, N = 40, fuel 60)."""
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        check_safety(40, lattice="hex:8", fuel=60, smc=True, epsilon=0.05, seed=2, scheduler=c.scheduler_address)
        start = time.perf_counter()
        s = check_safety(40, lattice="hex:8", fuel=60, smc=True, epsilon=0.01, confidence=0.99, seed=1,
                         scheduler=c.scheduler_address).to_dict()
        wall = time.perf_counter() - start
    chunks = s["smc"]["chunks_flown"]
    return {"run": "the headline run on a LocalCluster, 2 workers x 1 thread", "chunks": chunks,
            "seconds": round(wall, 2), "seconds_per_chunk_wall": round(wall / chunks, 3),
            "cpu_seconds_per_chunk": round(2 * wall / chunks, 3), "samples_per_second": round(s["configurations"] / wall)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    kernel.ensure_compiled()
    print(json.dumps(headline()))
    if args.quick:
        return
    for n in (5, 10, 20, 40, 80):
        print(json.dumps({"lattice": "hex:8", "n": n, "fuel": 60, "us_per_configuration": round(per_configuration(8, n, 60), 1)}))
    for radius in range(2, 9):
        print(json.dumps({"lattice": f"hex:{radius}", "n": 10, "fuel": 60,
                          "us_per_configuration": round(per_configuration(radius, 10, 60), 1)}))
    print(json.dumps(on_dask()))


if __name__ == "__main__":
    main()
