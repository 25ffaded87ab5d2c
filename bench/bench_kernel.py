"""Benchmark: the compiled kernel against the plain simulator, and the exhaustive sweeps it makes possible.

A benchmark, not a test: numbers depend on the machine and its load (this 2-core machine
is shared by several developers, so prefer the ratios, measured in the same run).

    python3 bench/bench_kernel.py rates   [--lattice hex:2] [--n 2-12] [--sample K] [--plain K]
    python3 bench/bench_kernel.py process [--repeat 5]          # whole `check-safety --n 4` process
    python3 bench/bench_kernel.py profile [--lattice hex:2] [--n 2-12] [--sample K]   # where the sweep's time goes, by N
    python3 bench/bench_kernel.py sweep   [--lattice hex:2] [--n 2-12] [--workers 2] [--out FILE.json]
    python3 bench/bench_kernel.py hex3    [--sample4 K] [--dask-slice K]
    python3 bench/bench_kernel.py priorities [--n 4]          # every priority order (--all-priorities)
    python3 bench/bench_kernel.py figure  --sweep FILE.json [-o docs/report/fig_scale.png]

``rates``: µs per configuration of the kernel (one thread, CPU time and wall time) on a
sample of each N, and of the reference simulator on a smaller sample of the same
configurations, with the ratio.  ``sweep``: every configuration of every N, exhaustive,
with the findings (configurations, losses of separation, fuel emergencies, inefficiency),
wall time and the process's peak memory; ``--out`` keeps them as JSON for ``figure``.
``profile``: for each N, on one thread and a seeded sample, the kernel's CPU time per
configuration and per step flown, the mean run length (steps until landing or loss), the
outcome mix, the time spent unranking, and each N's share of the projected whole sweep
(per-configuration cost × configurations): where the sweep's time goes, before optimising.
``hex3``: hex:3 N = 3 exhaustive; N = 4: rate, a large sample, the projection for a
Dask cluster, and a slice of N = 4 run through a Dask LocalCluster (the campaign layer with
the kernel's chunk engine).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver

from checkers.explore import kernel
from checkers.results import run_configuration

ROOT = Path(__file__).resolve().parents[1]

IMPLICIT = ImplicitResolver()


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _ns(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def rates(args) -> None:
    lattice = parse_lattice(args.lattice)
    kernel.ensure_compiled()
    print(f"# kernel vs plain simulator on {lattice.spec}, implicit, fuel 20 (one thread; machine shared)")
    print("| N | configurations | kernel µs/config (CPU) | kernel µs/config (wall) | simulator µs/config (CPU) | ratio |")
    print("|---|---|---|---|---|---|")
    for n in _ns(args.n):
        space = ConfigurationSpace(lattice, n)
        idx = space.sample_indices(min(args.sample, len(space)), seed=n)
        wall, cpu = time.perf_counter(), time.process_time()
        kernel.summarise(space, IMPLICIT, fuel=20, indices=idx, workers=1)
        k_cpu = (time.process_time() - cpu) / len(idx)
        k_wall = (time.perf_counter() - wall) / len(idx)
        confs = [space.unrank(i) for i in idx[: args.plain]]
        cpu = time.process_time()
        for c in confs:
            run_configuration(lattice, c, IMPLICIT, fuel=20)
        s_cpu = (time.process_time() - cpu) / len(confs)
        print(f"| {n} | {len(space):,} | {1e6 * k_cpu:.2f} | {1e6 * k_wall:.2f} | {1e6 * s_cpu:.1f} | "
              f"{s_cpu / k_cpu:.0f}× |", flush=True)
    print(f"peak memory {_peak_mib():.0f} MiB")


def process(args) -> None:
    def once(*extra: str) -> tuple[float, float]:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "checkers.cli.check_safety", "--n", "4", "--json", "--no-progress",
                              *extra], capture_output=True, text=True, cwd=ROOT)
        elapsed = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if out.returncode not in (0, 1):
            raise SystemExit(out.stderr)
        return elapsed, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)

    once()  # the first run may compile and cache the kernel
    for engine in ("kernel", "summary"):
        runs = sorted(once("--engine", engine) for _ in range(args.repeat))
        cpu = sorted(c for _, c in runs)
        print(f"check-safety --n 4 --engine {engine}: whole process wall min {runs[0][0]:.2f} s, CPU min {cpu[0]:.2f} s, "
              f"median {cpu[len(cpu) // 2]:.2f} s over {args.repeat} runs", flush=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", "import numba, numpy"], cwd=ROOT)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(f"python -c 'import numba, numpy' alone: CPU {(after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime):.2f} s")


def profile(args) -> None:
    from checkers.explore.kernel import nominal

    lattice = parse_lattice(args.lattice)
    kernel.ensure_compiled()
    rng = np.random.default_rng(1)
    rows = []
    for n in _ns(args.n):
        space = ConfigurationSpace(lattice, n)
        tables = kernel.resolver_tables(space, IMPLICIT)
        m = min(args.sample, len(space))
        idx = np.sort(rng.choice(len(space), m, replace=False)).astype(np.int64)
        b = kernel.Block.empty(m, n)
        margins = kernel.Margins().args(lattice)
        cpu = time.process_time()
        nominal.unrank_block(idx, n, tables.ways, tables.gstart, tables.glen, b.plans)
        unrank = time.process_time() - cpu
        best = float("inf")
        for _ in range(3):  # the best of three: the machine is shared
            cpu = time.process_time()
            nominal.fly_rows(b.plans, tables.plan_o, tables.plan_d, *tables.rules_args(20), b.code, b.flown, b.los,
                               *margins, b.mind, tables.emask, nominal.NO_LOST, nominal.NO_LOST)
            best = min(best, time.process_time() - cpu)
        steps = np.where(b.code == 1, b.los[:, 0], b.flown.max(axis=1))
        los = b.code == 1
        rows.append((n, len(space), m, 1e6 * unrank / m, 1e6 * best / m, steps.mean(),
                     1e6 * best / max(1, steps.sum()), los.mean(), steps[los].mean() if los.any() else 0.0))
    total = sum(r[1] * r[4] for r in rows)
    print(f"# where the sweep's time goes on {lattice.spec}: implicit, fuel 20, one thread, samples (seed 1)")
    print("| N | configurations | share of the sweep | µs/config | µs/step | steps per run | loss of separation "
          "(at step) | unrank µs/config |")
    print("|---|---|---|---|---|---|---|---|")
    for n, size, m, un, per, mean, step, lfrac, lstep in rows:
        print(f"| {n} | {size:,} | {100 * size * per / total:.1f} % | {per:.3f} | {step:.3f} | {mean:.2f} | "
              f"{100 * lfrac:.1f} % ({lstep:.2f}) | {un:.3f} |")
    print(f"projected sweep: {total / 1e6:.0f} s of CPU on one thread ({total / 2e6 / 60:.1f} min on 2 cores)")


def sweep(args) -> None:
    lattice = parse_lattice(args.lattice)
    kernel.ensure_compiled()
    rows = []
    print(f"# exhaustive sweep on {lattice.spec}, implicit, fuel 20, {args.workers} thread(s); machine shared")
    print("| N | configurations | safe | loss of separation | fuel emergency | inefficiency | wall s | CPU s | "
          "µs/config (CPU) | peak MiB |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    grand = time.perf_counter()
    for n in _ns(args.n):
        space = ConfigurationSpace(lattice, n)
        start, cpu = time.perf_counter(), time.process_time()
        s = kernel.summarise(space, IMPLICIT, fuel=20, workers=args.workers)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        o = s.tally.outcomes
        row = {"cpu_seconds": cpu, "lattice": lattice.spec, "n": n, "configurations": s.tally.configurations, "outcomes": o,
               "inefficiency": s.tally.inefficiency, "wall_seconds": wall, "workers": args.workers,
               "first_violation": s.first_violation, "peak_mib": _peak_mib(), "complete": s.complete}
        rows.append(row)
        los = o["loss_of_separation"]
        print(f"| {n} | {s.tally.configurations:,} | {o['safe']:,} | {los:,} ({100 * los / s.tally.configurations:.2f} %) | "
              f"{o['fuel_emergency']:,} | {s.tally.inefficiency:.4f} | {wall:.1f} | {cpu:.1f} | "
              f"{1e6 * cpu / s.tally.configurations:.2f} | {row['peak_mib']:.0f} |", flush=True)
        if args.out:
            Path(args.out).write_text(json.dumps(rows, indent=1) + "\n")
    total = sum(r["configurations"] for r in rows)
    cpu = sum(r["cpu_seconds"] for r in rows)
    print(f"total {total:,} configurations in {time.perf_counter() - grand:.1f} s wall, {cpu:.1f} s CPU "
          f"(= {cpu / 2 / 60:.1f} min on 2 otherwise idle cores)")


def hex3(args) -> None:
    lattice = parse_lattice("hex:3")
    kernel.ensure_compiled()
    s3 = ConfigurationSpace(lattice, 3)
    start, cpu = time.perf_counter(), time.process_time()
    s = kernel.summarise(s3, IMPLICIT, fuel=20, workers=args.workers)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    o = s.tally.outcomes
    print(f"hex:3 N=3 exhaustive: {s.tally.configurations:,} configurations, safe {o['safe']:,}, "
          f"loss of separation {o['loss_of_separation']:,}, fuel emergency {o['fuel_emergency']:,} "
          f"(livelock {o['livelock']:,}, late {o['late']:,}), inefficiency {s.tally.inefficiency:.4f}, "
          f"first violations {s.violations}; {wall:.1f} s wall, {cpu:.1f} s CPU on {args.workers} thread(s) "
          f"({1e6 * cpu / len(s3):.2f} µs CPU per configuration), peak {_peak_mib():.0f} MiB",
          flush=True)
    s4 = ConfigurationSpace(lattice, 4)
    idx = s4.sample_indices(args.sample4, seed=4)
    start, cpu = time.perf_counter(), time.process_time()
    s = kernel.summarise(s4, IMPLICIT, fuel=20, indices=idx, workers=args.workers)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    o = s.tally.outcomes
    rate = len(idx) / wall
    print(f"hex:3 N=4 sample of {len(idx):,} of {len(s4):,} (seed 4): loss of separation {o['loss_of_separation']:,} "
          f"({100 * o['loss_of_separation'] / len(idx):.3f} %), fuel emergency {o['fuel_emergency']:,}, inefficiency "
          f"{s.tally.inefficiency:.4f}; {rate:,.0f} configurations/s wall on {args.workers} thread(s), "
          f"{1e6 * cpu / len(idx):.2f} µs CPU per configuration", flush=True)
    per_core = len(idx) / cpu  # configurations per CPU second: what a dedicated core does
    for cores in (2, 64, 256):
        print(f"  projected exhaustive N=4 ({len(s4):,}): {len(s4) / (per_core * cores) / 60:,.1f} min on {cores} cores "
              "dedicated to it at this machine's per-core (CPU-time) rate", flush=True)
    if args.dask_slice:
        _dask_slice(lattice, s4, args.dask_slice)


def _dask_slice(lattice, space, k: int) -> None:
    """A slice of ``space`` through a Dask LocalCluster, two ways: summary tasks, and campaign chunks."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print("  dask slice: distributed is not installed")
        return
    from checkers.campaigns import DaskExecutor, Job, run_campaign
    from checkers.results import Tally

    ref = kernel.summarise(space, IMPLICIT, fuel=20, indices=range(k), workers=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            # 1. summary tasks: each worker flies a slice in the kernel and returns a few numbers
            step = max(1, k // 16)
            start = time.perf_counter()
            futures = [client.submit(kernel.summarise_slice, vertices=lattice.coords, lattice_spec=lattice.spec,
                                     n=space.n, min_len=4, fuel=20, resolver=IMPLICIT, start=a,
                                     stop=min(a + step, k), pure=False) for a in range(0, k, step)]
            merged = kernel.merge_slices(lattice, client.gather(futures))
            wall = time.perf_counter() - start
            same = merged.tally.outcomes == ref.tally.outcomes and merged.tally.inefficiency == ref.tally.inefficiency
            print(f"  Dask LocalCluster (2 workers): configurations 0..{k - 1} of hex:3 N=4 as 16 summary tasks "
                  f"(kernel.summarise_slice): {merged.tally.outcomes['loss_of_separation']} losses, {wall:.1f} s "
                  f"({k / wall:,.0f} configurations/s, first call per worker loads the kernel); equals the "
                  f"in-process kernel: {same}", flush=True)
        # 2. the campaign layer with the kernel's chunk engine (records per configuration, --store-able)
        small = min(k, 40_000)
        job = Job.of(lattice=lattice, n=space.n, min_len=4, fuel=20, resolver_name="implicit", resolver=IMPLICIT,
                     engine="kernel")
        executor = DaskExecutor(address=cluster.scheduler_address)
        start = time.perf_counter()
        tally = Tally(lattice)
        try:
            for r in run_campaign(job, range(small), executor=executor, chunk_size=5_000):
                tally.add(r)
        finally:
            executor.close()
        wall = time.perf_counter() - start
    ref_small = kernel.summarise(space, IMPLICIT, fuel=20, indices=range(small), workers=1)
    same = ref_small.tally.outcomes == tally.outcomes and ref_small.tally.inefficiency == tally.inefficiency
    print(f"  Dask LocalCluster (2 workers): configurations 0..{small - 1} through the campaign layer (kernel chunk "
          f"engine, one record per configuration): {wall:.1f} s ({small / wall:,.0f} configurations/s); equals the "
          f"in-process kernel: {same}", flush=True)


def priorities(args) -> None:
    """Every priority order of every configuration at N (the --all-priorities question), via the kernel."""
    from itertools import permutations

    import numpy as np

    from checkers.explore.kernel.tables import build_tables

    lattice = parse_lattice(args.lattice)
    kernel.ensure_compiled()
    space = ConfigurationSpace(lattice, args.n)
    orders = list(permutations(range(args.n)))
    start = time.perf_counter()
    unsafe_any = np.zeros(len(space), dtype=bool)
    unsafe_all = np.ones(len(space), dtype=bool)
    print(f"# every priority order: {len(orders)} orders x {len(space):,} configurations of N={args.n} on {lattice.spec}")
    for order in orders:
        tables = build_tables(space, IMPLICIT.rules, priorities=order)
        block = kernel.Block.empty(len(space), args.n)
        kernel.fly_block(tables, np.arange(len(space), dtype=np.int64), 20, block, kernel.Margins().args(lattice))
        bad = block.code != 0
        unsafe_any |= bad
        unsafe_all &= bad
        first = int(np.flatnonzero(bad)[0]) if bad.any() else None
        print(f"order {order}: loss of separation {int((block.code == 1).sum()):,}, fuel emergency "
              f"{int((block.code >= 2).sum()):,}, first {first}", flush=True)
    wall = time.perf_counter() - start
    print(f"{int(unsafe_any.sum()):,} configurations fail under at least one order, {int(unsafe_all.sum()):,} under "
          f"every order, {len(space) - int(unsafe_any.sum()):,} are safe under all {len(orders)}; "
          f"{len(orders) * len(space):,} runs in {wall:.1f} s (one thread)")


def figure(args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = json.loads(Path(args.sweep).read_text())
    ns = [r["n"] for r in rows]
    p_los = [r["outcomes"]["loss_of_separation"] / r["configurations"] for r in rows]
    ineff = [r["inefficiency"] for r in rows]
    fig, ax1 = plt.subplots(figsize=(6.4, 4.0))
    ax1.plot(ns, [100 * p for p in p_los], "o-", color="tab:red", label="P(loss of separation)")
    ax1.set_xlabel("aircraft N (hex:2, every configuration)")
    ax1.set_ylabel("P(loss of separation) [%]", color="tab:red")
    ax2 = ax1.twinx()
    ax2.plot(ns, ineff, "s--", color="tab:blue", label="inefficiency")
    ax2.set_ylabel("mean inefficiency (runs that kept separation)", color="tab:blue")
    ax1.set_xticks(ns)
    ax1.grid(alpha=0.3)
    ax1.set_title("Implicit rules on hex:2, fuel 20: exhaustive for every N")
    fig.tight_layout()
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.output, dpi=120)
    print(f"wrote {args.output}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("rates")
    r.add_argument("--lattice", default="hex:2")
    r.add_argument("--n", default="2-12")
    r.add_argument("--sample", type=int, default=200_000)
    r.add_argument("--plain", type=int, default=400)
    pr = sub.add_parser("process")
    pr.add_argument("--repeat", type=int, default=5)
    q = sub.add_parser("profile")
    q.add_argument("--lattice", default="hex:2")
    q.add_argument("--n", default="2-12")
    q.add_argument("--sample", type=int, default=200_000)
    s = sub.add_parser("sweep")
    s.add_argument("--lattice", default="hex:2")
    s.add_argument("--n", default="2-12")
    s.add_argument("--workers", type=int, default=2)
    s.add_argument("--out")
    h = sub.add_parser("hex3")
    h.add_argument("--workers", type=int, default=2)
    h.add_argument("--sample4", type=int, default=2_000_000)
    h.add_argument("--dask-slice", type=int, default=200_000)
    a = sub.add_parser("priorities")
    a.add_argument("--lattice", default="hex:2")
    a.add_argument("--n", type=int, default=4)
    f = sub.add_parser("figure")
    f.add_argument("--sweep", required=True)
    f.add_argument("-o", "--output", default=str(ROOT / "docs" / "report" / "fig_scale.png"))
    args = p.parse_args()
    {"rates": rates, "process": process, "profile": profile, "sweep": sweep, "hex3": hex3, "priorities": priorities,
     "figure": figure}[args.cmd](args)


if __name__ == "__main__":
    main()
