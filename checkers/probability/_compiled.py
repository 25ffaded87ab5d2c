"""The delayed dynamics of SPEC §10 compiled: one configuration's DTMC, and its probabilities.

:func:`explore` builds the chain of :func:`models.disturbance.successors` in native code:
states merged on ``(t, state)``, layer by layer (layer ``t`` holds the distinct states at
time ``t``, sorted by packed key), each state's moves decided once with the kernel's
compiled decisions (:func:`checkers.explore.kernel.decision.decide` and
``decide_collaborative``, the ones ``tests/test_kernel.py`` pins to the Python
resolvers), and its ``2^m`` branches listed in :func:`models.disturbance.delay_sets`
order (bit ``b`` of the mask: the ``b``-th airborne aircraft is late).  A branch ends in
one of three absorbing outcomes (:data:`LOS`, :data:`SAFE`, :data:`FUEL`) or leads to a
state of the next layer.  :func:`solve` is the backward induction over it; :func:`block`
does both for a block of configurations without a Python object per state.

``tests/test_probability.py`` pins the chain to the Python transition function branch by
branch and the probabilities to the plain recursion.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from checkers.explore.kernel.decision import HOLD, decide, decide_collaborative, unrank

#: Absorbing children of a branch (a state of the chain is an index >= 0).
LOS, SAFE, FUEL = -1, -2, -3


@njit(cache=True, nogil=True)
def _grow(a, size):
    out = np.empty((size,) + a.shape[1:], a.dtype)
    out[: a.shape[0]] = a
    return out


@njit(cache=True, nogil=True)
def explore_graph(n, orig, dest, mode, prio, by_rank, V, nbrs, nav, init, gw, turn, rech, fb, copt, ccnt, bits):
    """The state graph of one configuration (aircraft ``k``: ``orig[k] → dest[k]``), time left out.

    A collective state's moves and branches do not depend on ``t`` (only the fuel does,
    and it is applied by :func:`unroll` and :func:`solve_graph`), and the same collective
    state recurs at many times (about 15 on average at N = 4): so each is expanded once.
    Returns ``(S, E, key, first, moves, child, mask)``: ``S`` collective states in order of
    discovery (0 the initial one), ``key[s]`` its packed positions and headings (slot ``k``
    holds ``p·6 + h + 1``, 0 once landed, ``bits`` bits each), ``moves[s, k]`` the decided
    move (-1: landed), branches ``first[s] .. first[s+1]-1`` with ``child[e]`` (a state, or
    :data:`LOS` / :data:`SAFE`) and ``mask[e]``.  Complexity: :math:`O(E·N^2)`.
    """
    cap_s = 256
    cap_e = 2048
    key = np.empty(cap_s, np.int64)
    first = np.empty(cap_s + 1, np.int64)
    moves = np.empty((cap_s, n), np.int8)
    child = np.empty(cap_e, np.int64)
    mask_of = np.empty(cap_e, np.int16)
    pos = np.empty(n, np.int64)
    head = np.empty(n, np.int64)
    air = np.empty(n, np.uint8)
    nom = np.empty(n, np.int64)
    tgt = np.empty(n, np.int64)
    give = np.empty(n, np.uint8)
    m1t = np.empty(n, np.int64)
    mv = np.empty(n, np.int64)
    owner = np.full(V, -1, np.int64)
    thead = np.full(V, -1, np.int64)
    tnext = np.empty(n, np.int64)
    nom2 = np.empty(n, np.int64)  # scratch of the look-ahead 2 decision, unused here (lookahead 1 only)
    tgt2 = np.empty(n, np.int64)
    order = np.empty(n, np.int64)
    base = np.empty(n, np.int64)
    claimed = np.empty(n, np.int64)
    rank = np.empty(n, np.int64)
    next_r = np.empty(n + 1, np.int64)
    arr = np.empty(n, np.int64)
    airk = np.empty(n, np.int64)
    stay = np.empty(n, np.int64)
    fly = np.empty(n, np.int64)
    pb = np.empty(n * n, np.int64)
    pj = np.empty(n * n, np.int64)
    pbad = np.empty(n * n, np.int64)
    kmask = np.empty(1 << n, np.int64)
    hlog = 12
    hcap = 1 << hlog
    hkeys = np.full(hcap, -1, np.int64)
    hval = np.empty(hcap, np.int64)
    fieldmask = np.int64((1 << bits) - 1)
    k0 = np.int64(0)
    for k in range(n):
        k0 |= np.int64(orig[k] * 6 + init[orig[k] * V + dest[k]] + 1) << np.int64(bits * k)
    key[0] = k0
    h = np.int64((np.uint64(k0) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(64 - hlog))
    hkeys[h] = k0
    hval[h] = 0
    S = 1
    E = 0
    s = 0
    while s < S:
        # decode
        m = 0
        for k in range(n):
            c = (key[s] >> np.int64(bits * k)) & fieldmask
            if c == 0:
                air[k] = 0
            else:
                air[k] = 1
                pos[k] = (c - 1) // 6
                head[k] = (c - 1) % 6
                airk[m] = k
                m += 1
        if mode == 0:
            for k in range(n):
                if air[k]:
                    owner[pos[k]] = k
            decide(n, pos, head, dest, air, prio, V, nbrs, nav, gw, turn, rech, fb, nom, tgt, give, m1t, mv,
                    owner, thead, tnext, 0, nom2, tgt2)
            for k in range(n):
                if air[k]:
                    owner[pos[k]] = -1
        else:
            decide_collaborative(n, pos, head, dest, air, by_rank, V, nbrs, nav, copt, ccnt, mode == 1,
                                  order, base, claimed, rank, next_r, mv)
        for k in range(n):
            moves[s, k] = mv[k] if air[k] else -1
        first[s] = E
        nb = 1 << m
        if E + nb > cap_e:
            cap_e = 2 * cap_e + nb
            child = _grow(child, cap_e)
            mask_of = _grow(mask_of, cap_e)
        # Each airborne aircraft either stays (delayed) or flies its move: its slot of the
        # next key, and each pair's conflicting (stay/fly, stay/fly) combinations, once.
        for b in range(m):
            k = airk[b]
            held = mv[k] == HOLD  # a hold (SPEC §11) is flown as a delay: it stays, heading kept
            u = pos[k] if held else nbrs[pos[k] * 6 + mv[k]]
            arr[k] = u
            sh = np.int64(bits * k)
            stay[b] = np.int64(pos[k] * 6 + head[k] + 1) << sh
            fly[b] = stay[b] if held else np.int64(0) if u == dest[k] else np.int64(u * 6 + mv[k] + 1) << sh
        npairs = 0
        for bi in range(m):
            i = airk[bi]
            for bj in range(bi + 1, m):
                j = airk[bj]
                bad = 0
                for combo in range(4):
                    ui = pos[i] if combo & 1 else arr[i]
                    uj = pos[j] if combo & 2 else arr[j]
                    if ui == uj or (ui == pos[j] and uj == pos[i]):
                        bad |= 1 << combo
                if bad:
                    pb[npairs] = bi
                    pj[npairs] = bj
                    pbad[npairs] = bad
                    npairs += 1
        kmask[0] = 0
        for b in range(m):
            kmask[0] += fly[b]
        for msk in range(nb):
            if msk:
                low = 0
                while not (msk >> low) & 1:
                    low += 1
                kmask[msk] = kmask[msk & (msk - 1)] - fly[low] + stay[low]
            lost = False
            for x in range(npairs):
                combo = ((msk >> pb[x]) & 1) | (((msk >> pj[x]) & 1) << 1)
                if (pbad[x] >> combo) & 1:
                    lost = True
                    break
            mask_of[E] = msk
            kk = kmask[msk]
            if lost:
                child[E] = LOS
            elif kk == 0:
                child[E] = SAFE
            else:  # the collective state reached: an index, new or not
                h = np.int64((np.uint64(kk) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(64 - hlog))
                while hkeys[h] != -1 and hkeys[h] != kk:
                    h = (h + 1) & (hcap - 1)
                if hkeys[h] == -1:
                    if S + 1 > cap_s:
                        cap_s = 2 * cap_s
                        key = _grow(key, cap_s)
                        first = _grow(first, cap_s + 1)
                        moves = _grow(moves, cap_s)
                    hkeys[h] = kk
                    hval[h] = S
                    key[S] = kk
                    S += 1
                    child[E] = S - 1
                    if 2 * S > hcap:  # rehash into a table twice the size
                        hcap *= 2
                        hlog += 1
                        hkeys = np.full(hcap, -1, np.int64)
                        hval = np.empty(hcap, np.int64)
                        for x in range(S):
                            h2 = np.int64((np.uint64(key[x]) * np.uint64(0x9E3779B97F4A7C15))
                                          >> np.uint64(64 - hlog))
                            while hkeys[h2] != -1:
                                h2 = (h2 + 1) & (hcap - 1)
                            hkeys[h2] = key[x]
                            hval[h2] = x
                else:
                    child[E] = hval[h]
            E += 1
        s += 1
    first[S] = E
    return S, E, key[:S], first[: S + 1], moves[:S], child[:E], mask_of[:E]


@njit(cache=True, nogil=True)
def unroll(fuel, S, gkey, gfirst, gchild, gmask):
    """The chain of (t, state) from the state graph: layer by layer to ``t = fuel``.

    Layer ``t`` holds the collective states reached at ``t``, in ascending key order; a
    branch into ``t + 1 = fuel`` that is not absorbing is :data:`FUEL`.  Returns
    ``(CS, CE, node, t_of, first, child, mask)``: ``node[c]`` is the graph state of chain
    state ``c``.  Complexity: linear in the chain.
    """
    cap_s = 256
    cap_e = 2048
    node = np.empty(cap_s, np.int64)
    t_of = np.empty(cap_s, np.int32)
    first = np.empty(cap_s + 1, np.int64)
    child = np.empty(cap_e, np.int64)
    mask_of = np.empty(cap_e, np.int16)
    mark = np.full(S, -1, np.int64)
    nxt = np.empty(S, np.int64)
    node[0] = 0
    t_of[0] = 0
    CS = 1
    CE = 0
    lo = 0
    for t in range(fuel):
        hi = CS
        if lo == hi:
            break
        e_lo = CE
        nn = 0
        for c in range(lo, hi):
            g = node[c]
            first[c] = CE
            nb = gfirst[g + 1] - gfirst[g]
            if CE + nb > cap_e:
                cap_e = 2 * cap_e + nb
                child = _grow(child, cap_e)
                mask_of = _grow(mask_of, cap_e)
            for e in range(gfirst[g], gfirst[g + 1]):
                x = gchild[e]
                mask_of[CE] = gmask[e]
                if x < 0:
                    child[CE] = x
                elif t + 1 >= fuel:
                    child[CE] = FUEL
                else:
                    child[CE] = x  # a graph state for now
                    if mark[x] == -1:
                        mark[x] = 0
                        nxt[nn] = x
                        nn += 1
                CE += 1
        keys = np.empty(nn, np.int64)
        for i in range(nn):
            keys[i] = gkey[nxt[i]]
        order = np.argsort(keys)
        if CS + nn + 1 > cap_s:
            cap_s = 2 * cap_s + nn + 1
            node = _grow(node, cap_s)
            t_of = _grow(t_of, cap_s)
            first = _grow(first, cap_s + 1)
        for r in range(nn):
            x = nxt[order[r]]
            mark[x] = CS + r
            node[CS + r] = x
            t_of[CS + r] = t + 1
        for e in range(e_lo, CE):
            if child[e] >= 0:
                child[e] = mark[child[e]]
        for i in range(nn):
            mark[nxt[i]] = -1
        lo = hi
        CS += nn
    first[CS] = CE
    return CS, CE, node[:CS], t_of[:CS], first[: CS + 1], child[:CE], mask_of[:CE]


@njit(cache=True, nogil=True)
def explore(n, orig, dest, fuel, mode, prio, by_rank, V, nbrs, nav, init, gw, turn, rech, fb, copt, ccnt, bits):
    """The chain of one configuration: :func:`explore_graph`, then :func:`unroll`.

    Returns ``(S, E, key, t_of, first, moves, child, mask)``: ``S`` states (state 0 the
    initial one), ``key[s]`` its packed positions and headings, ``t_of[s]`` its time,
    ``moves[s, k]`` the decided move (-1: landed), branches ``first[s] .. first[s+1]-1``
    with ``child[e]`` (a state or :data:`LOS` / :data:`SAFE` / :data:`FUEL`) and
    ``mask[e]``.
    """
    GS, GE, gkey, gfirst, gmoves, gchild, gmask = explore_graph(n, orig, dest, mode, prio, by_rank, V, nbrs, nav,
                                                                init, gw, turn, rech, fb, copt, ccnt, bits)
    S, E, node, t_of, first, child, mask_of = unroll(fuel, GS, gkey, gfirst, gchild, gmask)
    key = np.empty(S, np.int64)
    moves = np.empty((S, n), np.int8)
    for c in range(S):
        key[c] = gkey[node[c]]
        for k in range(n):
            moves[c, k] = gmoves[node[c], k]
    return S, E, key, t_of, first, moves, child, mask_of


@njit(cache=True, nogil=True, inline="always")
def _expect(s, i, m, first, child, mask_of, weights, pop, v_los, v_fe):
    """One step of backward induction at state ``s`` for the ``i``-th p: the branches'
    probabilities times their children's values (LoS: (1, 0), fuel: (0, 1), landed: 0)."""
    a = 0.0
    f = 0.0
    for e in range(first[s], first[s + 1]):
        w = weights[i, m, pop[mask_of[e]]]
        c = child[e]
        if c >= 0:
            a += w * v_los[c, i]
            f += w * v_fe[c, i]
        elif c == LOS:
            a += w
        elif c == FUEL:
            f += w
    return a, f


