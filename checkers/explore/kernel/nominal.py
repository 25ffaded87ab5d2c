"""The nominal flight compiled: whole configurations flown in native code, undisturbed.

One call flies a block of configurations (given by canonical index, unranked here) and
writes one compact row per configuration; scratch space is allocated once per call, so no
Python object exists per configuration or per state.  Each step is the resolvers' compiled
round (:mod:`.decision`); the run mirrors :func:`models.dynamics.simulate` +
:func:`models.dynamics.classify` line by line; ``tests/test_kernel.py`` pins them together
configuration by configuration.

Outcome codes (``code`` array): 0 safe, 1 loss of separation, 2 livelock, 3 late,
4 overflow (the fuel-free continuation outran the history buffer: the caller re-runs
that configuration with the reference simulator).

May import: :mod:`.decision`, :mod:`._margins`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from checkers.explore.kernel._margins import pair_sq, step_closest
from checkers.explore.kernel.decision import HOLD, decide, decide_collaborative, ix, scratch, unrank

__all__ = ["SAFE", "LOSS", "LIVELOCK", "LATE", "OVERFLOW", "LOS_FIELDS", "NO_LOST", "unrank_block", "fly_rows", "tally_block"]

SAFE, LOSS, LIVELOCK, LATE, OVERFLOW = 0, 1, 2, 3, 4
#: ``los`` row layout: t, i, j, kind (0 vertex, 1 edge, 2 distance), a, b, c, d (vertex: a; edge:
#: i's and j's start; distance: the segments a → b of i and c → d of j)
LOS_FIELDS = 8
#: ``fly_rows``' ``lost_t``/``lost_i`` when no round is lost (an empty array, not ``None``: one
#: native signature for every caller).
NO_LOST = np.empty(0, np.int64)


@njit(cache=True, nogil=True, inline="always")
def _key(n, pos, head, air, per_word, bits, hist, t):
    """Pack the collective state (airborne set, positions, headings) into ``hist[t]``.

    Aircraft ``k`` takes bits ``bits·(k mod per_word)`` of word ``k // per_word``; the
    slots are counted along, not divided out, since this runs every step of every run.
    """
    w = 0
    shift = 0
    acc = np.int64(0)
    for k in range(n):
        c = pos[k] * 6 + head[k] + 1 if air[k] else 0
        acc |= np.int64(c) << np.int64(shift)
        shift += bits
        if shift == bits * per_word:
            hist[t, w] = acc
            w += 1
            shift = 0
            acc = np.int64(0)
    if shift:
        hist[t, w] = acc


@njit(cache=True, nogil=True)
def unrank_block(indices, n, ways, gstart, glen, plans):
    """``plans[c]``: the plan ids of configuration ``indices[c]``, unranked in native code."""
    plan = np.empty(n, np.int64)
    for c in range(indices.shape[0]):
        unrank(indices[c], n, ways, gstart, glen, plan)
        for k in range(n):
            plans[c, k] = plan[k]


@njit(cache=True, nogil=True, _nrt=False)
def _fly_rows_core(
    plans, plan_o, plan_d, n, prio, fuel, V, nbrs, nav, init, gw, turn, rech, fb,
    per_word, bits, words, max_steps, mode, copt, ccnt, look, code, flown, los,
    margins, thr, cq, cr, mind,
    pos, head, dest, air, nom, tgt, give, m1t, mv, arr, landed_at, hist, owner, thead, tnext, order, base, claimed,
    rank, next_r, by_rank, nom2, tgt2, emask, lost_t, lost_i, mvi, fixed,
):
    """:func:`fly_rows` with its scratch arrays given: the hot loop, with no reference counting.

    Compiled without numba's runtime (``_nrt=False``: it allocates nothing).  With it, each
    step's inlined ``decide`` took and released a reference to every array it was given:
    atomic increments that were 16 % of the time on one thread (measured with perf at
    N = 10), and, with two threads flying the same tables, a cache line bounced between
    the cores at every step.
    """
    for k in range(n):
        by_rank[prio[k]] = k
    for c in range(plans.shape[0]):
        for k in range(n):
            p = plans[c, k]
            o = plan_o[p]
            d = plan_d[p]
            pos[k] = o
            dest[k] = d
            head[k] = init[o * V + d]
            air[k] = 1
            landed_at[k] = -1
        nair = n
        _key(n, pos, head, air, per_word, bits, hist, 0)
        epoch = 0
        t = 0
        los_t = -1
        cycle = -1
        overflow = False
        los[c, 0] = -1
        closest = np.inf
        while True:
            for k in range(n):
                if air[k]:
                    owner[ix(pos[k])] = k
            if mode == 0:
                decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t, mv,
                        owner, thead, tnext, look, nom2, tgt2)
            elif mode == 3:  # a mixed fleet (SPEC §13, resolvers.mixed.mixed_decision)
                lost = -1
                if lost_t.shape[0] > 0 and t == lost_t[c]:
                    lost = lost_i[c]  # its round is lost: unequipped for this step
                plain = False
                equipped = False
                for k in range(n):
                    fixed[k] = 1
                    if air[k]:
                        if (emask >> k) & 1 and k != lost:
                            fixed[k] = 0
                            equipped = True
                        else:
                            plain = True
                if plain:
                    decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t,
                            mv, owner, thead, tnext, look, nom2, tgt2)
                    for k in range(n):
                        mvi[k] = mv[k]
                if equipped:
                    decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, True,
                                          order, base, claimed, rank, next_r, mv, fixed)
                    for k in range(n):
                        if air[k] and fixed[k]:
                            mv[k] = mvi[k]
            else:
                decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, mode == 1,
                                      order, base, claimed, rank, next_r, mv)
            hit = False
            for k in range(n):
                if air[k]:
                    u = pos[k] if mv[k] == HOLD else nbrs[ix(pos[k] * 6 + mv[k])]
                    arr[k] = u
                    if thead[ix(u)] != -1:
                        hit = True
                    thead[ix(u)] = k
            if not hit:
                for k in range(n):
                    if air[k]:
                        j = owner[ix(arr[k])]
                        if j != -1 and j != k and arr[ix(j)] == pos[k]:
                            hit = True
                            break
            for k in range(n):
                if air[k]:
                    owner[ix(pos[k])] = -1
                    thead[ix(arr[k])] = -1
            t += 1
            if margins or thr > 0:
                step_sq, below = step_closest(n, air, pos, arr, cq, cr, thr, max(closest, thr) if margins else thr)
                if t <= fuel and step_sq < closest:
                    closest = step_sq
                hit = hit or below
            # Separation (SPEC §3): the first pair in (i, j) order; one kind per pair.
            # Searched pair by pair only in the step that has one (it ends the run).
            for i in range(n):
                if not hit:
                    break
                if not air[i]:
                    continue
                for j in range(i + 1, n):
                    if not air[j]:
                        continue
                    if arr[i] == arr[j]:
                        los_t = t
                        los[c, 0] = t
                        los[c, 1] = i
                        los[c, 2] = j
                        los[c, 3] = 0
                        los[c, 4] = arr[i]
                        los[c, 5] = -1
                        break
                    if arr[i] == pos[j] and arr[j] == pos[i]:
                        los_t = t
                        los[c, 0] = t
                        los[c, 1] = i
                        los[c, 2] = j
                        los[c, 3] = 1
                        los[c, 4] = pos[i]
                        los[c, 5] = pos[j]
                        break
                    if thr > 0 and pair_sq(pos[i], arr[i], pos[j], arr[j], cq, cr) < thr:
                        los_t = t
                        los[c, 0] = t
                        los[c, 1] = i
                        los[c, 2] = j
                        los[c, 3] = 2
                        los[c, 4] = pos[i]
                        los[c, 5] = arr[i]
                        los[c, 6] = pos[j]
                        los[c, 7] = arr[j]
                        break
                if los_t >= 0:
                    break
            if los_t >= 0:
                break
            landed = False
            for k in range(n):
                if air[k]:
                    if arr[k] == dest[k]:
                        air[k] = 0
                        landed_at[k] = t
                        nair -= 1
                        landed = True
                    else:
                        pos[k] = arr[k]
                        if mv[k] != HOLD:  # a hold keeps the heading (SPEC §11)
                            head[k] = mv[k]
            if nair == 0:
                break
            if landed:
                epoch = t  # states before a landing have another airborne set
            if t > max_steps:
                overflow = True
                break
            _key(n, pos, head, air, per_word, bits, hist, t)
            lo = epoch
            if lost_t.shape[0] > 0 and lost_t[c] + 1 > lo:
                lo = lost_t[c] + 1  # before the lost round the run is another one: no repetition across it
            for s in range(lo, t):
                same = True
                for w in range(words):
                    if hist[s, w] != hist[t, w]:
                        same = False
                        break
                if same:
                    cycle = s
                    break
            if cycle >= 0:
                break
        mind[c] = closest
        # classify (models.dynamics.classify)
        if overflow:
            code[c] = OVERFLOW
            for k in range(n):
                flown[c, k] = 0
            continue
        if los_t >= 0 and los_t <= fuel:
            code[c] = LOSS
            for k in range(n):
                flown[c, k] = landed_at[k] if landed_at[k] >= 0 else los_t
            continue
        in_time = los_t < 0 and cycle < 0
        for k in range(n):
            x = landed_at[k]
            if x >= 0 and x <= fuel:
                flown[c, k] = x
            else:
                flown[c, k] = fuel
                in_time = False
        if in_time:
            code[c] = SAFE
        elif cycle >= 0:
            code[c] = LIVELOCK
        else:
            code[c] = LATE


@njit(cache=True, nogil=True)
def fly_rows(
    plans, plan_o, plan_d, n, prio, fuel, V, nbrs, nav, init, gw, turn, rech, fb,
    per_word, bits, words, max_steps, mode, copt, ccnt, look, code, flown, los,
    margins, thr, cq, cr, mind, emask, lost_t, lost_i,
):
    """Fly every configuration ``plans[c]`` (plan ids into ``plan_o`` / ``plan_d``).

    ``mode``: 0 the implicit rules (``gw``, ``turn``, ``rech``, ``fb``; ``look``: lookahead
    2), 1 the collaborative round with backtracking, 2 without (``copt``, ``ccnt``), 3 a
    mixed fleet (SPEC §13): aircraft ``k`` is equipped when bit ``k`` of ``emask`` is set;
    with ``lost_t``/``lost_i`` not empty, row ``c``'s aircraft ``lost_i[c]`` loses its round in
    the step ``lost_t[c] → lost_t[c]+1`` (-1: none), and no state before it counts for a
    repetition; :data:`NO_LOST` for none.  Every argument always has the same type (no
    optional ``None``, no defaults): each other type would be another native compile of the
    whole flight, 10 s or more on a first run.
    ``code[c]``: outcome code; ``flown[c, k]``: SPEC §8's flown; ``los[c]``: the first loss
    of separation (t = -1 if none; also kept for a loss after the fuel, which is late, as
    the simulator's run keeps it).  Margins (:mod:`._margins`): with ``margins``,
    ``mind[c]`` is the run's squared min_distance over the steps within the fuel (``inf``:
    none); ``thr > 0`` is the min-distance rule ``D²`` (a pair closer than ``D`` is a
    ``distance`` loss); ``cq``/``cr`` the vertices' axial coordinates.  Complexity: per configuration
    :math:`O(T·N)` for ``T`` steps, plus :math:`O(T^2·W)` for the repetition check within
    a landing epoch (``W`` packed words of state).
    """
    pos, head, air, arr, _, nom, tgt, give, m1t, mv, owner, thead, tnext, order, base, claimed, rank, next_r, \
        nom2, tgt2 = scratch(n, V)
    dest = np.empty(n, np.int64)
    landed_at = np.empty(n, np.int64)
    hist = np.zeros((max_steps + 1, words), np.int64)
    by_rank = np.empty(n, np.int64)
    mvi = np.empty(n, np.int64)
    fixed = np.zeros(n, np.uint8)
    _fly_rows_core(plans, plan_o, plan_d, n, prio, fuel, V, nbrs, nav, init, gw, turn, rech, fb, per_word, bits, words,
                   max_steps, mode, copt, ccnt, look, code, flown, los, margins, thr, cq, cr, mind,
                   pos, head, dest, air, nom, tgt, give, m1t, mv, arr, landed_at, hist, owner, thead, tnext, order,
                   base, claimed, rank, next_r, by_rank, nom2, tgt2, emask, lost_t, lost_i, mvi, fixed)


@njit(cache=True, nogil=True)
def tally_block(code, flown, plans, plan_len, counts, flown_by_dist):
    """Add a block's outcomes to ``counts[code]`` and flown per plan length (kept runs only)."""
    n = flown.shape[1]
    for c in range(code.shape[0]):
        k = code[c]
        counts[k] += 1
        if k == LOSS or k == OVERFLOW:
            continue
        for a in range(n):
            flown_by_dist[plan_len[plans[c, a]]] += flown[c, a]
