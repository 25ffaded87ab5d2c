"""The branching search of :mod:`checkers.robustness.search`, vectorised with NumPy (implicit rules).

Same answers as :class:`~checkers.robustness.search.RobustSearch` (its reference: a test
pins them together configuration by configuration), for a resolver with the explorer's
batch decision (``resolver.batch(lattice)``, :class:`resolvers.implicit_batch.ImplicitBatch`).
A chunk of configurations is solved at once:

1. **forward**, level by level ``t = 0 … F−1``: the distinct nodes ``(state, delays left)``
   with at least one delay left; each is decided once (one batch) and stepped under every
   set of delayed slots the budget allows (the one delay step of SPEC §10: a delayed
   aircraft stays, keeps its heading, cannot land; losses as in §3);
2. **continuations**: every child with no delay left is flown on undisturbed, all at once,
   for its distances (steps to a loss of separation, steps to everyone landed), capped at
   the fuel;
3. **backward**, ``t = F−1 … 0``: each node's two canonical witnesses, the minimum over its
   children of "this step's delays, then the child's witness renumbered into this node's
   slots".  A witness is one integer: its length, then its ``(t, slot)`` entries as digits,
   so that integer order is the canonical order of SPEC §10 (fewest delays, then
   lexicographic).

Rows are states in priority order (slot ``k`` the ``k``-th airborne aircraft; landed
slots dropped and the rest moved left), positions ``-1`` for empty slots.

Complexity per chunk: one batched decision per distinct node and per distinct
continuation state and step, :math:`O(\\sum_{j \\le K} \\binom{N}{j})` children per node.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from models.disturbance import Delays, NonCompliance, RobustResult, Witnesses
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE
from models.lattice import NO_VERTEX, Lattice
from models.navigation import initial_table

from checkers.explore.vector_explorer import _compact_many, separation_lost

__all__ = ["VectorSearch", "vector_batch"]

_BIG = np.iinfo(np.int64).max


def vector_batch(lattice: Lattice, resolver, n: int, budget: int, fuel: int):
    """The resolver's batch decision if the vectorised search applies, else ``None``."""
    make = getattr(resolver, "batch", None)
    if make is None or lattice.size >= 127 or not getattr(resolver, "canonical_states", False):
        return None
    radix = fuel * n + 1
    if (budget + 1) * np.log2(radix) + np.log2(budget + 1) >= 62:  # the witness code must fit an int64
        return None
    return make(lattice)


