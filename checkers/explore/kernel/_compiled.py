"""The numba-compiled implicit kernel: whole configurations flown in native code.

Nothing here knows an angle, a lattice or a rule: every decision reads the tables built
by :mod:`checkers.explore.kernel.tables` from :class:`~resolvers.rules.RightOfWay` and
:mod:`models.navigation`.  One call flies a block of configurations (given by canonical
index, unranked here) and writes one compact row per configuration; scratch space is
allocated once per call, so no Python object exists per configuration or per state.

The step mirrors :func:`resolvers.implicit.implicit_decision` (``lookahead`` 1 and 2) and the
run mirrors :func:`models.dynamics.simulate` + :func:`models.dynamics.classify` line by
line; ``tests/test_kernel.py`` pins them together configuration by configuration.

Outcome codes (``code`` array): 0 safe, 1 loss of separation, 2 livelock, 3 late,
4 overflow (the fuel-free continuation outran the history buffer: the caller re-runs
that configuration with the reference simulator).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from checkers.explore.kernel._margins import pair_sq, step_closest

SAFE, LOSS, LIVELOCK, LATE, OVERFLOW = 0, 1, 2, 3, 4
#: The hold move (:data:`models.state.HOLD`, SPEC §11): the aircraft stays on its vertex and
#: keeps its heading.  As a ``turn`` of the tables, m1 is a hold; as ``fb == [HOLD]``, an
#: aircraft with no free re-choice holds (neither keeping m1 nor taking a fallback).
HOLD = 6
#: ``los`` row layout: t, i, j, kind (0 vertex, 1 edge, 2 distance), a, b, c, d (vertex: a; edge:
#: i's and j's start; distance: the segments a → b of i and c → d of j)
LOS_FIELDS = 8


@njit(cache=True, nogil=True, inline="always")
def _ix(x):
    """``x`` (an index known to be ``>= 0``: a vertex, a direction, an aircraft) as unsigned.

    numba handles a negative signed index as counted from the end: two instructions and a
    reload of the array's length at every access, and registers the hot loop runs short of.
    An unsigned index skips that; the lookup tables of the decision (``nav``, ``nbrs``, ``gw``)
    and the occupancy lists are read this way: 12 % of the kernel's time at N = 10.
    """
    return np.uint64(x)


@njit(cache=True, nogil=True)
def _unrank(index, n, ways, gstart, glen, plan):
    """Plan indices of configuration ``index`` (:meth:`ConfigurationSpace.unrank`)."""
    rest = index
    g = 0
    for k in range(n, 0, -1):
        while True:
            block = ways[k - 1, g + 1]
            size = glen[g]
            if rest < block * size:
                plan[n - k] = gstart[g] + rest // block
                rest = rest % block
                g += 1
                break
            rest -= block * size
            g += 1


@njit(cache=True, nogil=True, inline="always")
def _decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t, mv,
            owner, thead, tnext, look, nom2, tgt2):
    """Everybody's move (SPEC §5) into ``mv``: implicit_decision, compiled.

    ``owner[v]`` must hold the airborne aircraft at ``v`` (else -1); ``thead`` is all -1
    and is left so.  Conflicts are found in :math:`O(N)` through the occupancy tables: i
    gives way iff some aircraft whose nominal move conflicts with i's makes the table say
    so, which is what the pairwise loop of the Python resolver computes.  With ``look``
    (rules with ``lookahead = 2``) the pairs whose nominal moves are free but whose second
    nominal moves conflict also give way now (``_second_step_conflicts``), pairwise:
    :math:`O(N^2)`; ``nom2`` / ``tgt2`` are scratch.
    """
    any_give = False
    for k in range(n):
        give[k] = 0
        if air[k]:
            a = nav[_ix((pos[k] * 6 + head[k]) * V + dest[k])]
            nom[k] = a
            u = nbrs[_ix(pos[k] * 6 + a)]
            tgt[k] = u
            mv[k] = a
            if u != -1:
                tnext[_ix(k)] = thead[_ix(u)]
                thead[_ix(u)] = k
    for i in range(n):
        if not air[i]:
            continue
        ti = tgt[i]
        if ti == -1:
            continue
        j = thead[_ix(ti)]
        while j != -1:  # vertex conflicts: everyone else heading for ti
            if j != i and gw[_ix(nom[i]), _ix(nom[_ix(j)]), _ix(head[i])]:
                give[i] = 1
                any_give = True
                break
            j = tnext[_ix(j)]
        if not give[i]:
            j = owner[_ix(ti)]  # swap: the aircraft at ti heading for i's position
            if j != -1 and tgt[_ix(j)] == pos[i] and gw[_ix(nom[i]), _ix(nom[_ix(j)]), _ix(head[i])]:
                give[i] = 1
                any_give = True
    for k in range(n):
        if air[k] and tgt[k] != -1:
            thead[_ix(tgt[k])] = -1
    if look:
        # Second nominal moves: from the target, heading the nominal move; none for an
        # aircraft whose target is its destination (it lands).  The table is read at the
        # second moves' angle, ownship's heading by then being its nominal move.
        for k in range(n):
            tgt2[k] = -1
            if air[k] and tgt[k] != -1 and tgt[k] != dest[k]:
                b = nav[_ix((tgt[k] * 6 + nom[k]) * V + dest[k])]
                nom2[k] = b
                tgt2[k] = nbrs[_ix(tgt[k] * 6 + b)]
        for i in range(n):
            if tgt2[i] == -1:
                continue
            for j in range(i + 1, n):
                if tgt2[j] == -1:
                    continue
                if tgt[i] == tgt[j] or (tgt[i] == pos[j] and tgt[j] == pos[i]):
                    continue  # already a conflict of the coming moves
                if tgt2[i] == tgt2[j] or (tgt2[i] == tgt[j] and tgt2[j] == tgt[i]):
                    if gw[_ix(nom2[i]), _ix(nom2[j]), _ix(nom[i])]:
                        give[i] = 1
                        any_give = True
                    if gw[_ix(nom2[j]), _ix(nom2[i]), _ix(nom[j])]:
                        give[j] = 1
                        any_give = True
    if not any_give:
        return
    # First-order moves m1 (only their targets matter to the judges).
    for k in range(n):
        if air[k]:
            if give[k]:
                m1t[k] = pos[k] if turn == HOLD else nbrs[_ix(pos[k] * 6 + (nom[k] + turn) % 6)]
            else:
                m1t[k] = tgt[k]
        else:
            m1t[k] = -1
    for i in range(n):  # sorted(give): index order
        if not give[i]:
            continue
        a = nom[i]
        mv[i] = HOLD if turn == HOLD else (a + turn) % 6
        pi = pos[i]
        u = m1t[i]
        if u != -1:
            ok = True
            for j in range(n):
                if j == i or not air[j]:
                    continue
                if give[j] and prio[j] >= prio[i]:
                    continue  # a lower-priority give-way aircraft does not bind i
                w = m1t[j]
                if w != -1 and (u == w or (u == pos[j] and w == pi)):
                    ok = False
                    break
            if ok:
                continue
        found = False
        for s in rech:
            d = (a + s) % 6
            u2 = nbrs[_ix(pi * 6 + d)]
            if u2 == -1:
                continue
            free = True
            for j in range(n):
                if j == i or not air[j]:
                    continue
                w = m1t[j]
                if w != -1 and (u2 == w or (u2 == pos[j] and w == pi)):
                    free = False
                    break
            if free:
                mv[i] = d
                found = True
                break
        if not found and fb[0] == HOLD:
            mv[i] = HOLD
        elif not found and m1t[i] == -1:
            for s in fb:
                d = (a + s) % 6
                if nbrs[_ix(pi * 6 + d)] != -1:
                    mv[i] = d
                    break


@njit(cache=True, nogil=True, inline="always")
def _collides(pk, u, above, m, pos, claimed):
    """``pk → u`` against the standing claims of ``above[:m]`` (pair_conflict)."""
    for x in range(m):
        j = above[x]
        w = claimed[j]
        if w != -1 and (u == w or (u == pos[j] and w == pk)):
            return True
    return False


@njit(cache=True, nogil=True, inline="always")
def _decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, backtracking,
                          order, base, claimed, rank, next_r, mv, fixed=None):
    """One negotiation round (SPEC §6) into ``mv``: collaborative_decision, compiled.

    ``copt[(p*6+a)*V+dest, r]`` is the direction of the r-th ranked option
    (:func:`resolvers.collaborative.ranked_options`), ``ccnt`` their number.  With
    ``backtracking`` the depth-first claims in priority order (the lexicographically
    first conflict-free ranks), falling back to serial allocation when none exists.
    ``fixed[k]`` (SPEC §13, ``collaborative_decision(fixed=)``): aircraft ``k`` takes part
    with its nominal move only; ``None`` (numba prunes the test) for the plain round.
    """
    m = 0
    for r in range(n):  # airborne aircraft in priority order
        k = by_rank[r]
        if air[k]:
            order[m] = k
            m += 1
            a = nav[(pos[k] * 6 + head[k]) * V + dest[k]]
            base[k] = (pos[k] * 6 + a) * V + dest[k]
        claimed[k] = -1
    ok = False
    if backtracking:
        level = 0
        next_r[0] = 0
        while 0 <= level < m:
            k = order[level]
            found = False
            r = next_r[level]
            cnt = ccnt[base[k]]
            if fixed is not None and fixed[k]:
                cnt = 1  # the nominal move is ranked first
            while r < cnt:
                u = nbrs[pos[k] * 6 + copt[base[k], r]]
                if not _collides(pos[k], u, order, level, pos, claimed):
                    claimed[k] = u
                    rank[k] = r
                    next_r[level] = r + 1
                    found = True
                    break
                r += 1
            if found:
                level += 1
                if level < m:
                    next_r[level] = 0
            else:
                claimed[k] = -1  # concede: the aircraft above moves to its next option
                level -= 1
        ok = level == m
    if not ok:  # serial allocation; an aircraft with no free option keeps its first
        for x in range(m):
            claimed[order[x]] = -1
        for x in range(m):
            k = order[x]
            rank[k] = 0
            cnt = ccnt[base[k]]
            if fixed is not None and fixed[k]:
                cnt = 1
            for r in range(cnt):
                u = nbrs[pos[k] * 6 + copt[base[k], r]]
                if not _collides(pos[k], u, order, x, pos, claimed):
                    rank[k] = r
                    break
            claimed[k] = nbrs[pos[k] * 6 + copt[base[k], rank[k]]]
    for x in range(m):
        k = order[x]
        mv[k] = copt[base[k], rank[k]]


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
        _unrank(indices[c], n, ways, gstart, glen, plan)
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
    step's inlined ``_decide`` took and released a reference to every array it was given:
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
                    owner[_ix(pos[k])] = k
            if mode == 0:
                _decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t, mv,
                        owner, thead, tnext, look, nom2, tgt2)
            elif mode == 3:  # a mixed fleet (SPEC §13, resolvers.mixed.mixed_decision)
                lost = -1
                if lost_t is not None and t == lost_t[c]:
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
                    _decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t,
                            mv, owner, thead, tnext, look, nom2, tgt2)
                    for k in range(n):
                        mvi[k] = mv[k]
                if equipped:
                    _decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, True,
                                          order, base, claimed, rank, next_r, mv, fixed)
                    for k in range(n):
                        if air[k] and fixed[k]:
                            mv[k] = mvi[k]
            else:
                _decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, mode == 1,
                                      order, base, claimed, rank, next_r, mv)
            hit = False
            for k in range(n):
                if air[k]:
                    u = pos[k] if mv[k] == HOLD else nbrs[_ix(pos[k] * 6 + mv[k])]
                    arr[k] = u
                    if thead[_ix(u)] != -1:
                        hit = True
                    thead[_ix(u)] = k
            if not hit:
                for k in range(n):
                    if air[k]:
                        j = owner[_ix(arr[k])]
                        if j != -1 and j != k and arr[_ix(j)] == pos[k]:
                            hit = True
                            break
            for k in range(n):
                if air[k]:
                    owner[_ix(pos[k])] = -1
                    thead[_ix(arr[k])] = -1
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
            if lost_t is not None and lost_t[c] + 1 > lo:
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
    margins, thr, cq, cr, mind, emask=0, lost_t=None, lost_i=None,
):
    """Fly every configuration ``plans[c]`` (plan ids into ``plan_o`` / ``plan_d``).

    ``mode``: 0 the implicit rules (``gw``, ``turn``, ``rech``, ``fb``; ``look``: lookahead
    2), 1 the collaborative round with backtracking, 2 without (``copt``, ``ccnt``), 3 a
    mixed fleet (SPEC §13): aircraft ``k`` is equipped when bit ``k`` of ``emask`` is set;
    with ``lost_t``/``lost_i``, row ``c``'s aircraft ``lost_i[c]`` loses its round in the
    step ``lost_t[c] → lost_t[c]+1`` (-1: none), and no state before it counts for a repetition.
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
        nom2, tgt2 = _scratch(n, V)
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


