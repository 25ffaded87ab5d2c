"""The implicit resolver: DAA right-of-way rules with no communication (SPEC §5).

Every aircraft computes the same decision from what it sees (positions, headings,
destinations, the fixed priorities), so one function computes everybody's move.  The
rule table is :class:`~resolvers.rules.RightOfWay` data; nothing here hard-codes an angle.
"""

from __future__ import annotations

from dataclasses import dataclass

from models.dynamics import Policy, pair_conflict
from models.lattice import NO_VERTEX
from models.navigation import nav_table
from models.state import Moves, Scenario, State

from .base import Resolver
from .rules import DEFAULT_RULES, RightOfWay

__all__ = ["ImplicitResolver", "ImplicitDecision", "implicit_decision"]


@dataclass(frozen=True)
class ImplicitDecision:
    """Every intermediate of one implicit decision, per aircraft (``None`` if landed).

    ``conflicts`` lists the pairs ``(i, j)``, ``i < j``, whose nominal moves conflict;
    ``give_way`` is the set ``G``; ``first_order`` is ``m1``; ``moves`` the final moves.
    ``lookahead_conflicts`` (rules with ``lookahead = 2`` only) lists the pairs whose
    coming moves are free but whose second nominal moves conflict.
    """

    nominal: tuple[int | None, ...]
    conflicts: tuple[tuple[int, int], ...]
    give_way: frozenset[int]
    first_order: tuple[int | None, ...]
    moves: Moves
    lookahead_conflicts: tuple[tuple[int, int], ...] = ()


def implicit_decision(scenario: Scenario, state: State, rules: RightOfWay = DEFAULT_RULES) -> ImplicitDecision:
    """Decide everybody's move with the implicit rules.  Complexity :math:`O(N^2)`."""
    lat = scenario.lattice
    nav = nav_table(lat)
    nbrs = lat.neighbours
    V = lat.size
    dests = scenario.destinations
    prio = scenario.priorities
    pos = state.positions
    heads = state.headings
    n = len(pos)
    air = [k for k in range(n) if pos[k] is not None]

    nominal: list[int | None] = [None] * n
    target: list[int] = [NO_VERTEX] * n
    for k in air:
        a = nav[(pos[k] * 6 + heads[k]) * V + dests[k]]
        nominal[k] = a
        target[k] = nbrs[pos[k] * 6 + a]

    conflicts = []
    give: set[int] = set()
    for x, i in enumerate(air):
        for j in air[x + 1 :]:
            if pair_conflict(pos[i], target[i], pos[j], target[j]):
                conflicts.append((i, j))
                if rules.gives_way(nominal[i], nominal[j], heads[i]):
                    give.add(i)
                if rules.gives_way(nominal[j], nominal[i], heads[j]):
                    give.add(j)

    ahead = _second_step_conflicts(scenario, state, nominal, target, set(conflicts), rules, give) if rules.lookahead > 1 else ()

    m1: list[int | None] = list(nominal)
    m1_target = list(target)
    for k in give:
        m1[k] = (nominal[k] + rules.give_way_turn) % 6
        m1_target[k] = nbrs[pos[k] * 6 + m1[k]]

    def clashes(i: int, u: int, judges) -> bool:
        return any(pair_conflict(pos[i], u, pos[j], m1_target[j]) for j in judges)

    final: list[int | None] = list(m1)
    for i in sorted(give):
        others = [j for j in air if j != i]
        binding = [j for j in others if j not in give or prio[j] < prio[i]]
        if m1_target[i] != NO_VERTEX and not clashes(i, m1_target[i], binding):
            continue
        a = nominal[i]
        for steps in rules.rechoice:
            d = (a + steps) % 6
            u = nbrs[pos[i] * 6 + d]
            if u != NO_VERTEX and not clashes(i, u, others):
                final[i] = d
                break
        else:
            if m1_target[i] == NO_VERTEX:
                final[i] = next(
                    (a + s) % 6 for s in rules.fallback if nbrs[pos[i] * 6 + (a + s) % 6] != NO_VERTEX
                )
    return ImplicitDecision(
        nominal=tuple(nominal),
        conflicts=tuple(conflicts),
        give_way=frozenset(give),
        first_order=tuple(m1),
        moves=tuple(final),
        lookahead_conflicts=ahead,
    )


def _second_step_conflicts(
    scenario: Scenario,
    state: State,
    nominal: list[int | None],
    target: list[int],
    now: set[tuple[int, int]],
    rules: RightOfWay,
    give: set[int],
) -> tuple[tuple[int, int], ...]:
    """Pairs not in conflict ``now`` whose second nominal moves conflict; adds to ``give``.

    Each aircraft's second move is its nominal move from ``target`` with heading
    ``nominal`` (an aircraft whose target is its destination lands and has none).  The
    table is read at the angle of the second moves, the head-on reference being the
    second move (``"nominal"``) or the first one, its heading by then (``"heading"``).
    Complexity :math:`O(N^2)`.
    """
    lat = scenario.lattice
    nav = nav_table(lat)
    nbrs = lat.neighbours
    V = lat.size
    dests = scenario.destinations
    second: dict[int, tuple[int, int]] = {}
    for k, a in enumerate(nominal):
        if a is not None and target[k] != dests[k]:
            b = nav[(target[k] * 6 + a) * V + dests[k]]
            second[k] = (b, nbrs[target[k] * 6 + b])
    out = []
    ids = sorted(second)
    for x, i in enumerate(ids):
        for j in ids[x + 1 :]:
            if (i, j) in now:
                continue
            (b_i, u_i), (b_j, u_j) = second[i], second[j]
            if pair_conflict(target[i], u_i, target[j], u_j):
                out.append((i, j))
                if rules.gives_way(b_i, b_j, nominal[i]):
                    give.add(i)
                if rules.gives_way(b_j, b_i, nominal[j]):
                    give.add(j)
    return tuple(out)


class ImplicitResolver(Resolver):
    """DAA right-of-way rules (SPEC §5), parameterised by a :class:`RightOfWay` table."""

    name = "implicit"
    #: The decision reads only airborne (position, heading, destination) and relative
    #: priorities, so the explorer may share states between configurations.
    canonical_states = True

    def __init__(self, *, rules: RightOfWay = DEFAULT_RULES) -> None:
        self.rules = rules

    def batch(self, lattice):
        """The vectorised decision for the explorer's fast path, or ``None`` if unsupported.

        :class:`~resolvers.implicit_batch.ImplicitBatch` implements one-step conflicts only.
        """
        if self.rules.lookahead != 1:
            return None
        from .implicit_batch import ImplicitBatch  # numpy only when the fast path is used

        return ImplicitBatch(lattice, self.rules)

    def decide(self, scenario: Scenario, state: State) -> Moves:
        return implicit_decision(scenario, state, self.rules).moves

    def policy(self, scenario: Scenario) -> Policy:
        rules = self.rules
        return lambda state: implicit_decision(scenario, state, rules).moves

    def describe(self) -> dict:
        return self.rules.to_dict()
