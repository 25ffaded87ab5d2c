"""Benchmark: explicit-state explorer vs the plain per-configuration run on hex:2.

Prints, per N: configurations, distinct states, states generated, wall time and states
per second of the explorer's core, the whole ``check-safety --engine explicit`` process,
and the plain ``simulate`` loop (run in full up to ``--plain-max`` configurations, else
on a sample and extrapolated, marked ``~``).  With ``--reference`` it also runs the whole
``check-safety --engine simulate`` process (the reference) and prints the ratio of the two
processes' CPU seconds, the median over ``--repeat`` pairs run in turn.  A benchmark, not a
test: numbers depend on the machine and its load (prefer the ratios).

    python3 bench/bench_explorer.py --n 3 4 5 [6]
    python3 bench/bench_explorer.py --n 4 --reference [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time

from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver

from checkers.explore.explorer import Stats
from checkers.explore.scenarios import explore_scenarios
from checkers.results import run_configuration


def _whole_process(n: int, engine: str = "explicit") -> tuple[float, dict, float]:
    """Wall seconds, the ``--json`` summary and the CPU seconds of one ``check-safety`` process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "checkers", "--n", str(n), "--engine", engine, "--json", "--no-progress"],
        capture_output=True, text=True,
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, json.loads(out.stdout), (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def _reference_ratio(n: int, repeat: int) -> None:
    """``check-safety --engine simulate`` over ``--engine explicit``, whole processes, run in turn."""
    keys = ("configurations", "outcomes", "inefficiency", "first_violation")
    _whole_process(n)  # a first run may compile or warm caches
    ratios, cpus = [], []
    for _ in range(repeat):
        _, fast, explicit_cpu = _whole_process(n)
        _, ref, simulate_cpu = _whole_process(n, "simulate")
        assert {k: fast[k] for k in keys} == {k: ref[k] for k in keys}, "the engines disagree"
        ratios.append(simulate_cpu / explicit_cpu)
        cpus.append((explicit_cpu, simulate_cpu))
    med = statistics.median(ratios)
    e, s = (statistics.median(c[i] for c in cpus) for i in (0, 1))
    print(f"N={n}: check-safety --engine explicit {e:.2f} s CPU, --engine simulate (the reference) {s:.2f} s CPU "
          f"(medians of {repeat}); reference / explicit {med:.1f}× (median of the pairs; same summary)", flush=True)


def _plain(lattice, space, resolver, limit: int) -> tuple[float, bool]:
    if len(space) <= limit:
        start = time.perf_counter()
        for conf in space:
            run_configuration(lattice, conf, resolver, fuel=20)
        return time.perf_counter() - start, False
    idx = space.sample_indices(limit, 0)
    confs = [space.unrank(i) for i in idx]
    start = time.perf_counter()
    for conf in confs:
        run_configuration(lattice, conf, resolver, fuel=20)
    return (time.perf_counter() - start) * len(space) / limit, True


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[3, 4, 5])
    p.add_argument("--plain-max", type=int, default=150_000, help="full plain run up to this many configurations")
    p.add_argument("--reference", action="store_true", help="only the whole-process ratio to --engine simulate")
    p.add_argument("--repeat", type=int, default=5, help="pairs of processes for --reference (default 5)")
    args = p.parse_args()
    if args.reference:
        for n in args.n:
            _reference_ratio(n, args.repeat)
        return
    lattice = parse_lattice("hex:2")
    resolver = ImplicitResolver()
    print(f"{'N':>2} {'configs':>10} {'distinct':>10} {'generated':>10} {'core s':>8} {'core st/s':>10} "
          f"{'process s':>9} {'plain s':>9} {'plain st/s':>10}")
    for n in args.n:
        space = ConfigurationSpace(lattice, n)
        scenarios = [Scenario.of(lattice, c) for c in space]
        stats = Stats()
        explore_scenarios(lattice, scenarios, resolver, fuel=20, stats=stats)
        del scenarios
        whole, summary, _ = _whole_process(n)
        assert summary["configurations"] == len(space)
        plain, estimated = _plain(lattice, space, resolver, args.plain_max)
        mark = "~" if estimated else " "
        print(f"{n:>2} {len(space):>10,} {stats.distinct:>10,} {stats.generated:>10,} {stats.seconds:>8.2f} "
              f"{stats.states_per_second:>10,.0f} {whole:>9.2f} {mark}{plain:>8.1f} {stats.generated / plain:>10,.0f}",
              flush=True)


if __name__ == "__main__":
    main()
