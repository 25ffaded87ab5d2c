"""Mixed equipage and lost rounds (SPEC §13) on the compiled kernel.

The kernel's mode 3 (:func:`checkers.explore.kernel.nominal.fly_rows`) flies a mixed
fleet: the implicit step for the unequipped, the collaborative round with their nominal
moves as fixed options for the equipped, and optionally one lost round per row.  Here:

* :func:`equipage_chunks`: every configuration under every equipped set of
  :class:`~models.disturbance.MixedEquipage`, one kernel pass per set;
* :func:`lost_chunks`: the canonical witnesses under at most **one** lost round.  Per
  configuration the undisturbed run gives who is airborne when (``flown``); each
  candidate ``(t, i)`` (``i`` equipped and airborne at ``t``) is one row, flown with the
  lost round; rows are in ``(t, i)`` order, so the first row of a kind is the canonical
  witness (SPEC §10's order: fewest lost rounds, then lexicographic).

Both yield, chunk by chunk, numpy arrays (no Python object per configuration), which
:func:`robust_results` turns into :class:`~models.disturbance.RobustResult` and
:func:`robust_figures` into the ``robustness`` figures.  A row whose fuel-free continuation
outran the kernel's history buffer (``OVERFLOW``) is flown again with
:func:`models.disturbance.fly`, the reference.  ``tests/test_mixed_kernel.py`` pins both
against the explicit explorer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator, Sequence

import numpy as np

from models.disturbance import LostRounds, MixedEquipage, RobustResult, Witnesses, fly
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE
from models.state import Scenario

__all__ = ["equipage_chunks", "lost_chunks", "robust_results", "robust_figures", "refuses_mixed", "Figures"]

#: Row outcomes here: 0 safe, 1 loss of separation, 2 fuel emergency (kernel codes 2 and 3).
_OUTCOME = (SAFE, LOSS_OF_SEPARATION, FUEL_EMERGENCY)
CHUNK = 1 << 13


def refuses_mixed(disturbance) -> str | None:
    """Why the kernel cannot run this SPEC §13 worst case, else ``None``."""
    if isinstance(disturbance, LostRounds) and disturbance.budget > 1:
        return (f"the kernel searches at most 1 lost round, not {disturbance.budget} (the explicit explorer "
                "branches on any number)")
    return None


def _codes(space, resolver, indices: np.ndarray, fuel: int, *, lost_t=None, lost_i=None, plans=None):
    """Kernel outcome codes (0 safe, 1 LoS, 2 FE), ``flown`` and overflow flags of ``indices``."""
    from checkers.explore import kernel
    from checkers.explore.kernel.nominal import LATE, LIVELOCK, LOS_FIELDS, NO_LOST, OVERFLOW, fly_rows

    tables = kernel.resolver_tables(space, resolver)
    C, n = len(indices), space.n
    # The row outputs of fly_rows (the layout of the kernel's own blocks).
    code, flown, los = np.zeros(C, np.int8), np.zeros((C, n), np.int16), np.zeros((C, LOS_FIELDS), np.int32)
    mind = np.full(C, np.inf)
    if plans is None:
        plans = np.zeros((C, n), np.int32)
        kernel.unrank_rows(tables, indices, plans)
    margins = kernel.Margins().args(space.lattice)
    lost = [NO_LOST if a is None else np.ascontiguousarray(a, np.int64) for a in (lost_t, lost_i)]
    fly_rows(plans, tables.plan_o, tables.plan_d, *tables.rules_args(fuel), code, flown, los,
             *margins, mind, tables.emask, *lost)
    over = code == OVERFLOW
    code[(code == LIVELOCK) | (code == LATE)] = 2
    return code, flown, plans, over


def _index_chunks(space, indices) -> Iterator[np.ndarray]:
    total = space.count if indices is None else len(indices)
    for a in range(0, total, CHUNK):
        b = min(total, a + CHUNK)
        yield np.arange(a, b, dtype=np.int64) if indices is None else np.asarray(indices[a:b], dtype=np.int64)


def equipage_chunks(space, resolver, *, fuel: int, disturbance: MixedEquipage,
                    indices: Sequence[int] | None = None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """``(indices, outcomes)`` per chunk: ``outcomes[c, s]`` is 0 safe, 1 LoS, 2 FE for set ``s``."""
    fleets = [resolver.with_equipped(e) for e in disturbance.sets]
    for idx in _index_chunks(space, indices):
        out = np.zeros((len(idx), len(fleets)), np.int8)
        for s, fleet in enumerate(fleets):
            code, _, _, over = _codes(space, fleet, idx, fuel)
            for c in np.flatnonzero(over):  # the reference, for the rare run the kernel could not finish
                scenario = Scenario.of(space.lattice, space.unrank(int(idx[c])))
                code[c] = _OUTCOME.index(fly(scenario, fleet.policy(scenario), fuel=fuel).outcome)
            out[:, s] = code
        yield idx, out


def lost_chunks(space, resolver, *, fuel: int, indices: Sequence[int] | None = None
                ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(indices, los, fe)`` per chunk under at most one lost round.

    ``los[c]`` is the canonical LoS witness as ``(t, i)``; ``(-1, -1)`` for none and
    ``(-2, -2)`` for the empty schedule (the undisturbed run loses separation); ``fe`` likewise.
    """
    equipped = np.asarray(resolver.equipped, dtype=np.int64)
    T = np.arange(fuel, dtype=np.int64)
    for idx in _index_chunks(space, indices):
        C = len(idx)
        code0, flown0, plans0, over0 = _codes(space, resolver, idx, fuel)
        plans0 = plans0.copy()
        code0 = _fix(space, resolver, idx, code0, over0, fuel, None)
        # Candidates (t, i) in lexicographic order per configuration: i equipped, airborne at t.
        airborne = T[None, :, None] < flown0[:, None, :][:, :, equipped].astype(np.int64)  # (C, F, |E|)
        c_of, t_of, e_of = np.nonzero(airborne)  # row-major: sorted by (c, t, i)
        i_of = equipped[e_of]
        los = np.full((C, 2), -1, np.int64)
        fe = np.full((C, 2), -1, np.int64)
        los[code0 == 1] = -2
        fe[code0 == 2] = -2
        if len(c_of):
            code, _, _, over = _codes(space, resolver, idx[c_of], fuel, lost_t=t_of, lost_i=i_of, plans=plans0[c_of])
            code = _fix(space, resolver, idx[c_of], code, over, fuel, np.stack([t_of, i_of], axis=1))
            for kind, out in ((1, los), (2, fe)):
                hit = np.flatnonzero(code == kind)
                first_c, first_row = np.unique(c_of[hit], return_index=True)
                rows = hit[first_row]
                keep = out[first_c, 0] == -1
                out[first_c[keep], 0] = t_of[rows[keep]]
                out[first_c[keep], 1] = i_of[rows[keep]]
        yield idx, los, fe