@njit(cache=True, nogil=True)
def solve_graph(fuel, S, first, child, mask_of, weights, pop, out_los, out_fe, stop=None):
    """``(P_LoS, P_FE)`` from the initial state by backward induction in time over the graph.

    ``V_F(s) = (0, 1)`` for every (airborne) state; ``V_t(s) = Σ_e w_e · V_{t+1}(child_e)``
    with an absorbing LoS counting ``(1, 0)`` and all landed ``(0, 0)``.  The same
    recursion as :func:`solve` over the unrolled chain, computed for every state at every
    ``t`` (a state not reachable at ``t`` is computed and not used).  ``out_*[i]``: the
    initial state's values at ``t = 0`` for ``weights[i]``.  Complexity :math:`O(F·E·P)`.
    ``stop`` (a one-element array, see :func:`block`): returns at once, ``out_*`` unset,
    when ``stop[0]`` is set, checked once per time step.
    """
    P = weights.shape[0]
    cur_l = np.zeros((S, P))
    cur_f = np.ones((S, P))
    new_l = np.empty((S, P))
    new_f = np.empty((S, P))
    msz = np.empty(S, np.int64)
    for s in range(S):
        nb = first[s + 1] - first[s]
        m = 0
        while (1 << m) < nb:
            m += 1
        msz[s] = m
    for t in range(fuel - 1, -1, -1):
        if stop is not None and stop[0]:  # interrupted (the caller raises KeyboardInterrupt)
            return
        for s in range(S):
            for i in range(P):
                new_l[s, i], new_f[s, i] = _expect(s, i, msz[s], first, child, mask_of, weights, pop, cur_l, cur_f)
        cur_l, new_l = new_l, cur_l
        cur_f, new_f = new_f, cur_f
    for i in range(P):
        out_los[i] = cur_l[0, i]
        out_fe[i] = cur_f[0, i]


