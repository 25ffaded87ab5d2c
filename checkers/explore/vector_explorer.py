"""The explorer's fast path: all scenarios stepped together over packed integer states.

Same semantics as :class:`checkers.explore.explorer.Explorer` (its reference, and a test pins
them together scenario by scenario), for a resolver that offers a vectorised decision
(``resolver.batch(lattice)``, e.g. :class:`resolvers.implicit_batch.ImplicitBatch`).

* A state is the canonical key of :class:`models.system.CanonicalSystem` packed into one
  integer: slot ``k`` (priority order) holds ``((p·6 + h)·V + dest) + 1`` (0 = empty) in
  a mixed-radix number.  When ``N`` slots do not fit in 63 bits the key is two exact
  52-bit halves held as one ``complex128`` (NumPy sorts complex numbers
  lexicographically, so ``unique``/``searchsorted`` work unchanged).
* Every step, the current keys of the scenarios still running are made unique, looked
  up in the visited set (one sorted array per level of discovery) and only the unseen
  ones are expanded — once, as one batch.  Outcomes are then read per scenario.
* Fuel is not in the state: landing times, the loss of separation and the cycle are
  recorded, and the fuel applied at the end.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from models.dynamics import LossOfSeparation, separation_losses
from models.geometry import min_sq_arrays
from models.lattice import NO_VERTEX, Lattice
from models.navigation import initial_table

from checkers.explore.explorer import Stats

__all__ = ["FastResult", "explore_arrays", "key_layout", "classify_arrays"]

#: States expanded per batch.
CHUNK = 1 << 15


@dataclass
class FastResult:
    """Per-scenario outcome arrays (aircraft order), fuel not yet applied.

    ``landed_at[c, k]`` (-1: not landed), ``los_t[c]`` (-1: none), ``los[c]`` the first
    :class:`LossOfSeparation` for scenarios that lost separation (else ``None``),
    ``cycle_start[c]`` (-1: no cycle) and ``end_t[c]``.  ``min_sq[c]``: the squared
    ``min_distance`` of the run (:mod:`models.geometry`) over its steps up to the fuel
    (``inf``: never two aircraft airborne together).
    """

    landed_at: np.ndarray
    los_t: np.ndarray
    los: list
    cycle_start: np.ndarray
    end_t: np.ndarray
    stats: Stats
    min_sq: np.ndarray | None = None


def key_layout(V: int, n: int) -> tuple[int, int] | None:
    """``(radix, slots in the low word)`` of the packed key, or ``None`` if it cannot fit."""
    radix = 6 * V * V + 1
    if n * math.log2(radix) < 63:
        return radix, n
    low = (n + 1) // 2
    if low * math.log2(radix) < 52:
        return radix, low
    return None


class _Packer:
    def __init__(self, V: int, n: int) -> None:
        layout = key_layout(V, n)
        if layout is None:
            raise ValueError(f"{n} aircraft on {V} vertices do not fit a packed key")
        self.V, self.n = V, n
        self.radix, self.low = layout
        self.complex = self.low < n
        self.powers = np.array([self.radix ** (k if k < self.low else k - self.low) for k in range(n)], dtype=np.int64)

    def pack(self, P: np.ndarray, H: np.ndarray, D: np.ndarray) -> np.ndarray:
        alive = P >= 0
        code = np.where(alive, (P.astype(np.int64) * 6 + H) * self.V + D + 1, 0) * self.powers
        lo = code[:, : self.low].sum(axis=1)
        if not self.complex:
            return lo
        hi = code[:, self.low :].sum(axis=1)
        return lo.astype(np.float64) + 1j * hi.astype(np.float64)


def _compact(rows: np.ndarray, keep: np.ndarray, fill: int) -> np.ndarray:
    """Each row's kept entries moved left in order, the rest set to ``fill``."""
    return _compact_many((rows,), keep, (fill,))[0]


