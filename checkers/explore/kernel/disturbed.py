"""The disturbed flight compiled (SPEC §10): delays and non-compliant aircraft, in native code.

The decisions are the resolvers' compiled round (:mod:`.decision`: the same tables, the
same code as the nominal flight); what changes is what the aircraft *fly*.  The run
follows :func:`models.disturbance.fly` line by line: fuel counts steps (the run ends at
``t = F``), a delayed aircraft stays on its vertex with its heading, a non-compliant one
flies its nominal move; no livelock/late split.

**Canonical witnesses without re-flying prefixes.**  A schedule is a sorted list of
delays ``(t, i)``; the schedules of at most ``K`` delays form a tree (a schedule's
children add one delay after its last).  :func:`witness_rows` walks that tree depth
first with children in ascending ``(t, i)``, so the schedules of one size are visited in
the canonical (lexicographic) order of SPEC §10.  Level ``d`` of the walk keeps the
states of the run under the current ``d``-delay schedule from the time of its last
delay on; a child ``(t, i)`` copies its parent's state at ``t`` and flies only the steps
from ``t``: the run before a delay is never flown again.  A subtree is entered only
while a shorter witness than the best known could still be found in it.

Memory: ``(K+1)·(F+1)·N`` states per thread, whatever the number of configurations.

Outcome codes: 0 safe, 1 loss of separation, 2 fuel emergency.

May import: :mod:`.decision`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from checkers.explore.kernel.decision import HOLD, decide, decide_collaborative, ix, scratch

__all__ = ["R_SAFE", "R_LOSS", "R_FUEL", "witness_rows", "noncompliant_rows"]

R_SAFE, R_LOSS, R_FUEL = 0, 1, 2


# Callers pass np.int64(0), not 0: numba types a literal argument as its own type
# (Literal[int](0)) and compiles the function once per distinct literal, each copy of this
# flight seconds of a first run's compile.  One signature per function is the invariant.
@njit(cache=True, nogil=True, _nrt=False)  # no reference counting per step: see nominal._fly_rows_core
def _fly_level(P, H, lv, t0, mask, nc, fuel, n, dest, prio, by_rank, V, nbrs, nav, gw, turn, rech, fb, mode,
               copt, ccnt, look, S):
    """Fly level ``lv`` from its state at ``t0`` to the end of the run; (outcome, end time).

    ``mask[k]``: aircraft ``k`` is delayed in the first step (``t0 → t0+1``) only.
    ``nc``: the non-compliant aircraft (flies ``nav``), or -1.  States at ``t0+1 ..`` are
    written into ``P[lv]`` / ``H[lv]`` (position -1: landed).  Mirrors
    :func:`models.disturbance.fly`.  ``S``: the scratch arrays of :func:`~.decision.scratch`.
    Complexity :math:`O(T·N^2)` for ``T`` steps flown.
    """
    pos, head, air, arr, late, nom, tgt, give, m1t, mv, owner, thead, tnext, order, base, claimed, rank, next_r, \
        nom2, tgt2 = S
    nair = 0
    for k in range(n):
        pos[k] = P[lv, t0, k]
        head[k] = H[lv, t0, k]
        if pos[k] >= 0:
            air[k] = 1
            nair += 1
        else:
            air[k] = 0
    t = t0
    while t < fuel and nair > 0:
        # The same dispatch as nominal.fly_rows', inlined here too: numba cannot inline a shared
        # helper that itself inlines decide, and a call per step would slow both hot loops.
        for k in range(n):
            if air[k]:
                owner[ix(pos[k])] = k
        if mode == 0:
            decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t, mv,
                    owner, thead, tnext, look, nom2, tgt2)
        else:
            decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, mode == 1,
                                  order, base, claimed, rank, next_r, mv)
        for k in range(n):
            if air[k]:
                owner[ix(pos[k])] = -1
        if nc >= 0 and air[nc]:  # flies its nominal move; the others decided as if it complied
            mv[nc] = nav[ix((pos[nc] * 6 + head[nc]) * V + dest[nc])]
        for k in range(n):
            if air[k]:
                late[k] = 1 if (t == t0 and mask[k]) else 0
                arr[k] = pos[k] if late[k] or mv[k] == HOLD else nbrs[ix(pos[k] * 6 + mv[k])]
        t += 1
        # Separation (SPEC §3): the same vertex, or a swap; a delayed aircraft swaps with nobody
        # since its arrival is its position.
        for i in range(n):
            if not air[i]:
                continue
            for j in range(i + 1, n):
                if air[j] and (arr[i] == arr[j] or (arr[i] == pos[j] and arr[j] == pos[i])):
                    return R_LOSS, t
        for k in range(n):
            if air[k]:
                if arr[k] == dest[k]:
                    air[k] = 0
                    nair -= 1
                    pos[k] = -1
                else:
                    if not late[k] and mv[k] != HOLD:  # delayed or holding: the heading is kept
                        head[k] = mv[k]
                    pos[k] = arr[k]
            P[lv, t, k] = pos[k] if air[k] else -1
            H[lv, t, k] = head[k]
    return (R_SAFE if nair == 0 else R_FUEL), t


@njit(cache=True, nogil=True)
def _by_rank(prio, n):
    """``by_rank[r]``: the aircraft of rank ``r``."""
    by_rank = np.empty(n, np.int64)
    for k in range(n):
        by_rank[prio[k]] = k
    return by_rank


@njit(cache=True, nogil=True)
def _next_delay(P, par, t, i, end, n):
    """The smallest ``(t', i') > (t, i)`` with ``t' < end`` and ``i'`` airborne at ``t'`` in ``P[par]``."""
    i += 1
    while t < end:
        while i < n:
            if P[par, t, i] >= 0:
                return t, i
            i += 1
        t += 1
        i = 0
    return -1, -1