@njit(cache=True, nogil=True)
def popcounts(n):
    out = np.zeros(1 << n, np.int64)
    for msk in range(1 << n):
        c = 0
        x = msk
        while x:
            c += x & 1
            x >>= 1
        out[msk] = c
    return out


@njit(cache=True, nogil=True)
def solve(S, first, child, mask_of, weights, pop, p_los, p_fe):
    """Backward induction: ``p_los[s, i]``, ``p_fe[s, i]`` for every state and probability.

    ``weights[i, m, k]`` is ``p_i^k (1-p_i)^(m-k)``; a state's airborne count ``m`` is the
    log2 of its branch count.  States are numbered by layer, so children come after
    their parents and one reverse sweep suffices.  Complexity :math:`O(E·P)`.
    """
    P = weights.shape[0]
    for s in range(S - 1, -1, -1):
        nb = first[s + 1] - first[s]
        m = 0
        while (1 << m) < nb:
            m += 1
        for i in range(P):
            p_los[s, i], p_fe[s, i] = _expect(s, i, m, first, child, mask_of, weights, pop, p_los, p_fe)


@njit(cache=True, nogil=True)
def block(indices, n, ways, gstart, glen, plan_o, plan_d, fuel, mode, prio, by_rank, V, nbrs, nav, init, gw, turn,
          rech, fb, copt, ccnt, bits, weights, out_los, out_fe, out_states, out_branches, stop=None):
    """:func:`explore_graph` and :func:`solve_graph` for every configuration ``indices[c]``
    (canonical index, unranked here): ``out_los[c, i]``, ``out_fe[c, i]``, and the size of
    the state graph (collective states, branches: not the chain's, which repeats them in time).

    ``stop``: a one-element ``uint8`` array another thread sets on Ctrl-C
    (:func:`checkers.interrupts.on_stop_signal`): the block returns within one time step,
    its outputs incomplete, so the caller must check ``stop[0]`` and raise."""
    plan = np.empty(n, np.int64)
    orig = np.empty(n, np.int64)
    dst = np.empty(n, np.int64)
    pop = popcounts(n)
    P = weights.shape[0]
    lrow = np.empty(P)
    frow = np.empty(P)
    for c in range(indices.shape[0]):
        if stop is not None and stop[0]:
            return
        unrank(indices[c], n, ways, gstart, glen, plan)
        for k in range(n):
            orig[k] = plan_o[plan[k]]
            dst[k] = plan_d[plan[k]]
        S, E, key, first, moves, child, mask_of = explore_graph(
            n, orig, dst, mode, prio, by_rank, V, nbrs, nav, init, gw, turn, rech, fb, copt, ccnt, bits)
        solve_graph(fuel, S, first, child, mask_of, weights, pop, lrow, frow, stop)
        for i in range(P):
            out_los[c, i] = lrow[i]
            out_fe[c, i] = frow[i]
        out_states[c] = S
        out_branches[c] = E