class VectorSearch:
    """Vectorised worst-case search for one lattice, resolver (with a batch decision) and fuel."""

    def __init__(self, lattice: Lattice, batch, *, fuel: int, n: int) -> None:
        self.lattice, self.batch, self.fuel, self.n = lattice, batch, fuel, n
        self.V = lattice.size
        self.nbrs = np.asarray(lattice.neighbours + (NO_VERTEX,) * 6, dtype=np.int64)
        self.init = np.asarray(initial_table(lattice), dtype=np.int64)
        self.radix = fuel * n + 1
        self.stats = {"nodes": 0, "children": 0, "continuation_states": 0}

    # -- rows ------------------------------------------------------------------------
    def roots(self, configurations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Initial rows (aircraft order is slot order with the canonical priorities)."""
        origins = np.array([c.origins for c in configurations], dtype=np.int64)
        destinations = np.array([c.destinations for c in configurations], dtype=np.int64)
        return origins, self.init[origins * self.V + destinations], destinations

    def _step(self, P, H, D, moves, delayed):
        """One step of every row under ``delayed`` (bool, same shape): ``(lost, P', H', D', landed, keep)``.

        ``keep[r, k]``: slot ``k`` still airborne after the step; the successor rows are
        compacted (kept slots moved left, in order).
        """
        alive = P >= 0
        moving = alive & ~delayed
        arrived = np.where(moving, self.nbrs[np.where(moving, P, self.V) * 6 + moves], P)
        heads = np.where(moving, moves, H)
        lost = separation_lost(P, arrived, alive)
        landing = moving & (arrived == D)
        keep = alive & ~landing
        P2, H2, D2 = _compact_many((arrived, heads, D), keep, (-1, 0, 0))
        return lost, P2, H2, D2, keep

    @staticmethod
    def _unique(*cols):
        """Row-unique of the stacked int columns: (index of first, inverse)."""
        M = np.ascontiguousarray(np.concatenate([c.reshape(c.shape[0], -1) for c in cols], axis=1).astype(np.int16))
        view = M.view(np.dtype((np.void, M.dtype.itemsize * M.shape[1]))).ravel()
        _, first, inverse = np.unique(view, return_index=True, return_inverse=True)
        return first, inverse.ravel()

    # -- deterministic continuations ---------------------------------------------------
    def distances(self, P, H, D, nc=None, limit=None):
        """Steps to a loss of separation and to everyone landed (``fuel + 1`` for "not within
        ``limit[r]`` steps", default the fuel), of the undisturbed runs from the rows; slot
        ``nc[r]`` (``-1``: none) flies its nominal moves.

        All rows are flown in lockstep, so two rows in the same state after the same number
        of steps have the same future and the same distances: from then on only one of them
        (its representative, flown as far as the farther limit) is flown.
        """
        R = P.shape[0]
        cap = self.fuel + 1
        limit = np.full(R, self.fuel, dtype=np.int64) if limit is None else limit.astype(np.int64).copy()
        d_los = np.full(R, cap, dtype=np.int64)
        d_land = np.full(R, cap, dtype=np.int64)
        nc = np.full(R, -1, dtype=np.int64) if nc is None else nc.astype(np.int64).copy()
        rep = np.arange(R)  # the row whose distances a row shares
        active = np.flatnonzero(P[:, 0] >= 0)
        P, H, D = P.copy(), H.copy(), D.copy()
        no_delay = np.zeros((1, self.n), dtype=bool)
        for s in range(1, self.fuel + 1):
            if not active.size:
                break
            first, inv = self._unique(P[active], H[active], D[active], nc[active][:, None])
            src = active[first]
            rep[active] = src[inv]
            np.maximum.at(limit, src[inv], limit[active])
            src = src[limit[src] >= s]
            if not src.size:
                break
            moves = self.batch.moves(P[src], H[src], D[src])
            has = nc[src] >= 0
            if has.any():
                nominal = self.batch.nominal(P[src], H[src], D[src])
                rows = np.flatnonzero(has)
                moves[rows, nc[src][rows]] = nominal[rows, nc[src][rows]]
            self.stats["continuation_states"] += src.size
            lost, P2, H2, D2, keep = self._step(P[src], H[src], D[src], moves, np.broadcast_to(no_delay, moves.shape))
            d_los[src[lost]] = s
            done = ~lost & (P2[:, 0] < 0)
            d_land[src[done]] = s
            go = ~lost & ~done
            a = src[go]
            P[a], H[a], D[a] = P2[go], H2[go], D2[go]
            k = nc[a]
            kk = keep[go]
            landed_nc = (k >= 0) & ~kk[np.arange(a.size), np.maximum(k, 0)]
            shift = np.cumsum(~kk, axis=1)  # slots dropped at or before each slot
            nc[a] = np.where(k < 0, -1, np.where(landed_nc, -1, k - shift[np.arange(a.size), np.maximum(k, 0)]))
            active = a
        while True:  # follow each row to the representative that was flown to its end
            nxt = rep[rep]
            if np.array_equal(nxt, rep):
                break
            rep = nxt
        return d_los[rep], d_land[rep]

    # -- witnesses ---------------------------------------------------------------------
    def _encode(self, entries: np.ndarray, length: np.ndarray, K: int) -> np.ndarray:
        code = length.astype(np.int64)
        for k in range(K):
            code = code * self.radix + entries[:, k]
        return code

    def _decode(self, code: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray]:
        entries = np.zeros((code.shape[0], K), dtype=np.int64)
        c = code.copy()
        for k in range(K - 1, -1, -1):
            entries[:, k] = c % self.radix
            c //= self.radix
        return entries, c

    def witnesses(self, configurations, budget: int) -> list[Witnesses]:
        """The canonical witnesses of each configuration (equal to the reference's)."""
        K, F, N = budget, self.fuel, self.n
        subsets = [s for j in range(K + 1) for s in combinations(range(N), j)]
        masks = np.array([[k in s for k in range(N)] for s in subsets], dtype=bool)
        sizes = masks.sum(axis=1)
        P, H, D = self.roots(configurations)
        b = np.full(P.shape[0], K, dtype=np.int64)
        levels = []  # per t: node rows and, per (node, subset), the child's kind and reference
        root_index = None
        conts = []  # rows of continuation children: (P, H, D) and the time they start at
        for t in range(F):
            if not P.shape[0]:
                levels.append(None)
                continue
            first, inv = self._unique(P, H, D, b[:, None])
            if t == 0:
                root_index = inv
            inverse = inv  # each deeper child of level t - 1 (or each root) -> its node here
            P, H, D, b = P[first], H[first], D[first], b[first]
            M = P.shape[0]
            self.stats["nodes"] += M
            moves = self.batch.moves(P, H, D)
            alive = P >= 0
            # (node, subset) pairs the budget allows, delaying airborne slots only
            ok = (sizes[None, :] <= b[:, None]) & ~(masks[None, :, :] & ~alive[:, None, :]).any(axis=2)
            node, sub = np.nonzero(ok)
            self.stats["children"] += node.size
            lost, P2, H2, D2, keep = self._step(P[node], H[node], D[node], moves[node], masks[sub])
            left = b[node] - sizes[sub]
            landed = ~lost & (P2[:, 0] < 0)
            ends = ~lost & ~landed & (t + 1 == F)
            cont = ~lost & ~landed & ~ends & (left == 0)
            deeper = ~lost & ~landed & ~ends & ~cont
            kind = np.select([lost, landed, ends, cont], [0, 1, 2, 3], 4)
            ref = np.full(node.size, -1, dtype=np.int64)
            ci = np.flatnonzero(cont)
            ref[ci] = sum(c[0].shape[0] for c in conts) + np.arange(ci.size)
            conts.append((P2[ci], H2[ci], D2[ci], np.full(ci.size, t + 1)))
            di = np.flatnonzero(deeper)
            remap = np.where(keep, np.arange(N)[None, :], N)
            remap = np.sort(remap, axis=1)  # child slot s' -> parent slot remap[s']
            levels.append({"node": node, "sub": sub, "kind": kind, "ref": ref, "remap": remap, "deeper": di,
                           "M": M, "t": t, "inverse_of_previous": inverse})
            P, H, D, b = P2[di], H2[di], D2[di], left[di]
        # continuations, all at once
        if conts and sum(c[0].shape[0] for c in conts):
            CP, CH, CD, CT = (np.concatenate([c[i] for c in conts]) for i in range(4))
            fuel_left = F - CT
            d_los, d_land = self.distances(CP, CH, CD, limit=fuel_left)
            cont_los = d_los <= fuel_left
            cont_fe = ~cont_los & (d_land > fuel_left)
        else:
            cont_los = cont_fe = np.zeros(0, dtype=bool)
        # backward
        child_los = child_fe = None  # codes of the nodes of level t+1
        for lv in reversed(levels):
            if lv is None:
                child_los = child_fe = None
                continue
            t, node, sub, kind, ref = lv["t"], lv["node"], lv["sub"], lv["kind"], lv["ref"]
            E = node.size
            # this step's delays as entries (t, slot), ascending slots, then zeros
            pre = np.zeros((E, K), dtype=np.int64)
            for j, s in enumerate(subsets):
                rows = np.flatnonzero(sub == j)
                for x, slot in enumerate(s):
                    pre[rows, x] = t * N + slot + 1
            plen = sizes[sub]
            prefix = self._encode(pre, plen, K)
            los = np.full(E, _BIG, dtype=np.int64)
            fe = np.full(E, _BIG, dtype=np.int64)
            los[kind == 0] = prefix[kind == 0]
            fe[kind == 2] = prefix[kind == 2]
            c = kind == 3
            los[c] = np.where(cont_los[ref[c]], prefix[c], _BIG)
            fe[c] = np.where(cont_fe[ref[c]], prefix[c], _BIG)
            di = lv["deeper"]
            if di.size:
                # child node index of each deeper pair: the order of level t+1's uniques
                nxt = levels[t + 1]
                child = nxt["inverse_of_previous"]
                for codes, out in ((child_los, los), (child_fe, fe)):
                    cc = codes[child]
                    has = cc != _BIG
                    rows = di[has]
                    entries, length = self._decode(cc[has], K)
                    remap = lv["remap"][rows]
                    tt, ss = (entries - 1) // N, (entries - 1) % N
                    mapped = np.where(entries > 0, tt * N + np.take_along_axis(remap, np.maximum(ss, 0), axis=1) + 1, 0)
                    combined = pre[rows].copy()
                    shift = plen[rows]
                    for x in range(K):  # child entry x goes to position shift + x
                        pos = shift + x
                        fit = (pos < K) & (x < length)
                        combined[np.flatnonzero(fit), pos[fit]] = mapped[fit, x]
                    out[rows] = self._encode(combined, shift + length, K)
            node_los = np.full(lv["M"], _BIG, dtype=np.int64)
            node_fe = np.full(lv["M"], _BIG, dtype=np.int64)
            np.minimum.at(node_los, node, los)
            np.minimum.at(node_fe, node, fe)
            child_los, child_fe = node_los, node_fe
        out = []
        for r in root_index.tolist():
            out.append(Witnesses(self._schedule(child_los[r], K), self._schedule(child_fe[r], K)))
        return out

    def _schedule(self, code: int, K: int):
        if code == _BIG:
            return None
        entries, length = self._decode(np.array([code], dtype=np.int64), K)
        return tuple(((int(e) - 1) // self.n, (int(e) - 1) % self.n) for e in entries[0, : int(length[0])])

    def noncompliant(self, configurations, aircraft) -> list[tuple]:
        """Outcome per aircraft with that aircraft non-compliant (``None`` for those not tried)."""
        P, H, D = self.roots(configurations)
        C = P.shape[0]
        out = np.full((C, self.n), None, dtype=object)
        for i in aircraft:
            d_los, d_land = self.distances(P, H, D, np.full(C, i))
            out[:, i] = np.where(d_los <= self.fuel, LOSS_OF_SEPARATION, np.where(d_land <= self.fuel, SAFE, FUEL_EMERGENCY))
        return [tuple(row) for row in out.tolist()]

    def results(self, configurations, disturbance: Delays | NonCompliance) -> list[RobustResult]:
        confs = list(configurations)
        if isinstance(disturbance, Delays):
            return [RobustResult(c.index, witnesses=w) for c, w in zip(confs, self.witnesses(confs, disturbance.budget))]
        outcomes = self.noncompliant(confs, disturbance.candidates(self.n))
        return [RobustResult(c.index, noncompliant=o) for c, o in zip(confs, outcomes)]
