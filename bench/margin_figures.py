"""The margin figures of docs/margins.md: min_distance over the safe configurations, per N.

For each N, every configuration of the lattice under the paper's rules (the compiled
kernel with margins measured), and prints the histogram of ``min_distance`` (edge
lengths) over the safe configurations, the smallest and how many reach it.  The same
figures as ``check-safety --n N --margins --json`` (``min_distance``, ``min_distance_count``).

    python3 bench/margin_figures.py --n 2 3 4 5 6
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter

import numpy as np

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.explore import kernel


def histogram(space, resolver, *, fuel: int) -> tuple[Counter, int, int]:
    """``(Counter of squared min_distance over safe runs, safe count, all count)``, chunk by chunk."""
    tables = kernel.resolver_tables(space, resolver)
    block = kernel.Block.empty(kernel.CHUNK, space.n)
    args = kernel.Margins(measure=True).args(space.lattice)
    counts: Counter = Counter()
    safe = 0
    for idx in kernel.index_chunks(None, len(space), kernel.CHUNK):
        b = block.view(len(idx))
        kernel.fly_block(tables, idx, fuel, b, args)
        if (b.code == 4).any():
            raise SystemExit("a run overflowed the kernel's history: not counted here")
        ok = b.code == 0
        safe += int(ok.sum())
        values, freq = np.unique(b.mind[ok], return_counts=True)
        counts.update(dict(zip(values.tolist(), freq.tolist())))
    return counts, safe, len(space)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, nargs="+", default=[2, 3, 4, 5, 6])
    p.add_argument("--lattice", default="hex:2")
    p.add_argument("--fuel", type=int, default=20)
    args = p.parse_args()
    lattice = parse_lattice(args.lattice)
    resolver = make_resolver("implicit")
    kernel.ensure_compiled()
    for n in args.n:
        start = time.perf_counter()
        space = ConfigurationSpace(lattice, n, min_len=4)
        counts, safe, total = histogram(space, resolver, fuel=args.fuel)
        finite = sorted(k for k in counts if math.isfinite(k))
        low = finite[0] if finite else None
        reach = counts.get(low, 0)
        print(f"N={n}: {total:,} configurations, {safe:,} safe; min_distance "
              f"{'n/a' if low is None else f'{math.sqrt(low):.4f}'} reached by {reach:,} "
              f"({100 * reach / max(safe, 1):.2f} % of the safe); {time.perf_counter() - start:.1f} s")
        for k in finite:
            print(f"    {math.sqrt(k):.4f}  {counts[k]:>10,}  ({100 * counts[k] / safe:6.2f} %)")


if __name__ == "__main__":
    main()