def _compact_many(arrays, keep: np.ndarray, fills) -> list[np.ndarray]:
    """:func:`_compact` of several arrays that share one ``keep`` mask: one sort for all."""
    order = np.argsort(~keep, axis=1, kind="stable")
    dropped = ~np.take_along_axis(keep, order, axis=1)
    out = []
    for rows, fill in zip(arrays, fills):
        moved = np.take_along_axis(rows, order, axis=1)
        moved[dropped] = fill
        out.append(moved)
    return out


class _Visited:
    """The visited set: one sorted key array per level, values in growing flat arrays."""

    def __init__(self, n: int, complex_keys: bool) -> None:
        self.levels: list[tuple[np.ndarray, int]] = []  # (sorted keys, first global id)
        self.size = 0
        self.n = n
        self.flat: dict[str, np.ndarray] = {}

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Global ids of sorted unique ``keys`` (-1 where unseen)."""
        gid = np.full(keys.shape[0], -1, dtype=np.int64)
        for level, first in self.levels:
            pos = np.searchsorted(level, keys)
            pos[pos == level.shape[0]] = 0
            hit = (level[pos] == keys) & (gid < 0)
            gid[hit] = first + pos[hit]
        return gid

    def add(self, keys: np.ndarray, **values: np.ndarray) -> None:
        self.levels.append((keys, self.size))
        self.size += keys.shape[0]
        for name, arr in values.items():
            have = self.flat.get(name)
            self.flat[name] = arr if have is None else np.concatenate([have, arr])


def explore_arrays(
    lattice: Lattice,
    batch,
    origins: np.ndarray,
    dests: np.ndarray,
    slots: np.ndarray,
    *,
    on_finished: Callable[[int], None] | None = None,
    fuel: int | None = None,
    min_distance: float | None = None,
    margins: bool = True,
) -> FastResult:
    """Explore ``C`` scenarios given as ``(C, N)`` arrays (aircraft order).

    ``fuel`` bounds the steps that count towards ``min_sq`` (all of them when ``None``);
    ``min_distance`` adds the min-distance rule to the separation check
    (:func:`models.dynamics.separation_losses`).  ``margins=False`` skips the closest-approach
    pass (an :math:`O(N^2)` array per expanded state) when no min-distance rule needs it:
    ``min_sq`` is then all ``inf``.

    ``slots[c]`` lists scenario ``c``'s aircraft in priority order (``argsort`` of its
    priorities).  ``on_finished(k)`` is told after every step how many more scenarios
    have ended (for a progress bar).  Complexity: one batched expansion per distinct state, plus
    :math:`O(C·T)` array work for ``C`` scenarios of run length up to ``T``.
    """
    start = time.perf_counter()
    V = lattice.size
    C, N = origins.shape
    packer = _Packer(V, N)
    init = np.asarray(initial_table(lattice), dtype=np.int64)
    nbrs = np.asarray(lattice.neighbours + (NO_VERTEX,) * 6, dtype=np.int64)
    slotmap = slots.astype(np.int64)
    P = np.take_along_axis(origins.astype(np.int64), slotmap, axis=1)
    D = np.take_along_axis(dests.astype(np.int64), slotmap, axis=1)
    H = init[P * V + D]
    key = packer.pack(P, H, D)
    visited = _Visited(N, packer.complex)
    landed_at = np.full((C, N), -1, dtype=np.int64)
    los_t = np.full(C, -1, dtype=np.int64)
    cycle_start = np.full(C, -1, dtype=np.int64)
    end_t = np.zeros(C, dtype=np.int64)
    los_rows: dict[int, tuple] = {}
    history = [key.copy()]
    active = np.arange(C)
    stats = Stats()
    min_sq = np.full(C, np.inf)
    qr = np.asarray(lattice.coords + ((0, 0),), dtype=np.int64)  # the extra row: "no vertex" (-1)
    thr = None if min_distance is None else min_distance * min_distance
    t = 0
    rows = np.arange(N)
    while active.size:
        stats.generated += active.size
        k = key[active]
        uq, first, inv = np.unique(k, return_index=True, return_inverse=True)
        gid = visited.lookup(uq)
        new = np.flatnonzero(gid < 0)
        if new.size:
            src = active[first[new]]
            # Bounded batches keep the (S, N, N) intermediates of the decision in cache
            # and the peak memory flat whatever the number of configurations.
            parts = [_expand(batch, nbrs, packer, P[src[a : a + CHUNK]], H[src[a : a + CHUNK]], D[src[a : a + CHUNK]],
                             qr, thr, margins or thr is not None)
                     for a in range(0, src.size, CHUNK)]
            visited.add(uq[new], **{name: np.concatenate([q[name] for q in parts]) for name in parts[0]})
            gid[new] = visited.lookup(uq[new])
            stats.distinct += new.size
        g = gid[inv.ravel()]
        f = visited.flat
        t += 1
        if fuel is None or t <= fuel:
            min_sq[active] = np.minimum(min_sq[active], f["d2"][g])  # active: distinct scenarios
        lost = f["los"][g]
        if lost.any():
            idx = active[lost]
            los_t[idx] = t
            end_t[idx] = t
            for c in idx.tolist():
                los_rows[c] = (P[c].copy(), H[c].copy(), D[c].copy(), slotmap[c].copy())
        go = ~lost
        act = active[go]
        g = g[go]
        bits = f["landed"][g]
        landing = ((bits[:, None] >> rows[None, :]) & 1).astype(bool)
        sm = slotmap[act]
        cs, ks = np.nonzero(landing)
        landed_at[act[cs], sm[cs, ks]] = t
        slotmap[act] = _compact(sm, (sm >= 0) & ~landing, -1)
        P[act], H[act], D[act] = f["P"][g], f["H"][g], f["D"][g]
        key[act] = f["key"][g]
        done = P[act, 0] < 0
        cyc = np.full(act.size, -1, dtype=np.int64)
        kk = key[act]
        for s in range(len(history) - 1, -1, -1):
            cyc = np.where(history[s][act] == kk, s, cyc)
        cyc[done] = -1
        cycle_start[act] = cyc
        finished = done | (cyc >= 0)
        end_t[act[finished]] = t
        hist = history[-1].copy()
        hist[act] = kk
        history.append(hist)
        if on_finished is not None:
            on_finished(int(active.size - (~finished).sum()))
        active = act[~finished]
    los: list[LossOfSeparation | None] = [None] * C
    if los_rows:
        which = list(los_rows)
        rows_p, rows_h, rows_d, rows_sm = (np.array([los_rows[c][i] for c in which]) for i in range(4))
        moves = batch.moves(rows_p, rows_h, rows_d)  # one batch for every losing scenario
        for r, c in enumerate(which):
            los[c] = _first_loss(lattice, nbrs, N, rows_p[r], moves[r], rows_sm[r], int(los_t[c]), min_distance)
    stats.seconds = time.perf_counter() - start
    return FastResult(landed_at, los_t, los, cycle_start, end_t, stats, min_sq)


def classify_arrays(
    landed_at: np.ndarray, los_t: np.ndarray, cycle_start: np.ndarray, *, fuel: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`models.dynamics.classify` over arrays.

    ``landed_at`` is ``(C, N)`` with -1 for never landed; ``los_t`` and ``cycle_start``
    are ``(C,)`` with -1 for none.  Returns boolean ``(loss, safe, livelock)`` masks (the
    rest are late fuel emergencies) and the ``(C, N)`` ``flown`` array.
    """
    landed = landed_at >= 0
    loss = (los_t >= 0) & (los_t <= fuel)
    in_time = (landed & (landed_at <= fuel)).all(axis=1)
    safe = ~loss & (los_t < 0) & (cycle_start < 0) & in_time
    livelock = ~loss & ~safe & (cycle_start >= 0)
    flown = np.where(
        loss[:, None],
        np.where(landed, landed_at, los_t[:, None]),
        np.where(landed & (landed_at <= fuel), landed_at, fuel),
    )
    return loss, safe, livelock, flown


