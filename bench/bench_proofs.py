"""Solver times of the Z3 proofs: prove-pairwise per geometry, BMC per configuration and
symbolic.  Prints numbers; asserts nothing (speed targets live here, not in tests).

    python3 bench/bench_proofs.py [--bmc-sample K] [--symbolic-depth D] [--all-n3]
"""

from __future__ import annotations

import argparse
import time

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from proofs.bmc import bmc_configurations, bmc_symbolic
from proofs.pairwise import prove_pairwise
from resolvers.rules import DEFAULT_RULES


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--bmc-sample", type=int, default=1000)
    p.add_argument("--symbolic-depth", type=int, default=3)
    p.add_argument("--all-n3", action="store_true", help="per-configuration BMC of all 13,840 N=3 configurations")
    args = p.parse_args()
    for spec in ("hex:2", "para:5x4", "hex:4", None):
        lattice = None if spec is None else parse_lattice(spec)
        r = prove_pairwise(lattice=lattice, rules=DEFAULT_RULES)
        times = ", ".join(f"{o.name} {o.status} {o.seconds:.2f} s" for o in r.obligations)
        print(f"prove-pairwise {r.geometry:<16} {r.status:<8} {times}")
    hex2 = parse_lattice("hex:2")
    space = ConfigurationSpace(hex2, 3)
    indices = range(len(space)) if args.all_n3 else space.sample_indices(args.bmc_sample, 0)
    start = time.perf_counter()
    found = solver = 0.0
    count = 0
    for _, finding, seconds in bmc_configurations(
        lattice=hex2, rules=DEFAULT_RULES, configurations=(space.unrank(i) for i in indices), depth=20
    ):
        count += 1
        solver += seconds
        found += finding is not None
    wall = time.perf_counter() - start
    print(f"bmc per-configuration N=3 depth 20: {count} configurations, {int(found)} findings, "
          f"solver {solver:.1f} s ({1000 * solver / count:.1f} ms/config), wall {wall:.1f} s")
    for depth in range(1, args.symbolic_depth + 1):
        r = bmc_symbolic(lattice=hex2, rules=DEFAULT_RULES, n=3, depth=depth)
        print(f"bmc symbolic N=3 all 13,840 configurations depth {depth}: findings {len(r.findings)}, "
              f"clear depths {r.clear_depths}, {r.seconds:.1f} s")


if __name__ == "__main__":
    main()
