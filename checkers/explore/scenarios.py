"""Scenarios explored with the explicit-state explorer that fits them (behind the ``explicit`` engine).

Chooses the vectorised path (:mod:`checkers.explore.vector_explorer`) when the resolver offers a batch
decision and the states fit a packed key, else the generic explorer
(:class:`checkers.explore.explorer.Explorer` over :func:`models.system.system_for`).  Either way
it yields one :class:`~checkers.results.ConfigResult` per configuration, in the order
given, equal to the reference engine's; ``stats`` (if given) receives the explorer's
counters.
"""

from __future__ import annotations

import math
import time
from itertools import permutations
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np

from models.dynamics import FUEL_EMERGENCY, LATE, LIVELOCK, LOSS_OF_SEPARATION, SAFE, classify
from models.geometry import distance
from models.lattice import Lattice
from models.state import Scenario
from models.system import system_for
from models.traffic import Configuration

from checkers.explore.explorer import Explorer, Stats
from checkers.explore.vector_explorer import classify_arrays, explore_arrays, key_layout
from checkers.results import ConfigResult

__all__ = ["explicit_engine", "explore_scenarios", "all_priority_orders", "fast_batch"]


def fast_batch(lattice: Lattice, resolver, n: int):
    """The resolver's vectorised decision if the fast path applies, else ``None``."""
    make = getattr(resolver, "batch", None)
    if make is None or lattice.size >= 128 or key_layout(lattice.size, n) is None:
        return None
    return make(lattice)


def explore_scenarios(
    lattice: Lattice,
    scenarios: Sequence[Scenario],
    resolver,
    *,
    fuel: int,
    stats: Stats | None = None,
    on_finished: Callable[[int], None] | None = None,
    min_distance: float | None = None,
    margins: bool = True,
) -> list[tuple[str, str | None, tuple[int, ...], object, float | None]]:
    """``(outcome, subkind, flown, los, min_distance)`` per scenario (all of the same ``N``).

    ``on_finished(k)``: ``k`` more scenarios have been decided (progress; fast path only).
    ``min_distance``: the min-distance rule (:func:`models.dynamics.separation_losses`);
    ``margins=False``: neither path measures ``min_distance`` (``None``).
    """
    if not scenarios:
        return []
    n = scenarios[0].n
    batch = fast_batch(lattice, resolver, n)
    out = []
    if batch is None:
        # Without margins the generic path skips measuring closest approaches (~15 % of a step).
        explorer = Explorer(system_for(lattice, resolver, min_distance=min_distance, measure=margins))
        for o in explorer.explore(scenarios, fuel=fuel):
            out.append((o.outcome, o.subkind, o.flown, o.los, distance(o.min_sq)))
        work = explorer.stats
    else:
        origins = np.array([sc.origins for sc in scenarios], dtype=np.int64)
        dests = np.array([sc.destinations for sc in scenarios], dtype=np.int64)
        slots = np.argsort(np.array([sc.priorities for sc in scenarios], dtype=np.int64), axis=1, kind="stable")
        res = explore_arrays(lattice, batch, origins, dests, slots, on_finished=on_finished, fuel=fuel,
                             min_distance=min_distance, margins=margins)
        landed = res.landed_at.tolist()
        cyc = res.cycle_start.tolist()
        closest = [None if math.isinf(x) else x for x in res.min_sq.tolist()]
        for c in range(len(scenarios)):
            outcome, subkind, flown = classify(
                landed_at=[None if x < 0 else x for x in landed[c]],
                los=res.los[c],
                cycle_start=None if cyc[c] < 0 else cyc[c],
                fuel=fuel,
            )
            out.append((outcome, subkind, flown, res.los[c], distance(closest[c])))
        work = res.stats
    if stats is not None:
        stats.absorb(work, path="generic" if batch is None else "vectorised")
    return out


def explicit_engine(
    *,
    lattice: Lattice,
    configurations: Iterable[Configuration],
    resolver,
    fuel: int,
    stats: Stats | None = None,
    on_finished: Callable[[int], None] | None = None,
    min_distance: float | None = None,
    margins: bool = False,
) -> Iterator[ConfigResult]:
    """The engine: every configuration with its canonical priorities, explored together.

    ``margins``: give each result its ``min_distance`` (measured only then on the vectorised
    path; without ``margins`` results carry ``None``, as the reference's do).
    """
    confs = list(configurations)
    if not confs:
        return
    start = time.perf_counter()
    batch = fast_batch(lattice, resolver, confs[0].n)
    if batch is None:
        results = explore_scenarios(lattice, [Scenario.of(lattice, c) for c in confs], resolver, fuel=fuel,
                                    stats=stats, on_finished=on_finished, min_distance=min_distance, margins=margins)
    else:
        results = _explore_canonical(lattice, confs, batch, fuel=fuel, stats=stats, on_finished=on_finished,
                                     min_distance=min_distance, margins=margins)
    # The explorer's time spread evenly: shared states make per-configuration time moot.
    each = (time.perf_counter() - start) / len(confs)
    for conf, (outcome, subkind, flown, los, closest) in zip(confs, results):
        yield ConfigResult(conf, outcome, subkind, flown, los, each, min_distance=closest if margins else None)