def separation_lost(P: np.ndarray, arrived: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """Per row, whether the step ``P → arrived`` loses separation (SPEC §3: two airborne slots
    at one vertex, or a swap), the vectorised :func:`models.dynamics.separation_losses`.
    A slot that stays (``arrived == P``, a delay of SPEC §10) is entered, and swaps with nobody."""
    n = P.shape[1]
    both = alive[:, :, None] & alive[:, None, :] & ~np.eye(n, dtype=bool)[None]
    vertex = arrived[:, :, None] == arrived[:, None, :]
    swap = (arrived[:, :, None] == P[:, None, :]) & (arrived[:, None, :] == P[:, :, None])
    return ((vertex | swap) & both).any(axis=(1, 2))



def _step_sq(qr: np.ndarray, P: np.ndarray, arrived: np.ndarray, both: np.ndarray) -> np.ndarray:
    """``(S, N, N)`` squared closest approach of every pair in the step (``inf`` off ``both``)."""
    q0, r0 = qr[P, 0], qr[P, 1]
    q1, r1 = qr[arrived, 0], qr[arrived, 1]
    dq = q0[:, :, None] - q0[:, None, :]
    dr = r0[:, :, None] - r0[:, None, :]
    mq, mr = q1 - q0, r1 - r0
    d2 = min_sq_arrays(dq, dr, mq[:, :, None] - mq[:, None, :], mr[:, :, None] - mr[:, None, :])
    return np.where(both, d2, np.inf)


def _expand(batch, nbrs, packer, P, H, D, qr, thr, closest: bool) -> dict[str, np.ndarray]:
    """Expand unseen states: successor rows and key, landed-slot bits, loss flag, and with
    ``closest`` the closest approach (else ``inf``)."""
    alive = P >= 0
    moves = batch.moves(P, H, D)
    arrived = np.where(alive, nbrs[np.where(alive, P, packer.V) * 6 + moves], -1)
    n = P.shape[1]
    lost = separation_lost(P, arrived, alive)
    d2 = np.full(P.shape[0], np.inf)
    if closest and n > 1:
        both = alive[:, :, None] & alive[:, None, :] & ~np.eye(n, dtype=bool)[None]
        pair_sq = _step_sq(qr, P, arrived, both)
        if thr is not None:
            lost |= (pair_sq < thr).any(axis=(1, 2))
        d2 = pair_sq.min(axis=(1, 2))
    landing = alive & (arrived == D)
    keep = alive & ~landing
    # int8 rows: the visited set holds every distinct state (V < 128 is checked upstream).
    P2, H2, D2 = (x.astype(np.int8) for x in _compact_many((arrived, moves, D), keep, (-1, 0, 0)))
    bits = (landing.astype(np.int64) << np.arange(n)[None, :]).sum(axis=1)
    return {"P": P2, "H": H2, "D": D2, "landed": bits.astype(np.int8), "los": lost, "key": packer.pack(P2, H2, D2),
            "d2": d2}


def _first_loss(lattice, nbrs, n, p, moves, sm, t, min_distance) -> LossOfSeparation:
    """The reported loss, in aircraft ids, via :func:`models.dynamics.separation_losses`."""
    before: list[int | None] = [None] * n
    after: list[int | None] = [None] * n
    for s in range(n):
        if p[s] >= 0:
            before[sm[s]] = int(p[s])
            after[sm[s]] = int(nbrs[p[s] * 6 + moves[s]])
    return separation_losses(tuple(before), tuple(after), t, coords=lattice.coords, min_distance=min_distance)[0]
