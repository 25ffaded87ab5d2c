"""Benchmark: ``check-safety --equipped mixed`` (SPEC §13) on the compiled kernel against plain Python.

A benchmark, not a test: numbers depend on the machine and its load (this 2-core machine
is shared by several developers: prefer the ratio, measured in the same run).

    python3 bench/bench_mixed.py [--n 4] [--plain 300] [--repeat 3]

Warm kernel (compiled and loaded once before timing): every non-empty proper equipped set
(``2^N - 2``: 14 at N = 4) over every configuration (122,415 at N = 4), one thread, wall
and CPU time, as :func:`checkers.explore.kernel.mixed.robust_figures` counts them.  Plain
Python: :func:`models.disturbance.fly` with :class:`resolvers.mixed.MixedResolver`, one run
per (configuration, set), on a seeded sample of ``--plain`` configurations; its cost per
(configuration, set) is projected onto the whole sweep.  Also one lost round (everyone
equipped) on the kernel.
"""

from __future__ import annotations

import argparse
import random
import time

from models.disturbance import LostRounds, MixedEquipage, fly
from models.lattice import hex_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.mixed import MixedResolver, equipage_sets

from checkers.explore import kernel
from checkers.explore.kernel.mixed import robust_figures


def _timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--plain", type=int, default=300, help="configurations of the plain Python sample")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    lattice = hex_lattice(2)
    space = ConfigurationSpace(lattice, args.n)
    sets = equipage_sets(args.n)
    mixed = MixedEquipage(sets)
    baseline = MixedResolver(equipped=[])
    kernel.ensure_compiled()
    robust_figures(ConfigurationSpace(lattice, 2), baseline, fuel=20, disturbance=MixedEquipage(equipage_sets(2)))
    robust_figures(ConfigurationSpace(lattice, 2), MixedResolver(equipped=[0, 1]), fuel=20, disturbance=LostRounds(1))
    runs = space.count * len(sets)
    best = None
    for _ in range(args.repeat):
        f, wall, cpu = _timed(lambda: robust_figures(space, baseline, fuel=20, disturbance=mixed))
        best = (wall, cpu) if best is None or wall < best[0] else best
    print(f"N={args.n}: {space.count:,} configurations x {len(sets)} equipped sets = {runs:,} runs")
    print(f"  kernel, warm, 1 thread: {best[0]:.2f} s wall, {best[1]:.2f} s CPU (best of {args.repeat}); "
          f"{1e6 * best[0] / runs:.3f} us per (configuration, set), {1e6 * best[0] / space.count:.2f} us per "
          "configuration (all sets)")
    print(f"  fail under some mix: {f.configurations - f.robust:,} ({(f.configurations - f.robust) / f.configurations:.1%})")
    g, wall, cpu = _timed(lambda: robust_figures(space, MixedResolver(equipped=list(range(args.n))), fuel=20,
                                                 disturbance=LostRounds(1)))
    print(f"  one lost round (everyone equipped), kernel: {wall:.2f} s wall, {cpu:.2f} s CPU; "
          f"{g.configurations - g.robust:,} not robust")
    sample = sorted(random.Random(1).sample(range(space.count), min(args.plain, space.count)))
    fleets = [baseline.with_equipped(e) for e in sets]

    def plain():
        for i in sample:
            scenario = Scenario.of(lattice, space.unrank(i))
            for fleet in fleets:
                fly(scenario, fleet.policy(scenario), fuel=20)

    _, wall, cpu = _timed(plain)
    each = wall / (len(sample) * len(sets))
    print(f"  plain Python (models.disturbance.fly), {len(sample)} configurations x {len(sets)} sets: {wall:.2f} s; "
          f"{1e6 * each:.1f} us per (configuration, set); the whole sweep projected {each * runs / 60:.1f} min")
    print(f"  kernel speed-up: {each / (best[0] / runs):,.0f}x")


if __name__ == "__main__":
    main()
