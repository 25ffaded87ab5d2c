"""Importance sampling over conflicting plan pairs: ``--relative-error``'s variance reduction.

A configuration whose aircraft's *nominal* paths never come into conflict is flown on those
paths and is safe (for the implicit rules, any table, ``lookahead`` 1 or 2, with or without
following, and the collaborative rounds): nobody ever gives way, since every give-way
condition of SPEC §5–§6 is a pairwise relation of nominal moves.  So a loss of separation
lies in ``U = ∪ C_π``, over the plan pairs ``π`` whose nominal paths conflict, where
``C_π`` is the set of configurations holding both plans of ``π``.

:func:`pair_conflict` is a *superset* of those relations (vertex, swap, following and
second-move conflicts at any step both are airborne), which keeps the argument exact.
With ``w_π = |C_π|`` and ``M = Σ w_π`` (exact integers), draw ``π`` with probability
``w_π / M``, then ``x`` uniform in ``C_π``, and let ``m(x) ≥ 1`` be the number of
conflicting pairs in ``x``.  Then ``Y = 1_LoS(x) / m(x)`` has mean ``|LoS| / M``
(Karp–Luby–Madras), so ``P(LoS) = c · E[Y]`` with ``c = M / count`` known exactly — it
is ``E[m]`` over uniform configurations.  ``Z ~ Bernoulli(Y)`` (one more seeded draw) makes
the samples Bernoulli with mean ``μ = P(LoS) / c``: Clopper–Pearson applies unchanged, and a
relative precision on ``μ`` is the same relative precision on ``P(LoS)``.  It needs about
``c`` times the plain samples: used where ``c < 1``, plain Monte Carlo elsewhere.

The pairs are enumerated once per space (:math:`O(P^2·T)` for ``P`` plans of at most ``T``
edges, vectorised per origin pair): up to :data:`MAX_PAIRS` plan pairs (hex:5).
"""

from __future__ import annotations

import bisect
import functools
import random
from dataclasses import dataclass

import numpy as np

from models.navigation import nominal_path
from models.traffic import ConfigurationSpace

__all__ = ["PairSampler", "pair_sampler", "nominal_paths", "pair_conflict", "MAX_PAIRS", "refusal", "Kinds",
           "kinds_of", "conflicting_pairs"]

#: Plan pairs enumerated at most (about 40 s of numpy at this bound).
MAX_PAIRS = 30_000_000


def nominal_paths(lattice, plans) -> np.ndarray:
    """``(P, T+1)`` vertices of each plan's free flight (SPEC §4), ``-1`` after it lands."""
    rows = [nominal_path(lattice, p.origin, p.destination) for p in plans]
    T = max(len(r) for r in rows)
    out = np.full((len(rows), T + 2), -1, dtype=np.int64)  # two more columns: second moves past the end
    for k, r in enumerate(rows):
        out[k, : len(r)] = r
    return out


def _conflicts(A: np.ndarray, B: np.ndarray, kinds: "Kinds") -> np.ndarray:
    """``(len(A), len(B))``: whether the nominal paths conflict (a superset of the give-way conditions).

    At every step ``t`` both are airborne (their position at ``t`` is not the destination
    yet): the same vertex at ``t+1`` or a swap; with ``kinds.following`` also one entering
    the other's vertex; with ``kinds.second`` the same at ``t+2`` (second nominal moves).
    """
    a, b = A[:, None, :], B[None, :, :]
    T = A.shape[1] - 2
    airborne_a = A[:, 1:] != -1  # not landed at t: a next position exists
    airborne_b = B[:, 1:] != -1
    hit = np.zeros((A.shape[0], B.shape[0]), dtype=bool)
    for t in range(T):
        both = airborne_a[:, None, t] & airborne_b[None, :, t]
        if not both.any():
            break
        for u in (t + 1, t + 2) if kinds.second else (t + 1,):
            au, bu, ap, bp = a[:, :, u], b[:, :, u], a[:, :, u - 1], b[:, :, u - 1]
            valid = (au != -1) & (bu != -1) if u == t + 2 else True
            c = (au == bu) | ((au == bp) & (bu == ap))
            if kinds.following:
                c |= (au == bp) | (bu == ap)
            hit |= both & c & valid
    return hit


@dataclass(frozen=True)
class Kinds:
    """Which nominal relations make a pair give way under a resolver (all add to the vertex/swap conflicts)."""

    second: bool = False  # lookahead = 2: second nominal moves
    following: bool = False  # following = "give_way" (SPEC §5's no-following option)


def kinds_of(resolver) -> Kinds:
    """The :class:`Kinds` of ``resolver``'s give-way conditions (the implicit rules' options)."""
    rules = getattr(resolver, "rules", None)
    if rules is None or resolver.name != "implicit":
        return Kinds()
    return Kinds(second=rules.lookahead == 2, following=rules.following != "legal")


def pair_conflict(paths: np.ndarray, i: int, j: int, kinds: Kinds = Kinds()) -> bool:
    """Whether plans ``i`` and ``j`` (rows of ``paths``) conflict."""
    return bool(_conflicts(paths[i : i + 1], paths[j : j + 1], kinds)[0, 0])


def refusal(*, resolver, space, disturbance, min_distance) -> str | None:
    """Why the importance sampler does not apply (plain Monte Carlo then), else ``None``."""
    from resolvers.collaborative import CollaborativeGreedyResolver, CollaborativeResolver
    from resolvers.implicit import ImplicitResolver

    if disturbance is not None:
        return "a disturbance can make nominally conflict-free configurations lose separation"
    if min_distance is not None:
        return "the min-distance rule is not a pairwise lattice conflict"
    if type(resolver) not in (ImplicitResolver, CollaborativeResolver, CollaborativeGreedyResolver):
        return f"the {resolver.name} resolver may leave its nominal paths without a conflict"
    pairs = len(space.plans) ** 2 // 2
    if pairs > MAX_PAIRS:
        return f"{pairs:,} plan pairs to enumerate, more than {MAX_PAIRS:,}"
    return None