# -- disturbances (SPEC §10) ------------------------------------------------------------
# In this module, not another: numba's cache is keyed on the source file of each function,
# so code that inlines _decide from another file would keep a stale copy after _decide changed.
# Compiled runs in an imperfect world (SPEC §10): delays and non-compliant aircraft.
#
# The decisions are ``_decide`` and ``_decide_collaborative`` above (the same tables, the
# same code as the undisturbed kernel); what changes is what the aircraft *fly*.  The run
# follows :func:`models.disturbance.fly` line by line: fuel counts steps (the run ends at
# ``t = F``), a delayed aircraft stays on its vertex with its heading, a non-compliant one
# flies its nominal move; no livelock/late split.
#
# **Canonical witnesses without re-flying prefixes.**  A schedule is a sorted list of
# delays ``(t, i)``; the schedules of at most ``K`` delays form a tree (a schedule's
# children add one delay after its last).  :func:`witness_rows` walks that tree depth
# first with children in ascending ``(t, i)``, so the schedules of one size are visited in
# the canonical (lexicographic) order of SPEC §10.  Level ``d`` of the walk keeps the
# states of the run under the current ``d``-delay schedule from the time of its last
# delay on; a child ``(t, i)`` copies its parent's state at ``t`` and flies only the steps
# from ``t``: the run before a delay is never flown again.  A subtree is entered only
# while a shorter witness than the best known could still be found in it.
#
# Memory: ``(K+1)·(F+1)·N`` states per thread, whatever the number of configurations.
#
# Outcome codes: 0 safe, 1 loss of separation, 2 fuel emergency.