@njit(cache=True, nogil=True, inline="always")
def _root(plans, c, plan_o, plan_d, init, V, n, P, H, dest):
    """Level 0 at t = 0 of configuration ``plans[c]``: every aircraft at its origin with its
    initial heading (``P[0, 0]``, ``H[0, 0]``), and its destination in ``dest``."""
    for k in range(n):
        p = plans[c, k]
        o = plan_o[p]
        dest[k] = plan_d[p]
        P[0, 0, k] = o
        H[0, 0, k] = init[o * V + plan_d[p]]


@njit(cache=True, nogil=True)
def witness_rows(plans, plan_o, plan_d, n, prio, fuel, V, nbrs, nav, init, gw, turn, rech, fb, mode, copt, ccnt,
                 look, budget, code0, lsize, lw, fsize, fw, work):
    """The canonical witnesses of every configuration ``plans[c]`` over schedules of at most ``budget`` delays.

    ``code0[c]``: the undisturbed outcome (SPEC §10, fuel counts steps).  ``lsize[c]``: the
    number of delays of the LoS witness (-1: none, 0: ``[]``), ``lw[c, d] = (t, i)`` its
    delays in order; ``fsize`` / ``fw`` the fuel-emergency witness, found independently.
    ``work[c]``: (one-delay schedules of the configuration, schedules flown by the walk).
    Complexity: per configuration :math:`O(\\sum_s (T·N)^s)` schedules of size ``s ≤ K``,
    each flown only from its last delay; memory :math:`O(K·F·N)`.
    """
    K = budget
    P = np.full((K + 1, fuel + 1, n), -1, np.int64)
    H = np.zeros((K + 1, fuel + 1, n), np.int64)
    M = np.zeros((K + 1, n), np.uint8)
    ends = np.zeros(K + 1, np.int64)
    cur_t = np.zeros(K + 1, np.int64)
    cur_i = np.zeros(K + 1, np.int64)
    dest = np.empty(n, np.int64)
    S = scratch(n, V)
    by_rank = _by_rank(prio, n)
    for c in range(plans.shape[0]):
        _root(plans, c, plan_o, plan_d, init, V, n, P, H, dest)
        M[0, :] = 0
        code, e = _fly_level(P, H, np.int64(0), np.int64(0), M[0], np.int64(-1), fuel, n, dest, prio, by_rank, V,
                             nbrs, nav, gw, turn, rech, fb, mode, copt, ccnt, look, S)
        code0[c] = code
        ends[0] = e
        ones = 0
        for tt in range(e):
            for k in range(n):
                if P[0, tt, k] >= 0:
                    ones += 1
        work[c, 0] = ones
        flown = 0
        best_l = 0 if code == R_LOSS else K + 1
        best_f = 0 if code == R_FUEL else K + 1
        depth = 1
        cur_t[1], cur_i[1] = _next_delay(P, np.int64(0), np.int64(0), np.int64(-1), e, n)
        while depth >= 1:
            if cur_t[depth] < 0 or not (depth < best_l or depth < best_f):
                depth -= 1  # no more schedules of this size under the parent, or none needed
                if depth == 0:
                    break
                cur_t[depth], cur_i[depth] = _next_delay(P, depth - 1, cur_t[depth], cur_i[depth], ends[depth - 1], n)
                continue
            t = cur_t[depth]
            i = cur_i[depth]
            par = depth - 1
            same = depth >= 2 and t == cur_t[par]  # another delay in the same step
            for k in range(n):
                M[depth, k] = M[par, k] if same else 0
                P[depth, t, k] = P[par, t, k]
                H[depth, t, k] = H[par, t, k]
            M[depth, i] = 1
            # np.int64(depth): type inference first sees depth as the literal 1 and would compile
            # a copy of _fly_level for it before depth widens to int64
            code, e = _fly_level(P, H, np.int64(depth), t, M[depth], np.int64(-1), fuel, n, dest, prio, by_rank, V,
                                 nbrs, nav, gw, turn, rech, fb, mode, copt, ccnt, look, S)
            ends[depth] = e
            flown += 1
            if code == R_LOSS and depth < best_l:
                best_l = depth
                for d in range(1, depth + 1):
                    lw[c, d - 1, 0] = cur_t[d]
                    lw[c, d - 1, 1] = cur_i[d]
            elif code == R_FUEL and depth < best_f:
                best_f = depth
                for d in range(1, depth + 1):
                    fw[c, d - 1, 0] = cur_t[d]
                    fw[c, d - 1, 1] = cur_i[d]
            if depth < K and (depth + 1 < best_l or depth + 1 < best_f):
                depth += 1  # the schedules extending this one, in ascending order
                cur_t[depth], cur_i[depth] = _next_delay(P, depth - 1, t, i, e, n)
            else:
                cur_t[depth], cur_i[depth] = _next_delay(P, par, t, i, ends[par], n)
        work[c, 1] = flown
        lsize[c] = best_l if best_l <= K else -1
        fsize[c] = best_f if best_f <= K else -1


@njit(cache=True, nogil=True)
def noncompliant_rows(plans, plan_o, plan_d, n, prio, fuel, V, nbrs, nav, init, gw, turn, rech, fb, mode, copt,
                      ccnt, look, first, last, out):
    """``out[c, i]``: the outcome of configuration ``plans[c]`` with aircraft ``i`` non-compliant.

    For ``first <= i < last``; other columns are left as they are.  Complexity
    :math:`O((last-first)·T·N^2)` per configuration.
    """
    P = np.full((1, fuel + 1, n), -1, np.int64)
    H = np.zeros((1, fuel + 1, n), np.int64)
    mask = np.zeros(n, np.uint8)
    dest = np.empty(n, np.int64)
    S = scratch(n, V)
    by_rank = _by_rank(prio, n)
    for c in range(plans.shape[0]):
        for nc in range(first, last):
            _root(plans, c, plan_o, plan_d, init, V, n, P, H, dest)
            code, _ = _fly_level(P, H, np.int64(0), np.int64(0), mask, nc, fuel, n, dest, prio, by_rank, V, nbrs,
                                 nav, gw, turn, rech, fb, mode, copt, ccnt, look, S)
            out[c, nc] = code
