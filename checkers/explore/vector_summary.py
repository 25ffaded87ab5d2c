"""The vectorised summary: every configuration of a space checked without a Python object each.

For the summary-only run of ``check-safety`` (no ``--results``, no ``--store``, no
oracle) with a resolver that has the explorer's batch decision, the per-configuration
Python work — building configurations and scenarios, classifying, tallying — costs
more than the exploration itself (about 15 µs a configuration: ~50 s at N = 6).  Here
the configurations come from :meth:`ConfigurationSpace.arrays`, the explorer returns
arrays, and SPEC §8's classification (:func:`models.dynamics.classify`) and the tally
are applied to whole arrays.  Tests pin the result to the per-configuration path.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from models.dynamics import FUEL_EMERGENCY, LATE, LIVELOCK, LOSS_OF_SEPARATION, SAFE
from models.traffic import ConfigurationSpace

from checkers.explore.explorer import Stats
from checkers.explore.scenarios import fast_batch
from checkers.explore.vector_explorer import classify_arrays, explore_arrays
from checkers.results import Tally, closest_of_safe

__all__ = ["FastSummary", "classify_arrays", "summarise"]


@dataclass(frozen=True)
class FastSummary:
    """The tally of a whole space plus, per violation kind, the violating indices in order."""

    tally: Tally
    violations: dict[str, np.ndarray]

    @property
    def first_violation(self) -> int | None:
        firsts = [int(v[0]) for v in self.violations.values() if v.size]
        return min(firsts) if firsts else None


def summarise(
    space: ConfigurationSpace,
    resolver,
    *,
    fuel: int,
    indices: Sequence[int] | None = None,
    stats: Stats | None = None,
    on_finished: Callable[[int], None] | None = None,
    min_distance: float | None = None,
    margins: bool = True,
) -> FastSummary | None:
    """The summary of ``space`` (or of ``indices`` in it), or ``None`` if the fast path does not apply.

    ``min_distance``: the min-distance rule of the separation check; ``margins=False``: the
    summary's ``min_distance`` is not measured (``None``).
    """
    lattice = space.lattice
    batch = fast_batch(lattice, resolver, space.n)
    if batch is None:
        return None
    start = time.perf_counter()
    origins, dests = space.arrays(indices)
    C, n = origins.shape
    slots = np.broadcast_to(np.arange(n, dtype=np.int64), (C, n))
    res = explore_arrays(lattice, batch, origins, dests, slots, on_finished=on_finished, fuel=fuel,
                         min_distance=min_distance, margins=margins)
    loss, safe, livelock, flown = classify_arrays(res.landed_at, res.los_t, res.cycle_start, fuel=fuel)
    late = ~loss & ~safe & ~livelock
    dist = np.asarray(lattice.distances, dtype=np.int64)[origins * lattice.size + dests]
    kept = ~loss
    per_dist = np.bincount(dist[kept].ravel(), weights=flown[kept].ravel())
    tally = Tally(lattice)
    tally.merge(
        configurations=C,
        outcomes={
            SAFE: int(safe.sum()),
            LOSS_OF_SEPARATION: int(loss.sum()),
            FUEL_EMERGENCY: int((livelock | late).sum()),
            LIVELOCK: int(livelock.sum()),
            LATE: int(late.sum()),
        },
        # integer totals (exact in float64 far beyond any space we can explore)
        flown_by_dist={d: int(f) for d, f in enumerate(per_dist.tolist()) if f},
        aircraft=int(kept.sum()) * n,
        compute_seconds=time.perf_counter() - start,
        **closest_of_safe(res.min_sq, safe),
    )
    index = np.arange(C, dtype=np.int64) if indices is None else np.asarray(indices, dtype=np.int64)
    if stats is not None:
        stats.absorb(res.stats, path="vectorised")
    return FastSummary(
        tally,
        {LOSS_OF_SEPARATION: index[loss], LIVELOCK: index[livelock], FUEL_EMERGENCY: index[late]},
    )