def _explore_canonical(
    lattice: Lattice, confs: Sequence[Configuration], batch, *, fuel: int, stats: Stats | None,
    on_finished: Callable[[int], None] | None, min_distance: float | None, margins: bool,
) -> Iterator[tuple[str, str | None, tuple[int, ...], object, float | None]]:
    """:func:`explore_scenarios`' vectorised path for configurations with their canonical priorities.

    The same explorer and the same classification (:func:`classify_arrays` is
    :func:`models.dynamics.classify` over arrays, pinned to it by a test), without a
    :class:`~models.state.Scenario` or a ``classify`` call per configuration: the
    configurations go in as two arrays and the outcomes come out as whole columns: the
    streamed engine's whole process at N = 4 went from 3.75 s of CPU to 2.71 s (docs/explorer.md).
    """
    n = confs[0].n
    plans = [p for c in confs for p in c.plans]
    origins = np.fromiter((p.origin for p in plans), np.int64, len(plans)).reshape(len(confs), n)
    dests = np.fromiter((p.destination for p in plans), np.int64, len(plans)).reshape(len(confs), n)
    slots = np.broadcast_to(np.arange(n, dtype=np.int64), origins.shape)
    res = explore_arrays(lattice, batch, origins, dests, slots, on_finished=on_finished, fuel=fuel,
                         min_distance=min_distance, margins=margins)
    if stats is not None:
        stats.absorb(res.stats, path="vectorised")
    loss, safe, livelock, flown = classify_arrays(res.landed_at, res.los_t, res.cycle_start, fuel=fuel)
    # 0 safe, 1 loss, 2 livelock, 3 late: the (outcome, subkind) pairs of classify
    kind = np.where(safe, 0, np.where(loss, 1, np.where(livelock, 2, 3))).tolist()
    pairs = ((SAFE, None), (LOSS_OF_SEPARATION, None), (FUEL_EMERGENCY, LIVELOCK), (FUEL_EMERGENCY, LATE))
    closest = [None if math.isinf(x) else distance(x) for x in res.min_sq.tolist()]
    for k, row, los, d in zip(kind, flown.tolist(), res.los, closest):
        outcome, subkind = pairs[k]
        yield outcome, subkind, tuple(row), los, d


def all_priority_orders(n: int) -> list[tuple[int, ...]]:
    """Every priority assignment of ``n`` aircraft, the canonical one first."""
    return [tuple(p) for p in permutations(range(n))]


def check_all_priorities(
    lattice: Lattice,
    configurations: Iterable[Configuration],
    resolver,
    *,
    fuel: int,
    stats: Stats | None = None,
    on_finished: Callable[[int], None] | None = None,
) -> Iterator[tuple[Configuration, list[tuple[tuple[int, ...], ConfigResult]]]]:
    """Every configuration under every priority order, explored together.

    Yields ``(configuration, failures)`` per configuration, ``failures`` being the orders
    whose run is not safe with their results, shortest violation first (a loss of
    separation at time ``t`` counts as ``t``, a fuel emergency as the fuel), ties in order
    of the permutations.  All orders of all configurations share one visited set, so a
    state reached under several orders is expanded once.  ``on_finished(k)``: ``k`` more
    scenarios (configuration x order) decided (progress; fast path only).
    """
    confs = list(configurations)
    if not confs:
        return
    orders = all_priority_orders(confs[0].n)
    scenarios = [Scenario.of(lattice, c, p) for c in confs for p in orders]
    results = explore_scenarios(lattice, scenarios, resolver, fuel=fuel, stats=stats, on_finished=on_finished)
    k = len(orders)
    for ci, conf in enumerate(confs):
        failures = []
        for oi, order in enumerate(orders):
            outcome, subkind, flown, los, closest = results[ci * k + oi]
            if outcome != "safe":
                failures.append((order, ConfigResult(conf, outcome, subkind, flown, los, 0.0, min_distance=closest)))
        failures.sort(key=lambda f: f[1].los.t if f[1].los is not None else fuel)
        yield conf, failures