def _symmetric(sizes: list[int], k: int) -> list[int]:
    """``e_0 .. e_k`` of ``Π (1 + s·z)`` over ``sizes`` (exact integers)."""
    e = [1] + [0] * k
    for s in sizes:
        for j in range(k, 0, -1):
            e[j] += s * e[j - 1]
    return e


def _without(e: list[int], s: int) -> list[int]:
    """The coefficients of ``E(z) / (1 + s·z)`` (exact: ``1 + s·z`` divides it)."""
    f = [0] * len(e)
    for j in range(len(e)):
        f[j] = e[j] - (s * f[j - 1] if j else 0)
    return f


@dataclass(frozen=True)
class PairSampler:
    """The exact weights of the conflicting plan pairs of one space, and the draw of ``(x, m(x))``."""

    space: object
    kinds: Kinds
    paths: np.ndarray
    origin_pairs: tuple[tuple[int, int], ...]  # (group g, group h), g < h, with a conflicting pair
    pair_lists: tuple[np.ndarray, ...]  # per origin pair: (k, 2) plan ids (i in g, j in h)
    cumulative: tuple[int, ...]  # cumulative weights c(g, h)·e_{N-2}(without g, h)
    total: int  # M
    keys: np.ndarray  # sorted i·P + j of every conflicting pair (i < j): m(x) by search
    others: object  # the space of N − 2 aircraft (None for N = 2)

    @property
    def mean_conflicts(self) -> float:
        """``c = M / count = E[m(x)]`` over uniform configurations."""
        return self.total / self.space.count

    def draw(self, rng: random.Random) -> tuple[list[int], int]:
        """Plan ids (canonical order) of ``x`` drawn with probability ``m(x) / M``, and ``m(x)``.

        ``π = (i, j)`` with probability ``w_π / M``; the other ``N − 2`` plans uniform among the
        completions avoiding ``π``'s origins: a uniform configuration of ``N − 2`` aircraft of the
        whole space, drawn again while it uses one of those origins (exact rejection).
        """
        space = self.space
        u = rng.randrange(self.total)
        at = bisect.bisect_right(self.cumulative, u)
        g, h = self.origin_pairs[at]
        pairs = self.pair_lists[at]
        i, j = (int(x) for x in pairs[rng.randrange(len(pairs))])
        rest: list[int] = []
        if self.others is not None:
            group = space.group_of
            while True:
                rest = self.others.plan_ids(rng.randrange(self.others.count))
                if all(group[x] != g and group[x] != h for x in rest):
                    break
        ids = sorted([i, j, *rest])
        return ids, conflicting_pairs(self, ids)


_BUILT: dict[int, PairSampler] = {}


def pair_sampler(space, resolver) -> PairSampler:
    """The :class:`PairSampler` of ``space`` under ``resolver`` (built once; :math:`O(P^2·T)`)."""
    kinds = kinds_of(resolver)
    key = (id(space), kinds)
    if key in _BUILT and _BUILT[key].space is space:
        return _BUILT[key]
    paths = nominal_paths(space.lattice, space.plans)
    starts = space.group_starts
    sizes = [len(g) for g in space.groups]
    e = _symmetric(sizes, space.n)
    origin_pairs, lists, cumulative = [], [], []
    total = 0
    G = len(sizes)
    for g in range(G):
        eg = _without(e, sizes[g])
        A = paths[starts[g] : starts[g] + sizes[g]]
        for h in range(g + 1, G):
            B = paths[starts[h] : starts[h] + sizes[h]]
            hit = np.argwhere(_conflicts(A, B, kinds))
            if not len(hit):
                continue
            w = len(hit) * _without(eg, sizes[h])[space.n - 2] if space.n >= 2 else 0
            if not w:
                continue
            total += w
            origin_pairs.append((g, h))
            lists.append(np.column_stack([hit[:, 0] + starts[g], hit[:, 1] + starts[h]]).astype(np.int32))
            cumulative.append(total)
    P = len(space.plans)
    keys = np.sort(np.concatenate([x[:, 0].astype(np.int64) * P + x[:, 1] for x in lists])) if lists else \
        np.zeros(0, np.int64)
    others = ConfigurationSpace(space.lattice, space.n - 2, min_len=space.min_len) if space.n > 2 else None
    built = PairSampler(space, kinds, paths, tuple(origin_pairs), tuple(lists), tuple(cumulative), total, keys, others)
    _BUILT.clear()
    _BUILT[key] = built
    return built


def conflicting_pairs(sampler: PairSampler, ids) -> int:
    """``m(x)``: the conflicting pairs among the plans ``ids`` (ascending) of a configuration."""
    if not len(sampler.keys):
        return 0
    ids = np.asarray(ids, dtype=np.int64)
    a, b = _upper(len(ids))
    want = ids[a] * len(sampler.space.plans) + ids[b]
    where = np.searchsorted(sampler.keys, want)
    where[where == len(sampler.keys)] = 0
    return int((sampler.keys[where] == want).sum())


@functools.lru_cache(maxsize=8)
def _upper(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The index pairs ``(a, b)``, ``a < b < n`` (``np.triu_indices`` costs 0.15 ms a call)."""
    return np.triu_indices(n, 1)
