"""Equity of a resolver (the paper's Section 4): who pays the extra distance.

The *extra distance* of an aircraft is ``flown − dist(origin, destination)`` (edges), over
the configurations that did not lose separation (the same population as inefficiency,
SPEC §8).  Per fixed priority rank we report its mean and standard deviation; across
aircraft the Gini coefficient, both pooled over every aircraft of every configuration
and within each configuration (averaged over the configurations where anyone deviated,
since Gini is undefined when nobody did).

Extra distances are small integers, so everything is kept as histograms: exact, and
mergeable across workers.  Complexity :math:`O(N)` per result, :math:`O(F^2)` per Gini.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Mapping

from models.dynamics import LOSS_OF_SEPARATION
from models.lattice import Lattice

from checkers.results import ConfigResult

__all__ = ["gini", "gini_of_histogram", "EquityTally"]


def gini_of_histogram(hist: Mapping[int, int]) -> float | None:
    """Gini coefficient of a population given as ``{value: count}`` (values ≥ 0).

    ``Σ_v Σ_w c_v c_w |v − w| / (2 n² μ)``; ``None`` for an empty or all-zero population.
    """
    n = sum(hist.values())
    total = sum(v * c for v, c in hist.items())
    if n == 0 or total == 0:
        return None
    items = sorted(hist.items())
    diff = sum(cv * cw * abs(v - w) for v, cv in items for w, cw in items)
    return diff / (2 * n * total)


def gini(values) -> float | None:
    """Gini coefficient of a list of non-negative numbers (``None`` if all are zero)."""
    return gini_of_histogram(Counter(values))


class EquityTally:
    """Running equity statistics over a stream of :class:`ConfigResult`."""

    def __init__(self, lattice: Lattice) -> None:
        self.lattice = lattice
        self.by_rank: dict[int, Counter] = {}
        self.pooled: Counter = Counter()
        self._within_sum = 0.0
        self._within_count = 0
        self.configurations = 0

    def add(self, result: ConfigResult) -> None:
        if result.outcome == LOSS_OF_SEPARATION:
            return
        self.configurations += 1
        extra = [
            flown - self.lattice.dist(plan.origin, plan.destination)
            for plan, flown in zip(result.configuration.plans, result.flown)
        ]
        for rank, x in enumerate(extra):  # aircraft k has fixed priority k (SPEC §2)
            self.by_rank.setdefault(rank, Counter())[x] += 1
            self.pooled[x] += 1
        g = gini(extra)
        if g is not None:
            self._within_sum += g
            self._within_count += 1

    def rank_stats(self) -> list[dict]:
        """Per fixed priority rank (0 highest): aircraft, mean and standard deviation of extra distance."""
        out = []
        for rank in sorted(self.by_rank):
            hist = self.by_rank[rank]
            n = sum(hist.values())
            mean = sum(v * c for v, c in hist.items()) / n
            var = sum(c * (v - mean) ** 2 for v, c in hist.items()) / n
            out.append({"rank": rank, "aircraft": n, "mean_extra": mean, "std_extra": math.sqrt(var)})
        return out

    def metrics(self) -> dict:
        return {
            "configurations": self.configurations,
            "by_rank": self.rank_stats(),
            "gini_pooled": gini_of_histogram(self.pooled),
            "gini_within_mean": self._within_sum / self._within_count if self._within_count else None,
            "configurations_with_deviation": self._within_count,
        }
