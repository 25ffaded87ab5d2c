"""Flight plans and traffic configurations in canonical order (SPEC §2).

A configuration of ``N`` aircraft is a set of ``N`` flight plans with pairwise distinct
origins.  Plans are sorted by ``(origin id, destination id)``; configurations are ordered
as ``itertools.combinations`` over that sorted list, keeping those with distinct origins.
Because plans that share an origin are contiguous in the sorted list, the configurations
are exactly "pick N distinct origin groups in increasing order, one plan from each", which
lets us count, enumerate and *unrank* without ever touching the rejected combinations.
"""

from __future__ import annotations

import bisect
import random
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Iterator, Sequence

if TYPE_CHECKING:
    import numpy as np

from .errors import ConfigurationError
from .lattice import Lattice

__all__ = ["FlightPlan", "Configuration", "ConfigurationSpace", "flight_plans", "SAMPLE_RANGE_LIMIT"]

#: From this many configurations on, ``len(range(count))`` overflows a C ``ssize_t`` and
#: :meth:`ConfigurationSpace.sample_indices` draws by ``randrange`` instead (SPEC §2).
SAMPLE_RANGE_LIMIT = 1 << 63


@dataclass(frozen=True, order=True)
class FlightPlan:
    """``origin → destination`` as vertex ids; ordering is the canonical one."""

    origin: int
    destination: int


@dataclass(frozen=True)
class Configuration:
    """``N`` flight plans in canonical order; aircraft ``k`` flies ``plans[k]``.

    ``index`` is the configuration's position in the canonical enumeration of its
    :class:`ConfigurationSpace`, or ``None`` for a configuration built by hand.
    """

    plans: tuple[FlightPlan, ...]
    index: int | None = None

    def __post_init__(self) -> None:
        origins = [p.origin for p in self.plans]
        if len(set(origins)) != len(origins):
            raise ConfigurationError("two aircraft of a configuration share an origin")

    @property
    def n(self) -> int:
        return len(self.plans)

    # Cached: the simulator reads the destinations at every step of every run (they were
    # 7 % of simulating hex:2 at N = 3).  Not fields, so equality and hashing ignore them.
    @cached_property
    def origins(self) -> tuple[int, ...]:
        return tuple(p.origin for p in self.plans)

    @cached_property
    def destinations(self) -> tuple[int, ...]:
        return tuple(p.destination for p in self.plans)

    @classmethod
    def from_coords(
        cls, lattice: Lattice, pairs: Sequence[tuple[Sequence[int], Sequence[int]]]
    ) -> "Configuration":
        """Build from ``[((q, r), (q, r)), ...]`` in the order given (not re-sorted).

        Hand-written scenarios keep the order (and hence the priorities) their author chose.
        """
        return cls(
            tuple(FlightPlan(lattice.vertex(*o), lattice.vertex(*d)) for o, d in pairs)
        )


def flight_plans(lattice: Lattice, min_len: int) -> tuple[FlightPlan, ...]:
    """Every plan with ``dist(origin, destination) ≥ min_len``, in canonical order.

    Complexity :math:`O(V^2)`.
    """
    if min_len < 1:
        raise ConfigurationError(f"minimum plan length must be ≥ 1, got {min_len}")
    n = lattice.size
    return tuple(
        FlightPlan(o, d) for o in range(n) for d in range(n) if lattice.dist(o, d) >= min_len
    )


