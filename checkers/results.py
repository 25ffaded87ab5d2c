"""Per-configuration runs and their aggregation into the metrics of SPEC §8.

:class:`ConfigResult` is what every engine (:mod:`checkers.engines`) reports per
configuration, :func:`run_configuration` the reference run they are all pinned against,
and :class:`Tally` the SPEC §8 totals of a stream of results.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from models.dynamics import FUEL_EMERGENCY, LATE, LIVELOCK, LOSS_OF_SEPARATION, SAFE, LossOfSeparation, Run, simulate
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import Configuration
from resolvers.base import Resolver

__all__ = ["ConfigResult", "Tally", "RobustTally", "run_configuration", "closest_of_safe"]


@dataclass(frozen=True)
class ConfigResult:
    """The outcome of one configuration under one resolver (SPEC §8).

    ``run`` is the full run when the engine has it (needed to write a trace); an engine
    that does not keep runs leaves it ``None`` and traces are re-simulated on demand.
    ``min_distance`` is the run's smallest distance between two airborne aircraft along
    their segments, in edge lengths (:mod:`models.geometry`; ``None``: never two airborne
    together).  Every engine that gives records computes it, bit for bit the same.
    """

    configuration: Configuration
    outcome: str
    subkind: str | None
    flown: tuple[int, ...]
    los: LossOfSeparation | None
    seconds: float
    run: Run | None = field(default=None, compare=False, repr=False)
    min_distance: float | None = None
    #: Under a disturbance (SPEC §10): the configuration's
    #: :class:`~models.disturbance.RobustResult` (witnesses or non-compliance outcomes).
    robust: object = field(default=None, compare=False, repr=False)

    @property
    def index(self) -> int | None:
        return self.configuration.index

    @property
    def violation(self) -> str | None:
        """The trace kind of this result: loss_of_separation, livelock, fuel_emergency or None."""
        if self.outcome == LOSS_OF_SEPARATION:
            return LOSS_OF_SEPARATION
        if self.outcome == FUEL_EMERGENCY:
            return LIVELOCK if self.subkind == LIVELOCK else FUEL_EMERGENCY
        return None


def run_configuration(
    lattice: Lattice, configuration: Configuration, resolver: Resolver, *, fuel: int, min_distance: float | None = None,
    margins: bool = False,
) -> ConfigResult:
    """Simulate one configuration with the canonical priorities and classify it.

    ``min_distance``: the min-distance rule (``check-safety --min-distance``), if any;
    ``margins``: measure the result's ``min_distance`` (else ``None``), as every engine does.
    """
    scenario = Scenario.of(lattice, configuration)
    start = time.perf_counter()
    run = simulate(scenario, resolver.policy(scenario), fuel=fuel, min_distance=min_distance, margins=margins)
    seconds = time.perf_counter() - start
    return ConfigResult(configuration, run.outcome, run.subkind, run.flown, run.los, seconds, run, run.min_distance)


class Tally:
    """Running totals of SPEC §8 metrics over a stream of results.

    Invariants: ``safe + loss_of_separation + fuel_emergency == configurations`` and
    ``livelock + late == fuel_emergency``.  Inefficiency is pooled over every aircraft of
    every configuration that did not lose separation: ``Σ flown / dist`` over their count.
    The sum is kept as integer totals of ``flown`` per plan length, so it is exact and the
    same whatever the order or grouping of the results (one configuration at a time, or
    whole arrays from the vectorised explorer via :meth:`merge`).
    """

    def __init__(self, lattice: Lattice) -> None:
        self.lattice = lattice
        self.configurations = 0
        self.outcomes = {SAFE: 0, LOSS_OF_SEPARATION: 0, FUEL_EMERGENCY: 0, LIVELOCK: 0, LATE: 0}
        self._flown_by_dist: dict[int, int] = {}
        self._aircraft = 0
        self.compute_seconds = 0.0
        #: The smallest ``min_distance`` of the safe configurations and how many reach it
        #: (``None`` / 0 until a safe configuration with two aircraft airborne together is added).
        self.min_distance: float | None = None
        self.min_distance_count = 0

    def add_closest(self, value: float | None, count: int = 1) -> None:
        """Fold ``count`` safe configurations at ``value`` into the smallest min_distance."""
        if value is None or count <= 0:
            return
        if self.min_distance is None or value < self.min_distance:
            self.min_distance, self.min_distance_count = value, count
        elif value == self.min_distance:  # exact: every engine computes the same double
            self.min_distance_count += count

    def add(self, result: ConfigResult) -> None:
        self.configurations += 1
        if result.outcome == SAFE:
            self.add_closest(result.min_distance)
        self.outcomes[result.outcome] += 1
        if result.outcome == FUEL_EMERGENCY:
            self.outcomes[result.subkind] += 1
        if result.outcome != LOSS_OF_SEPARATION:
            for plan, flown in zip(result.configuration.plans, result.flown):
                d = self.lattice.dist(plan.origin, plan.destination)
                self._flown_by_dist[d] = self._flown_by_dist.get(d, 0) + flown
                self._aircraft += 1
        self.compute_seconds += result.seconds

    @property
    def flown_by_dist(self) -> dict[int, int]:
        """Edges flown, summed per plan length (the mean inefficiency's numerator), a copy."""
        return dict(self._flown_by_dist)

    @property
    def aircraft(self) -> int:
        """Aircraft counted in :attr:`flown_by_dist` (those of safe and late runs)."""
        return self._aircraft

    def merge(
        self,
        *,
        configurations: int,
        outcomes: dict[str, int],
        flown_by_dist: dict[int, int],
        aircraft: int,
        compute_seconds: float,
        min_distance: float | None = None,
        min_distance_count: int = 0,
    ) -> None:
        """Add totals computed elsewhere (``outcomes`` holds the five counters).

        ``min_distance`` / ``min_distance_count``: the smallest ``min_distance`` of the safe
        configurations among them, and how many reach it.
        """
        self.add_closest(min_distance, min_distance_count)
        self.configurations += configurations
        for k, v in outcomes.items():
            self.outcomes[k] += v
        for d, f in flown_by_dist.items():
            self._flown_by_dist[d] = self._flown_by_dist.get(d, 0) + f
        self._aircraft += aircraft
        self.compute_seconds += compute_seconds

    @property
    def violations(self) -> int:
        return self.outcomes[LOSS_OF_SEPARATION] + self.outcomes[FUEL_EMERGENCY]

    @property
    def inefficiency(self) -> float | None:
        if not self._aircraft:
            return None
        return sum(f / d for d, f in sorted(self._flown_by_dist.items())) / self._aircraft

    def metrics(self) -> dict:
        n = self.configurations
        return {
            "configurations": n,
            "outcomes": dict(self.outcomes),
            "p_loss_of_separation": self.outcomes[LOSS_OF_SEPARATION] / n if n else 0.0,
            "p_fuel_emergency": self.outcomes[FUEL_EMERGENCY] / n if n else 0.0,
            "inefficiency": self.inefficiency,
            "compute_seconds_mean": self.compute_seconds / n if n else 0.0,
            "min_distance": self.min_distance,
            "min_distance_count": self.min_distance_count,
        }


def closest_of_safe(min_sq, safe) -> dict:
    """``min_distance`` / ``min_distance_count`` of :meth:`Tally.merge` from squared distances.

    ``min_sq`` (NumPy float array) holds each configuration's squared ``min_distance`` (``inf``: none),
    ``safe`` the mask of safe configurations.  :math:`O(C)`.
    """
    import numpy as np

    kept = min_sq[safe & np.isfinite(min_sq)]
    if not kept.size:
        return {"min_distance": None, "min_distance_count": 0}
    low = kept.min()
    return {"min_distance": math.sqrt(float(low)), "min_distance_count": int((kept == low).sum())}
#: The failures a disturbance can cause (SPEC §10: no livelock/late split).
_ROBUST_KINDS = (LOSS_OF_SEPARATION, FUEL_EMERGENCY)


class RobustTally:
    """The ``robustness`` figures of SPEC §10 over a stream of :class:`~models.disturbance.RobustResult`.

    ``loss_of_separation`` counts configurations with a LoS witness (delays) or where some
    non-compliant aircraft leads to a LoS; ``fuel_emergency`` likewise; ``robust`` those
    with neither.  For non-compliance ``by_aircraft[i]`` counts per aircraft (``None`` for an
    aircraft not tried); for mixed equipage (SPEC §13) ``by_set`` counts per equipped set, in
    the disturbance's order (``{"equipped": [...], "loss_of_separation", "fuel_emergency"}``).
    ``first`` is the first non-robust index, ``witnesses[kind]`` the
    first ``limit`` non-robust results of each kind.
    """

    def __init__(self, disturbance, n: int, *, limit: int) -> None:
        from models.disturbance import NonCompliance

        self.disturbance = disturbance
        self.configurations = 0
        self.counts = {LOSS_OF_SEPARATION: 0, FUEL_EMERGENCY: 0}
        self.robust = 0
        self.first: int | None = None
        self.witnesses: dict[str, list] = {kind: [] for kind in _ROBUST_KINDS}
        self._limit = limit
        tried = set(disturbance.candidates(n)) if isinstance(disturbance, NonCompliance) else set()
        self.by_aircraft = [({kind: 0 for kind in _ROBUST_KINDS} if i in tried else None) for i in range(n)] if tried else None
        sets = getattr(disturbance, "sets", None)  # MixedEquipage (SPEC §13): counts per equipped set
        self.by_set = None if sets is None else [{"equipped": list(e), **{kind: 0 for kind in _ROBUST_KINDS}}
                                                 for e in sets]

    def add(self, result) -> None:
        self.configurations += 1
        self.robust += result.robust
        if not result.robust and self.first is None:
            self.first = result.index
        for kind, hit in ((LOSS_OF_SEPARATION, result.loss_of_separation), (FUEL_EMERGENCY, result.fuel_emergency)):
            if hit:
                self.counts[kind] += 1
                if len(self.witnesses[kind]) < self._limit:
                    self.witnesses[kind].append(result)
        if self.by_aircraft is not None:
            for i, outcome in enumerate(result.noncompliant):
                if outcome in _ROBUST_KINDS:
                    self.by_aircraft[i][outcome] += 1
        if self.by_set is not None:
            for entry, outcome in zip(self.by_set, result.by_set):
                if outcome in _ROBUST_KINDS:
                    entry[outcome] += 1

    def as_dict(self) -> dict:
        """The ``robustness`` key of a ``--json`` summary."""
        out = {"configurations": self.configurations, **self.counts, "robust": self.robust}
        if self.by_aircraft is not None:
            out["by_aircraft"] = [None if x is None else dict(x) for x in self.by_aircraft]
        if self.by_set is not None:
            out["by_set"] = [dict(x) for x in self.by_set]
        return out
