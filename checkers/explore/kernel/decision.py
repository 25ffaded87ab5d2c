"""The resolvers' compiled round: every aircraft's move of one step, in native code (numba).

The decisions shared by the compiled runs: the nominal flight (:mod:`.nominal`), the
disturbed flight (:mod:`.disturbed`) and the chain of random delays
(:mod:`checkers.probability._compiled`).  Nothing here knows an angle, a lattice or a
rule: every decision reads the tables built by :mod:`checkers.explore.kernel.tables` from
:class:`~resolvers.rules.RightOfWay` and :mod:`models.navigation`.

* :func:`decide` mirrors :func:`resolvers.implicit.implicit_decision` (``lookahead`` 1 and 2);
* :func:`decide_collaborative` mirrors :func:`resolvers.collaborative.collaborative_decision`
  (SPEC §6, and its ``fixed=`` of SPEC §13);
* :func:`unrank` is :meth:`models.traffic.ConfigurationSpace.unrank` on the kernel's tables;
* :func:`scratch` allocates a run's per-thread scratch arrays once, and :func:`ix` reads a
  table at an index known to be non-negative.

``decide``, ``decide_collaborative`` and ``ix`` are inlined into their callers
(``inline="always"``), so a caller's machine code holds a copy of them.  numba's cache
checks only the caller's own source file, so
:func:`checkers.explore.kernel.compile_announced` drops a caller's cache when a module it
inlines from (this one) is newer than that cache.

``tests/test_kernel.py`` pins these decisions to the Python resolvers configuration by
configuration.

May import: nothing of the project (NumPy and numba only).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["HOLD", "ix", "unrank", "decide", "decide_collaborative", "scratch"]

#: The hold move (:data:`models.state.HOLD`, SPEC §11): the aircraft stays on its vertex and
#: keeps its heading.  As a ``turn`` of the tables, m1 is a hold; as ``fb == [HOLD]``, an
#: aircraft with no free re-choice holds (neither keeping m1 nor taking a fallback).
HOLD = 6


@njit(cache=True, nogil=True, inline="always")
def ix(x):
    """``x`` (an index known to be ``>= 0``: a vertex, a direction, an aircraft) as unsigned.

    numba handles a negative signed index as counted from the end: two instructions and a
    reload of the array's length at every access, and registers the hot loop runs short of.
    An unsigned index skips that; the lookup tables of the decision (``nav``, ``nbrs``, ``gw``)
    and the occupancy lists are read this way: 12 % of the kernel's time at N = 10.
    """
    return np.uint64(x)


@njit(cache=True, nogil=True)
def unrank(index, n, ways, gstart, glen, plan):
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
def decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t, mv,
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
            a = nav[ix((pos[k] * 6 + head[k]) * V + dest[k])]
            nom[k] = a
            u = nbrs[ix(pos[k] * 6 + a)]
            tgt[k] = u
            mv[k] = a
            if u != -1:
                tnext[ix(k)] = thead[ix(u)]
                thead[ix(u)] = k
    for i in range(n):
        if not air[i]:
            continue
        ti = tgt[i]
        if ti == -1:
            continue
        j = thead[ix(ti)]
        while j != -1:  # vertex conflicts: everyone else heading for ti
            if j != i and gw[ix(nom[i]), ix(nom[ix(j)]), ix(head[i])]:
                give[i] = 1
                any_give = True
                break
            j = tnext[ix(j)]
        if not give[i]:
            j = owner[ix(ti)]  # swap: the aircraft at ti heading for i's position
            if j != -1 and tgt[ix(j)] == pos[i] and gw[ix(nom[i]), ix(nom[ix(j)]), ix(head[i])]:
                give[i] = 1
                any_give = True
    for k in range(n):
        if air[k] and tgt[k] != -1:
            thead[ix(tgt[k])] = -1
    if look:
        # Second nominal moves: from the target, heading the nominal move; none for an
        # aircraft whose target is its destination (it lands).  The table is read at the
        # second moves' angle, ownship's heading by then being its nominal move.
        for k in range(n):
            tgt2[k] = -1
            if air[k] and tgt[k] != -1 and tgt[k] != dest[k]:
                b = nav[ix((tgt[k] * 6 + nom[k]) * V + dest[k])]
                nom2[k] = b
                tgt2[k] = nbrs[ix(tgt[k] * 6 + b)]
        for i in range(n):
            if tgt2[i] == -1:
                continue
            for j in range(i + 1, n):
                if tgt2[j] == -1:
                    continue
                if tgt[i] == tgt[j] or (tgt[i] == pos[j] and tgt[j] == pos[i]):
                    continue  # already a conflict of the coming moves
                if tgt2[i] == tgt2[j] or (tgt2[i] == tgt[j] and tgt2[j] == tgt[i]):
                    if gw[ix(nom2[i]), ix(nom2[j]), ix(nom[i])]:
                        give[i] = 1
                        any_give = True
                    if gw[ix(nom2[j]), ix(nom2[i]), ix(nom[j])]:
                        give[j] = 1
                        any_give = True
    if not any_give:
        return
    # First-order moves m1 (only their targets matter to the judges).
    for k in range(n):
        if air[k]:
            if give[k]:
                m1t[k] = pos[k] if turn == HOLD else nbrs[ix(pos[k] * 6 + (nom[k] + turn) % 6)]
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
            u2 = nbrs[ix(pi * 6 + d)]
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
                if nbrs[ix(pi * 6 + d)] != -1:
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
def decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, backtracking,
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



@njit(cache=True, nogil=True)
def scratch(n, V):
    """The per-thread scratch arrays of one run (allocated once per block: the nominal and the disturbed flight)."""
    return (np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.uint8), np.empty(n, np.int64),
            np.zeros(n, np.uint8), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.uint8),
            np.empty(n, np.int64), np.empty(n, np.int64), np.full(V, -1, np.int64), np.full(V, -1, np.int64),
            np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64),
            np.empty(n, np.int64), np.empty(n + 1, np.int64), np.empty(n, np.int64), np.empty(n, np.int64))
