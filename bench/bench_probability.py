"""check-probability's speed: the exact engine against the plain recursion and against Storm.

Prints (never asserts):

1. ``check-probability --n 3 --p-delay 0.05``, every configuration (13,840), exact engine:
   wall time of the whole command and its peak memory (``/usr/bin/time -v``); target <= 60 s;
2. the plain-Python recursion in floats with states merged on (t, state)
   (:func:`checkers.probability.reference.recursive_probabilities`) on a seeded sample of
   N = 3 configurations, per configuration, and our speed-up over it (target >= 100x);
3. Storm (``--engine storm``) on a seeded N = 3 sample: time per configuration and peak
   memory of the process, beside the exact engine on the same sample;
4. with ``--n4``: ``check-probability --n 4 --p-delay 0.05``, every configuration (122,415);
5. with ``--parametric``: ``check-probability --n 3 --parametric``, every configuration (wall, CPU,
   peak memory; target <= 60 s) against the point engine at one p on the same configurations,
   and ``--parametric`` on a seeded N = 4 sample (``--n4-sample``, extrapolated to all 122,415;
   ``--n4-parametric`` runs all of them: about an hour of CPU).

Usage: ``python3 bench/bench_probability.py [--sample 20] [--storm-sample 200] [--n4] [--workers 1]``.
The machine may be shared: numbers measured under load are upper bounds.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


CPU: dict[str, float] = {}


def command(argv: list[str]) -> tuple[dict, float, float | None]:
    """Run ``check-probability argv --json``: (summary, wall seconds, peak RSS in MiB or None).

    The process's CPU seconds (user + system, from ``/usr/bin/time -v``) go to ``CPU["last"]``:
    on a loaded machine they are the steadier figure."""
    base = [sys.executable, "-m", "checkers.cli.check_probability", *argv, "--json", "--no-progress"]
    timer = ["/usr/bin/time", "-v"] if Path("/usr/bin/time").exists() else []
    start = time.perf_counter()
    done = subprocess.run(timer + base, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode not in (0, 1):
        raise SystemExit(f"check-probability {' '.join(argv)} failed ({done.returncode}): {done.stderr[-2000:]}")
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    cpu = [float(x) for x in re.findall(r"(?:User|System) time \(seconds\): ([\d.]+)", done.stderr)]
    CPU["last"] = sum(cpu) if cpu else float("nan")
    return json.loads(done.stdout), wall, (int(rss.group(1)) / 1024 if rss else None)


def plain_recursion(n: int, sample: int, seed: int) -> tuple[float, float, int]:
    """Wall and CPU seconds per configuration of the plain recursion in floats on a seeded sample."""
    from models.lattice import parse_lattice
    from models.state import Scenario
    from models.traffic import ConfigurationSpace
    from resolvers.registry import make_resolver

    from checkers.probability.reference import recursive_probabilities

    lattice = parse_lattice("hex:2")
    space = ConfigurationSpace(lattice, n, min_len=4)
    resolver = make_resolver("implicit")
    indices = space.sample_indices(sample, seed)
    start, cpu = time.perf_counter(), time.process_time()
    for i in indices:
        sc = Scenario.of(lattice, space.unrank(i))
        recursive_probabilities(sc, resolver.policy(sc), fuel=20, p=0.05)
    k = len(indices)
    return (time.perf_counter() - start) / k, (time.process_time() - cpu) / k, k


def in_process(n: int, sample: int, seed: int) -> dict:
    """CPU seconds per configuration, in this process, on one seeded sample: the exact engine's
    native block (chain + solve) against Storm (our compiled chain, then Storm's sparse model
    built and both properties checked in sound mode)."""
    import numpy as np

    from models.lattice import parse_lattice
    from models.state import Scenario
    from models.traffic import ConfigurationSpace
    from resolvers.registry import make_resolver

    from checkers.explore.kernel import ensure_compiled
    from checkers.probability.chain import branch_weights, compiled_chain, kernel_arguments, solve_block
    from checkers.probability.storm import check_chain

    ensure_compiled(announce=False)
    lattice = parse_lattice("hex:2")
    space = ConfigurationSpace(lattice, n, min_len=4)
    resolver = make_resolver("implicit")
    args = kernel_arguments(space, resolver, 20)
    idx = np.asarray(space.sample_indices(sample, seed), dtype=np.int64)
    k = len(idx)
    out = [np.empty((k, 1)), np.empty((k, 1)), np.empty(k, np.int64), np.empty(k, np.int64)]
    w = branch_weights([0.05], n)
    solve_block(idx[:1], args, w, *[o[:1] for o in out])  # compiled or loaded from the cache before timing
    cpu = time.process_time()
    solve_block(idx, args, w, *out)
    ours = (time.process_time() - cpu) / k
    chain_cpu = storm_cpu = 0.0
    for i in idx.tolist():
        c0 = time.process_time()
        chain = compiled_chain(Scenario.of(lattice, space.unrank(i)), resolver, fuel=20, arguments=args)
        c1 = time.process_time()
        check_chain(chain, 0.05)
        storm_cpu += time.process_time() - c1
        chain_cpu += c1 - c0
    return {"k": k, "ours": ours, "chain": chain_cpu / k, "storm": storm_cpu / k,
            "states": float(out[2].mean()), "branches": float(out[3].mean())}


def baseline_rss() -> float | None:
    """Peak RSS (MiB) of a process that only imports numba, stormpy and the engines."""
    if not Path("/usr/bin/time").exists():
        return None
    done = subprocess.run(["/usr/bin/time", "-v", sys.executable, "-c",
                           "import numba, checkers.probability.exact, checkers.probability.storm, stormpy"],
                          cwd=ROOT, capture_output=True, text=True)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    return int(rss.group(1)) / 1024 if rss else None


def parametric(args, workers: list[str]) -> None:
    """Section 5: ``--parametric`` against the point engine at one p."""
    pdoc, pwall, prss = command(["--n", "3", "--parametric", *workers])
    pcpu = CPU["last"]
    doc, wall, rss = command(["--n", "3", "--p-delay", "0.05", *workers])
    cpu = CPU["last"]
    k = pdoc["configurations"]
    print(f"parametric N=3 all {k:,}: {pwall:7.1f} s wall (engine {pdoc['engine_seconds']:.1f} s), {pcpu:.1f} s CPU, "
          f"{1000 * pdoc['engine_seconds'] / k:.2f} ms/configuration, peak RSS {prss or float('nan'):.0f} MiB; "
          f"degree {pdoc['degree_los']} (LoS) / {pdoc['degree_fe']} (FE)")
    print(f"point      N=3 all {doc['configurations']:,} at p = 0.05: {wall:7.1f} s wall (engine "
          f"{doc['engine_seconds']:.1f} s), {cpu:.1f} s CPU -> --parametric costs "
          f"{pdoc['engine_seconds'] / doc['engine_seconds']:.1f}x the engine time of one p")
    sample = ["--sample", str(args.n4_sample), "--seed", str(args.seed)]
    pdoc, pwall, prss = command(["--n", "4", "--parametric", *sample, *workers])
    pcpu = CPU["last"]
    doc, wall, rss = command(["--n", "4", "--p-delay", "0.05", *sample, *workers])
    k = pdoc["configurations"]
    per = pdoc["engine_seconds"] / k
    cpu_per = pcpu / k  # the whole process's CPU (start-up included): an upper bound per configuration
    print(f"parametric N=4 sample {k}: {pwall:7.1f} s wall, {pcpu:.1f} s CPU, {1000 * per:.1f} ms/configuration "
          f"wall, {1000 * cpu_per:.1f} ms CPU, peak RSS {prss or float('nan'):.0f} MiB -> all 122,415: about "
          f"{cpu_per * 122415 / 60:.0f} min of CPU ({cpu_per * 122415 / 60 / max(args.workers, 1):.0f} min on "
          f"{max(args.workers, 1)} idle core(s)); the point engine {1000 * doc['engine_seconds'] / k:.2f} "
          f"ms/configuration wall ({per / (doc['engine_seconds'] / k):.0f}x)")
    if args.n4_parametric:
        pdoc, pwall, prss = command(["--n", "4", "--parametric", *workers])
        print(f"parametric N=4 all {pdoc['configurations']:,}: {pwall:7.1f} s wall ({CPU['last']:.1f} s CPU), "
              f"peak RSS {prss or float('nan'):.0f} MiB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=int, default=20, help="configurations for the plain recursion (default 20)")
    ap.add_argument("--storm-sample", type=int, default=200, help="configurations for Storm (default 200)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1, help="threads for the exact engine (default 1)")
    ap.add_argument("--n4", action="store_true", help="also every N = 4 configuration (tens of minutes)")
    ap.add_argument("--parametric", action="store_true", help="only the --parametric figures (section 5)")
    ap.add_argument("--n4-sample", type=int, default=200, help="N = 4 configurations for --parametric (default 200)")
    ap.add_argument("--n4-parametric", action="store_true", help="--parametric on every N = 4 configuration")
    args = ap.parse_args()
    print(f"bench_probability: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start "
          "(a shared machine: upper bounds)")
    workers = ["--workers", str(args.workers)] if args.workers > 1 else []
    if args.parametric:
        parametric(args, workers)
        return

    doc, wall, rss = command(["--n", "3", "--p-delay", "0.05", *workers])
    ours = doc["engine_seconds"] / doc["configurations"]
    print(f"exact   N=3 all {doc['configurations']:,}: {wall:7.1f} s wall (engine {doc['engine_seconds']:.1f} s), "
          f"{CPU['last']:.1f} s CPU, {1000 * ours:.3f} ms/configuration, peak RSS {rss or float('nan'):.0f} MiB; "
          f"P(LoS) {doc['p_loss_of_separation']:.6f}, P(FE) {doc['p_fuel_emergency']:.3g}; "
          f"state graph {doc['states_mean']:,.0f} collective states / {doc['branches_mean']:,.0f} branches on average")

    plain, plain_cpu, k = plain_recursion(3, args.sample, args.seed)
    print(f"plain   N=3 sample {k}: {1000 * plain:9.1f} ms/configuration wall, {1000 * plain_cpu:.1f} ms CPU "
          f"(recursion in floats, merged on (t, state)) -> exact engine is {plain / ours:,.0f}x faster per "
          f"configuration (wall)")
    m = in_process(3, args.storm_sample, args.seed)
    print(f"in-process N=3 sample {m['k']} (CPU per configuration): exact {1000 * m['ours']:.3f} ms "
          f"(-> {plain_cpu / m['ours']:,.0f}x the plain recursion's CPU); Storm {1000 * m['storm']:.2f} ms on top "
          f"of our chain {1000 * m['chain']:.2f} ms ({m['storm'] / m['ours']:,.1f}x ours); chain "
          f"{m['states']:,.0f} states / {m['branches']:,.0f} branches")
    base = baseline_rss()
    print(f"baseline peak RSS (imports only): {base or float('nan'):.0f} MiB")

    sample = ["--sample", str(args.storm_sample), "--seed", str(args.seed)]
    sdoc, swall, srss = command(["--n", "3", "--p-delay", "0.05", "--engine", "storm", *sample])
    scpu = CPU["last"]
    edoc, ewall, erss = command(["--n", "3", "--p-delay", "0.05", *sample])
    ecpu = CPU["last"]
    k = sdoc["configurations"]
    print(f"storm   N=3 sample {k}: {swall:7.1f} s wall ({scpu:.1f} s CPU), {1000 * sdoc['engine_seconds'] / k:.2f} ms/configuration "
          f"(of which Storm's model building and checking {1000 * sdoc['storm_seconds'] / k:.2f} ms, the rest "
          f"our chain), peak RSS {srss or float('nan'):.0f} MiB")
    print(f"exact   N=3 sample {k}: {ewall:7.1f} s wall ({ecpu:.1f} s CPU), {1000 * edoc['engine_seconds'] / k:.2f} ms/configuration, "
          f"peak RSS {erss or float('nan'):.0f} MiB; |P(LoS) storm - exact| = "
          f"{abs(sdoc['p_loss_of_separation'] - edoc['p_loss_of_separation']):.2e}")

    if args.n4:
        doc, wall, rss = command(["--n", "4", "--p-delay", "0.05", *workers])
        print(f"exact   N=4 all {doc['configurations']:,}: {wall:7.1f} s wall ({CPU['last']:.1f} s CPU), "
              f"{1000 * doc['engine_seconds'] / doc['configurations']:.3f} ms/configuration, peak RSS "
              f"{rss or float('nan'):.0f} MiB; P(LoS) {doc['p_loss_of_separation']:.6f}, "
              f"P(FE) {doc['p_fuel_emergency']:.3g}; state graph {doc['states_mean']:,.0f} collective states")
    print(f"bench_probability: load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