class ConfigurationSpace:
    """All configurations of ``n`` aircraft on ``lattice`` with plans of length ≥ ``min_len``.

    Iterating yields them in canonical order with their ``index`` set.  ``len()`` and
    :meth:`unrank` are computed from group sizes (dynamic programming over origin
    groups), so sampling a huge space costs nothing per unsampled configuration.

    Raises
    ------
    ConfigurationError
        If ``n < 1`` or the lattice has fewer than ``n`` origins with a plan.
    """

    def __init__(self, lattice: Lattice, n: int, *, min_len: int = 4) -> None:
        self.lattice = lattice
        self.n = n
        self.min_len = min_len
        self.plans = flight_plans(lattice, min_len)
        groups: dict[int, list[FlightPlan]] = {}
        for p in self.plans:
            groups.setdefault(p.origin, []).append(p)
        self.groups: tuple[tuple[FlightPlan, ...], ...] = tuple(tuple(g) for g in groups.values())
        if n < 1:
            raise ConfigurationError(f"N must be ≥ 1, got {n}")
        if n > len(self.groups):
            raise ConfigurationError(
                f"N={n} is larger than lattice {lattice.spec} allows: only "
                f"{len(self.groups)} vertices have a plan of length ≥ {min_len}"
            )

    @cached_property
    def _completions(self) -> list[list[int]]:
        # ways[k][g]: configurations of k more aircraft drawn from groups g, g+1, ...
        G = len(self.groups)
        ways = [[0] * (G + 1) for _ in range(self.n + 1)]
        for g in range(G + 1):
            ways[0][g] = 1
        for k in range(1, self.n + 1):
            for g in range(G - 1, -1, -1):
                ways[k][g] = ways[k][g + 1] + len(self.groups[g]) * ways[k - 1][g + 1]
        return ways

    @property
    def completions(self) -> list[list[int]]:
        """``ways[k][g]``: configurations of ``k`` more aircraft drawn from groups ``g, g+1, ...``
        (the ranking table; the compiled kernel unranks with it)."""
        return self._completions

    def __len__(self) -> int:
        # Python's len() stops at 2**63 - 1 (OverflowError beyond): use :attr:`count` there.
        return self.count

    @property
    def count(self) -> int:
        """The number of configurations, an exact integer of any size (``len()`` overflows
        from 2⁶³ on)."""
        return self._completions[self.n][0]

    def __iter__(self) -> Iterator[Configuration]:
        groups = self.groups
        G = len(groups)
        n = self.n
        chosen: list[FlightPlan] = []
        index = 0

        def rec(g0: int, k: int) -> Iterator[Configuration]:
            nonlocal index
            if k == 0:
                yield Configuration(tuple(chosen), index)
                index += 1
                return
            for g in range(g0, G - k + 1):
                for plan in groups[g]:
                    chosen.append(plan)
                    yield from rec(g + 1, k - 1)
                    chosen.pop()

        return rec(0, n)

    def arrays(self, indices: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(origins, destinations)`` as ``(C, n)`` int arrays of vertex ids, canonical order.

        ``indices=None`` gives every configuration, built block by block (each block is a
        plan followed by every canonical completion from later origin groups), without a
        Python object per configuration; else the listed indices via :meth:`unrank`.
        The hot input of the vectorised explorer.  Memory :math:`O(C·n)`.
        """
        import numpy as np

        plan_o = np.array([p.origin for p in self.plans], dtype=np.int64)
        plan_d = np.array([p.destination for p in self.plans], dtype=np.int64)
        if indices is not None:
            idx = np.array([self.plan_ids(i) for i in indices], dtype=np.int64)
            idx = idx.reshape(len(indices), self.n)
        else:
            starts = []
            first = 0
            for group in self.groups:
                starts.append(first)
                first += len(group)
            G = len(self.groups)
            memo: dict[tuple[int, int], np.ndarray] = {}

            def rest(g: int, k: int) -> np.ndarray:
                # Plan indices of every completion of k aircraft from groups g, g+1, ...
                if k == 0:
                    return np.zeros((1, 0), dtype=np.int64)
                if (g, k) not in memo:
                    blocks = []
                    for g2 in range(g, G - k + 1):
                        tail = rest(g2 + 1, k - 1)
                        for p in range(starts[g2], starts[g2] + len(self.groups[g2])):
                            blocks.append(np.column_stack([np.full(len(tail), p, dtype=np.int64), tail]))
                    memo[g, k] = np.concatenate(blocks) if blocks else np.zeros((0, k), dtype=np.int64)
                return memo[g, k]

            idx = rest(0, self.n)
        return plan_o[idx], plan_d[idx]

    def unrank(self, index: int) -> Configuration:
        r"""The configuration at canonical position ``index``.  Complexity :math:`O(N·\log G)`."""
        return Configuration(tuple(self.plans[p] for p in self.plan_ids(index)), index)

    def rank(self, plans: Sequence[FlightPlan]) -> int:
        """The canonical index of a configuration given by its plans (inverse of
        :meth:`unrank`).  Complexity :math:`O(N·G)`.

        Raises
        ------
        ConfigurationError
            If the plans are not ``n`` plans of this space in canonical order.
        """
        plans = tuple(plans)
        where = {plan: (g, i) for g, group in enumerate(self.groups) for i, plan in enumerate(group)}
        if len(plans) != self.n or any(p not in where for p in plans) or list(plans) != sorted(plans):
            raise ConfigurationError(f"{plans} is not a configuration of this space in canonical order")
        ways = self._completions
        index, g = 0, 0
        for k, plan in zip(range(self.n, 0, -1), plans):
            gc, i = where[plan]
            if gc < g:
                raise ConfigurationError("two plans of a configuration share an origin")
            index += sum(len(self.groups[x]) * ways[k - 1][x + 1] for x in range(g, gc))
            index += i * ways[k - 1][gc + 1]
            g = gc + 1
        return index

    def plan_ids(self, index: int) -> list[int]:
        r"""Positions in :attr:`plans` of configuration ``index``'s plans, canonical order.

        :meth:`unrank` without building the configuration: exact integers whatever the size
        of the space (the compiled kernel's input for spaces beyond its 64-bit indices).
        Complexity :math:`O(N·\log G)` big-integer operations.
        """
        total = self.count
        if not 0 <= index < total:
            raise ConfigurationError(f"configuration index {index} is out of range 0..{total - 1}")
        ways = self._completions
        negated = self._negated_completions
        starts = self.group_starts
        rest = index
        out: list[int] = []
        g = 0
        for k in range(self.n, 0, -1):
            # The next aircraft's group is the last g' >= g with ways[k][g] - ways[k][g'] <= rest
            # (the configurations whose next group is before g' come first): a bisection, since
            # ways[k][.] does not increase.  O(log G) comparisons instead of a walk over the groups.
            target = ways[k][g] - rest
            nxt = bisect.bisect_right(negated[k], -target, g) - 1
            rest -= ways[k][g] - ways[k][nxt]
            q, rest = divmod(rest, ways[k - 1][nxt + 1])
            out.append(starts[nxt] + q)
            g = nxt + 1
        return out

    @cached_property
    def _negated_completions(self) -> list[list[int]]:
        return [[-w for w in row] for row in self._completions]

    def index_of(self, plan_ids: Sequence[int]) -> int:
        """The canonical index of the configuration of plans ``plan_ids`` (positions in
        :attr:`plans`, ascending, distinct origins): :meth:`rank` without building the plans.
        Complexity :math:`O(N + G)` big-integer operations."""
        ways = self._completions
        starts = self.group_starts
        group = self.group_of
        index, g = 0, 0
        for k, pid in zip(range(self.n, 0, -1), plan_ids):
            gc = group[pid]
            row = ways[k - 1]
            for x in range(g, gc):
                index += len(self.groups[x]) * row[x + 1]
            index += (pid - starts[gc]) * row[gc + 1]
            g = gc + 1
        return index

    @cached_property
    def group_of(self) -> list[int]:
        """The origin group of each plan of :attr:`plans`."""
        return [g for g, group in enumerate(self.groups) for _ in group]

    @cached_property
    def group_starts(self) -> list[int]:
        """The position in :attr:`plans` of each origin group's first plan."""
        starts, first = [], 0
        for group in self.groups:
            starts.append(first)
            first += len(group)
        return starts

    def sample_indices(self, k: int, seed: int) -> list[int]:
        """``K`` distinct indices, ascending, reproducible by ``seed`` (SPEC §2).

        Below :data:`SAMPLE_RANGE_LIMIT` (2⁶³) configurations:
        ``sorted(random.Random(seed).sample(range(count), k))``, SPEC §2's rule.  At or beyond
        it (where ``len(range(count))`` overflows): the sorted list of the first ``k`` distinct
        values drawn one by one by ``random.Random(seed).randrange(count)``.  Exact integers.

        Raises
        ------
        ConfigurationError
            If ``k`` is not in ``1..count``.
        """
        total = self.count
        if not 1 <= k <= total:
            raise ConfigurationError(f"sample size must be in 1..{total}, got {k}")
        rng = random.Random(seed)
        if total < SAMPLE_RANGE_LIMIT:
            return sorted(rng.sample(range(total), k))
        seen: set[int] = set()
        while len(seen) < k:  # k <= the sample bound, far below count: few repeats
            seen.add(rng.randrange(total))
        return sorted(seen)

    def sample(self, k: int, seed: int) -> Iterator[Configuration]:
        """A reproducible sample of ``k`` configurations, in canonical order."""
        return (self.unrank(i) for i in self.sample_indices(k, seed))