R_SAFE, R_LOSS, R_FUEL = 0, 1, 2


@njit(cache=True, nogil=True, _nrt=False)  # no reference counting per step: see _fly_rows_core
def _fly_level(P, H, lv, t0, mask, nc, fuel, n, dest, prio, by_rank, V, nbrs, nav, gw, turn, rech, fb, mode,
               copt, ccnt, look, S):
    """Fly level ``lv`` from its state at ``t0`` to the end of the run; (outcome, end time).

    ``mask[k]``: aircraft ``k`` is delayed in the first step (``t0 → t0+1``) only.
    ``nc``: the non-compliant aircraft (flies ``nav``), or -1.  States at ``t0+1 ..`` are
    written into ``P[lv]`` / ``H[lv]`` (position -1: landed).  Mirrors
    :func:`models.disturbance.fly`.  ``S``: the scratch arrays of :func:`_scratch`.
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
        # The same dispatch as fly_rows', inlined here too: numba cannot inline a shared
        # helper that itself inlines _decide, and a call per step would slow both hot loops.
        for k in range(n):
            if air[k]:
                owner[_ix(pos[k])] = k
        if mode == 0:
            _decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t, mv,
                    owner, thead, tnext, look, nom2, tgt2)
        else:
            _decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, mode == 1,
                                  order, base, claimed, rank, next_r, mv)
        for k in range(n):
            if air[k]:
                owner[_ix(pos[k])] = -1
        if nc >= 0 and air[nc]:  # flies its nominal move; the others decided as if it complied
            mv[nc] = nav[_ix((pos[nc] * 6 + head[nc]) * V + dest[nc])]
        for k in range(n):
            if air[k]:
                late[k] = 1 if (t == t0 and mask[k]) else 0
                arr[k] = pos[k] if late[k] or mv[k] == HOLD else nbrs[_ix(pos[k] * 6 + mv[k])]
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
def _scratch(n, V):
    """The per-thread scratch arrays of one run (allocated once per block; :func:`fly_rows` too)."""
    return (np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.uint8), np.empty(n, np.int64),
            np.zeros(n, np.uint8), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.uint8),
            np.empty(n, np.int64), np.empty(n, np.int64), np.full(V, -1, np.int64), np.full(V, -1, np.int64),
            np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64),
            np.empty(n, np.int64), np.empty(n + 1, np.int64), np.empty(n, np.int64), np.empty(n, np.int64))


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
    S = _scratch(n, V)
    by_rank = _by_rank(prio, n)
    for c in range(plans.shape[0]):
        for k in range(n):
            p = plans[c, k]
            o = plan_o[p]
            dest[k] = plan_d[p]
            P[0, 0, k] = o
            H[0, 0, k] = init[o * V + plan_d[p]]
            M[0, k] = 0
        code, e = _fly_level(P, H, 0, 0, M[0], -1, fuel, n, dest, prio, by_rank, V, nbrs, nav, gw, turn, rech, fb,
                             mode, copt, ccnt, look, S)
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
        cur_t[1], cur_i[1] = _next_delay(P, 0, 0, -1, e, n)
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
            code, e = _fly_level(P, H, depth, t, M[depth], -1, fuel, n, dest, prio, by_rank, V, nbrs, nav, gw, turn,
                                 rech, fb, mode, copt, ccnt, look, S)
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
    S = _scratch(n, V)
    by_rank = _by_rank(prio, n)
    for c in range(plans.shape[0]):
        for nc in range(first, last):
            for k in range(n):
                p = plans[c, k]
                o = plan_o[p]
                dest[k] = plan_d[p]
                P[0, 0, k] = o
                H[0, 0, k] = init[o * V + plan_d[p]]
            code, _ = _fly_level(P, H, 0, 0, mask, nc, fuel, n, dest, prio, by_rank, V, nbrs, nav, gw, turn, rech,
                                 fb, mode, copt, ccnt, look, S)
            out[c, nc] = code