def _fix(space, resolver, idx, code, over, fuel, lost) -> np.ndarray:
    """``code`` with its overflow rows flown by the reference (:func:`models.disturbance.fly`)."""
    for r in np.flatnonzero(over):
        scenario = Scenario.of(space.lattice, space.unrank(int(idx[r])))
        run = fly(scenario, resolver.coordinated(scenario), fuel=fuel,
                  lost=() if lost is None else [tuple(int(x) for x in lost[r])])
        code[r] = _OUTCOME.index(run.outcome)
    return code


def _schedule(pair) -> tuple | None:
    t, i = int(pair[0]), int(pair[1])
    return None if t == -1 else () if t == -2 else ((t, i),)


def robust_results(space, resolver, *, fuel: int, disturbance, indices: Sequence[int] | None = None
                   ) -> Iterator[RobustResult]:
    """One :class:`~models.disturbance.RobustResult` per configuration, in order."""
    if isinstance(disturbance, MixedEquipage):
        for idx, out in equipage_chunks(space, resolver, fuel=fuel, disturbance=disturbance, indices=indices):
            for c, index in enumerate(idx):
                yield RobustResult(int(index), by_set=tuple(_OUTCOME[x] for x in out[c]))
        return
    for idx, los, fe in lost_chunks(space, resolver, fuel=fuel, indices=indices):
        for c, index in enumerate(idx):
            yield RobustResult(int(index), witnesses=Witnesses(_schedule(los[c]), _schedule(fe[c])), lost=True)


@dataclass
class Figures:
    """The ``robustness`` figures of a SPEC §13 worst case, counted in numpy."""

    configurations: int = 0
    robust: int = 0
    loss_of_separation: int = 0
    fuel_emergency: int = 0
    #: ``[LoS, FE]`` per equipped set (mixed equipage)
    by_set: list = field(default_factory=list)
    #: the first non-robust indices of each kind (at most ``limit``)
    first: dict = field(default_factory=lambda: {LOSS_OF_SEPARATION: [], FUEL_EMERGENCY: []})
    #: failing configurations by number of equipped aircraft (mixed equipage): ``{k: [LoS, FE, any]}``
    by_size: dict = field(default_factory=dict)


def robust_figures(space, resolver, *, fuel: int, disturbance, indices: Sequence[int] | None = None,
                   limit: int = 5, on_finished=None) -> Figures:
    """Count the ``robustness`` figures chunk by chunk (``on_finished(k)`` after each)."""
    f = Figures()
    if isinstance(disturbance, MixedEquipage):
        sizes = np.asarray([len(e) for e in disturbance.sets])
        f.by_set = [[0, 0] for _ in disturbance.sets]
        f.by_size = {int(k): [0, 0, 0] for k in sorted(set(sizes))}
        for idx, out in equipage_chunks(space, resolver, fuel=fuel, disturbance=disturbance, indices=indices):
            los, fe = out == 1, out == 2
            for s in range(out.shape[1]):
                f.by_set[s][0] += int(los[:, s].sum())
                f.by_set[s][1] += int(fe[:, s].sum())
            for k in f.by_size:
                cols = sizes == k
                a, b = los[:, cols].any(axis=1), fe[:, cols].any(axis=1)
                f.by_size[k][0] += int(a.sum())
                f.by_size[k][1] += int(b.sum())
                f.by_size[k][2] += int((a | b).sum())
            _count(f, idx, los.any(axis=1), fe.any(axis=1), limit)
            if on_finished is not None:
                on_finished(len(idx))
        return f
    for idx, los, fe in lost_chunks(space, resolver, fuel=fuel, indices=indices):
        _count(f, idx, los[:, 0] != -1, fe[:, 0] != -1, limit)
        if on_finished is not None:
            on_finished(len(idx))
    return f


def _count(f: Figures, idx: np.ndarray, los: np.ndarray, fe: np.ndarray, limit: int) -> None:
    f.configurations += len(idx)
    f.loss_of_separation += int(los.sum())
    f.fuel_emergency += int(fe.sum())
    f.robust += int((~(los | fe)).sum())
    for kind, hit in ((LOSS_OF_SEPARATION, los), (FUEL_EMERGENCY, fe)):
        room = limit - len(f.first[kind])
        if room > 0:
            f.first[kind].extend(int(i) for i in idx[hit][:room])