# -- polynomials in p (check-probability --parametric) ------------------------------
# The backward induction of :func:`solve_graph` with values that are polynomials in p,
# kept as coefficient vectors modulo a few moduli: 2^64 (uint64 arithmetic wraps) and
# primes just below 2^64.  Only additions and subtractions occur (a branch weight
# p^k (1-p)^(m-k) is k shifts and m-k multiplications by (1 - p), each "subtract the
# vector shifted by one"), so no product of residues is ever formed.  The integers are
# put back together by the Chinese remainder theorem in Python (:mod:`.parametric`).


@njit(cache=True, nogil=True, inline="always")
def _addm(a, b, M):
    """``a + b`` modulo ``M`` (``M = 0``: modulo 2^64, the wrap of uint64)."""
    s = a + b
    if M != 0 and (s < a or s >= M):
        s -= M
    return s


@njit(cache=True, nogil=True, inline="always")
def _subm(a, b, M):
    """``a - b`` modulo ``M`` (``M = 0``: modulo 2^64)."""
    d = a - b
    if M != 0 and a < b:
        d += M
    return d


@njit(cache=True, nogil=True)
def coefficient_bound(fuel, S, first, child, mask_of, pop):
    """Upper bounds on the sum of the absolute values of the coefficients of P_LoS and P_FE.

    The same recursion with every weight ``p^k (1-p)^(m-k)`` replaced by its majorant
    ``p^k (1+p)^(m-k)`` at ``p = 1``, i.e. ``2^(m-k)``: the power-basis coefficients of a
    sum of products are bounded in absolute value by those of the majorants' (floats;
    the caller adds a safety factor for rounding).  Complexity :math:`O(F·E)`.
    """
    cur_l = np.zeros(S)
    cur_f = np.ones(S)
    new_l = np.empty(S)
    new_f = np.empty(S)
    for t in range(fuel - 1, -1, -1):
        for s in range(S):
            nb = first[s + 1] - first[s]
            m = 0
            while (1 << m) < nb:
                m += 1
            a = 0.0
            f = 0.0
            for e in range(first[s], first[s + 1]):
                w = 2.0 ** (m - pop[mask_of[e]])
                c = child[e]
                if c >= 0:
                    a += w * cur_l[c]
                    f += w * cur_f[c]
                elif c == LOS:
                    a += w
                elif c == FUEL:
                    f += w
            new_l[s] = a
            new_f[s] = f
        cur_l, new_l = new_l, cur_l
        cur_f, new_f = new_f, cur_f
    return cur_l[0], cur_f[0]


