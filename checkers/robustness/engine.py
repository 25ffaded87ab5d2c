"""Configurations checked under a disturbance: undisturbed results plus robustness, as a stream.

:func:`robust_stream` is what the ``explicit`` engine runs for a request with a
``disturbance`` (SPEC §10; :mod:`checkers.engines._robust` makes the engine's
report of it).  Per configuration it computes the undisturbed result (the explicit-state
explorer of :mod:`checkers.explore.scenarios`, so the ``outcomes`` tally is the one
``check-safety`` always gives) and the :class:`~models.disturbance.RobustResult` (the
vectorised search where the resolver has a batch decision, else the plain one), and
yields them as one :class:`~checkers.results.ConfigResult` (``robust`` set).
Configurations are taken in chunks so that memory does not grow with the space.  Also
here: the ``--results`` keys (:func:`robust_record`); the readable lines of the figures are
``check-safety``'s (:mod:`checkers.cli.safety_text`).
"""

from __future__ import annotations

import time
from dataclasses import replace
from itertools import islice

from models.disturbance import RobustResult
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION

from checkers.results import RobustTally  # noqa: F401  (re-exported: it was defined here)
from checkers.robustness.search import RobustSearch

__all__ = ["RobustTally", "robust_stream", "CHUNK", "robust_record"]

#: Configurations per chunk (one undisturbed exploration, then their searches).
CHUNK = 20_000
def robust_record(robust: RobustResult | None) -> dict:
    """The keys a ``--results`` record adds under a disturbance: ``"witness"`` (delays or lost
    rounds: the canonical schedules ``[[t, i], ...]`` or null per kind), ``"noncompliant"``
    (one outcome per aircraft, null for one not tried) or ``"by_set"`` (mixed equipage: one
    outcome per equipped set, in the order of ``robustness.by_set``); nothing without one."""
    if robust is None:
        return {}
    if robust.by_set is not None:  # mixed equipage (SPEC §13): the outcome per equipped set
        return {"by_set": list(robust.by_set)}
    if robust.witnesses is not None:
        w = robust.witnesses
        return {"witness": {LOSS_OF_SEPARATION: _pairs(w.loss_of_separation), FUEL_EMERGENCY: _pairs(w.fuel_emergency)}}
    return {"noncompliant": list(robust.noncompliant)}


def _pairs(schedule) -> list | None:
    return None if schedule is None else [list(d) for d in schedule]


class _Searches:
    """The searches of one run: the vectorised one when the resolver has a batch decision."""

    def __init__(self, lattice, resolver, disturbance, *, fuel: int, n: int) -> None:
        from checkers.robustness.vector import VectorSearch, vector_batch

        batch = vector_batch(lattice, resolver, n, getattr(disturbance, "budget", 1), fuel)
        self.disturbance = disturbance
        self.plain = RobustSearch(lattice, resolver, fuel=fuel)
        self.vector = None if batch is None else VectorSearch(lattice, batch, fuel=fuel, n=n)

    def results(self, chunk: list) -> list[RobustResult]:
        start = time.perf_counter()
        if self.vector is not None:
            out = self.vector.results(chunk, self.disturbance)
        else:
            out = []
            for conf in chunk:
                out.append(self.plain.result(conf, self.disturbance))
                self.plain.bound_memory()
        self.plain.stats.seconds += time.perf_counter() - start
        return out

    def stats(self, configurations: int) -> dict:
        figures = self.plain.stats.as_dict()
        if self.vector is not None:
            figures.update(self.vector.stats, configurations=configurations)
        figures["path"] = "vectorised" if self.vector is not None else "generic"
        return figures


def robust_stream(lattice, resolver, configurations, disturbance, *, fuel: int, n: int, explorer=None,
                  searches: _Searches | None = None):
    """One :class:`~checkers.results.ConfigResult` per configuration, in order: the
    undisturbed result (the explicit-state explorer) with ``robust`` set, chunk by chunk
    (:data:`CHUNK` configurations: memory does not grow with the space)."""
    from checkers.explore.scenarios import explicit_engine

    searches = searches or _Searches(lattice, resolver, disturbance, fuel=fuel, n=n)
    confs = iter(configurations)
    while chunk := list(islice(confs, CHUNK)):
        undisturbed = explicit_engine(lattice=lattice, configurations=chunk, resolver=resolver, fuel=fuel,
                                      stats=explorer)
        for result, robust in zip(undisturbed, searches.results(chunk)):
            yield replace(result, robust=robust)