@njit(cache=True, nogil=True)
def _reach(fuel, S, first, child):
    """``reach[t, s]``: graph state ``s`` is reached at time ``t`` (from state 0 at 0)."""
    reach = np.zeros((fuel, S), np.uint8)
    reach[0, 0] = 1
    for t in range(fuel - 1):
        for s in range(S):
            if reach[t, s]:
                for e in range(first[s], first[s + 1]):
                    c = child[e]
                    if c >= 0:
                        reach[t + 1, c] = 1
    return reach


@njit(cache=True, nogil=True)
def solve_graph_poly(fuel, n, S, first, child, mask_of, pop, moduli, counts, out_los, out_fe):
    """The coefficients of ``P_LoS`` and ``P_FE`` (power basis in p) modulo each of ``moduli``.

    ``moduli[r]`` (uint64; 0 stands for 2^64); P_LoS is kept modulo the first
    ``counts[0]`` of them, P_FE modulo the first ``counts[1]`` (their bounds differ).
    ``out_los[r, j]``, ``out_fe[r, j]``: the coefficient of ``p^j`` modulo ``moduli[r]``,
    ``j ≤ n·fuel``.  The recursion of
    :func:`solve_graph` on the states reached at each ``t`` only.  Per state the branches
    are first added up by their number ``k`` of delayed aircraft, ``A_k``, then
    ``Σ_k p^k (1-p)^(m-k) A_k`` by ``R ← R·(1-p) + p^k A_k``.  Each value carries its
    support ``[lo, hi)`` (a fuel emergency needs many delays: its low coefficients are 0),
    and only the support is touched.  Complexity :math:`O(F·E·N·F)` per modulus at worst.
    """
    D = n * fuel + 2
    R = moduli.shape[0]
    reach = _reach(fuel, S, first, child)
    cur = np.zeros((2, S, R, D), np.uint64)  # [0]: LoS, [1]: fuel emergency
    new = np.zeros((2, S, R, D), np.uint64)
    clo = np.zeros((2, S), np.int64)
    chi = np.zeros((2, S), np.int64)
    nlo = np.zeros((2, S), np.int64)
    nhi = np.zeros((2, S), np.int64)
    acc = np.zeros((2, n + 1, R, D), np.uint64)
    alo = np.empty((2, n + 1), np.int64)
    ahi = np.empty((2, n + 1), np.int64)
    one = np.uint64(1)
    zero = np.uint64(0)
    for t in range(fuel - 1, -1, -1):
        last = t + 1 >= fuel
        for s in range(S):
            if not reach[t, s]:
                continue
            nb = first[s + 1] - first[s]
            m = 0
            while (1 << m) < nb:
                m += 1
            for w in range(2):
                for k in range(m + 1):
                    alo[w, k] = D
                    ahi[w, k] = 0
            for e in range(first[s], first[s + 1]):
                k = pop[mask_of[e]]
                c = child[e]
                if c >= 0 and not last:
                    for w in range(2):
                        lo = clo[w, c]
                        hi = chi[w, c]
                        if lo >= hi:
                            continue
                        if alo[w, k] >= ahi[w, k]:  # first contribution: copy
                            for r in range(counts[w]):
                                for j in range(lo, hi):
                                    acc[w, k, r, j] = cur[w, c, r, j]
                            alo[w, k] = lo
                            ahi[w, k] = hi
                            continue
                        for r in range(counts[w]):  # widen the support with zeros, then add
                            for j in range(lo, alo[w, k]):
                                acc[w, k, r, j] = zero
                            for j in range(ahi[w, k], hi):
                                acc[w, k, r, j] = zero
                        alo[w, k] = min(alo[w, k], lo)
                        ahi[w, k] = max(ahi[w, k], hi)
                        for r in range(counts[w]):
                            M = moduli[r]
                            if M == 0:  # modulo 2^64: the wrap (a loop the compiler vectorises)
                                for j in range(lo, hi):
                                    acc[w, k, r, j] += cur[w, c, r, j]
                            else:
                                for j in range(lo, hi):
                                    a = acc[w, k, r, j]
                                    x = a + cur[w, c, r, j]
                                    if x < a or x >= M:
                                        x -= M
                                    acc[w, k, r, j] = x
                else:
                    w = -1
                    if c == LOS:
                        w = 0
                    elif c == FUEL or c >= 0:  # c >= 0 here: into t = F airborne, a fuel emergency
                        w = 1
                    if w < 0:
                        continue
                    if alo[w, k] >= ahi[w, k]:
                        for r in range(counts[w]):
                            acc[w, k, r, 0] = zero
                        alo[w, k] = 0
                        ahi[w, k] = 1
                    elif alo[w, k] > 0:
                        for r in range(counts[w]):
                            for j in range(0, alo[w, k]):
                                acc[w, k, r, j] = zero
                        alo[w, k] = 0
                    for r in range(counts[w]):
                        acc[w, k, r, 0] = _addm(acc[w, k, r, 0], one, moduli[r])
            for w in range(2):
                lo = D
                hi = 0
                for k in range(m + 1):
                    if alo[w, k] < ahi[w, k]:
                        lo = min(lo, alo[w, k] + k)
                        hi = max(hi, ahi[w, k] + m)
                if lo >= hi:
                    nlo[w, s] = 0
                    nhi[w, s] = 0
                    continue
                for r in range(counts[w]):
                    M = moduli[r]
                    for j in range(lo, hi + 1):
                        new[w, s, r, j] = zero
                    top = lo  # the running support of R is [lo, top)
                    for k in range(m + 1):
                        if k > 0 and top > lo:  # R <- R·(1 - p), from the top down
                            for j in range(top, lo, -1):
                                new[w, s, r, j] = _subm(new[w, s, r, j], new[w, s, r, j - 1], M)
                            top += 1
                        if alo[w, k] < ahi[w, k]:  # R <- R + p^k A_k
                            for j in range(alo[w, k], ahi[w, k]):
                                new[w, s, r, j + k] = _addm(new[w, s, r, j + k], acc[w, k, r, j], M)
                            top = max(top, ahi[w, k] + k)
                nlo[w, s] = lo
                nhi[w, s] = hi
        cur, new = new, cur
        clo, nlo = nlo, clo
        chi, nhi = nhi, chi
    for r in range(counts[0]):
        for j in range(D - 1):
            out_los[r, j] = cur[0, 0, r, j] if clo[0, 0] <= j < chi[0, 0] else zero
    for r in range(counts[1]):
        for j in range(D - 1):
            out_fe[r, j] = cur[1, 0, r, j] if clo[1, 0] <= j < chi[1, 0] else zero


@njit(cache=True, nogil=True)
def graph_of(index, n, ways, gstart, glen, plan_o, plan_d, mode, prio, by_rank, V, nbrs, nav, init, gw, turn, rech,
             fb, copt, ccnt, bits):
    """:func:`explore_graph` of the configuration of canonical index ``index`` (unranked here)."""
    plan = np.empty(n, np.int64)
    orig = np.empty(n, np.int64)
    dst = np.empty(n, np.int64)
    unrank(index, n, ways, gstart, glen, plan)
    for k in range(n):
        orig[k] = plan_o[plan[k]]
        dst[k] = plan_d[plan[k]]
    return explore_graph(n, orig, dst, mode, prio, by_rank, V, nbrs, nav, init, gw, turn, rech, fb, copt, ccnt, bits)
