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
from models.state import HOLD, Moves, Scenario, State

from .base import Resolver
from .rules import DEFAULT_RULES, FOLLOW_GIVE_WAY, HOLD_GIVE_WAY, HOLD_NEVER, RightOfWay

__all__ = [
    "ImplicitResolver",
    "ImplicitDecision",
    "implicit_decision",
    "ConflictSeen",
    "MoveTried",
    "ImplicitRecord",
    "implicit_records",
    "OUTCOMES",
]

#: How an aircraft's move came about (``ImplicitRecord.outcome``): no conflict; conflicts
#: but stands on; gives way with the first-order move; a re-choice; every re-choice
#: blocked, the give-way move kept; the give-way move leaves the lattice, the fallback;
#: every re-choice blocked, a hold (``hold = "fallback"`` or ``"give_way"``, SPEC §11).
OUTCOMES = ("nominal", "stand_on", "give_way", "rechoice", "kept", "fallback", "hold")


def _reach(nbrs, p: int, d: int) -> int:
    """The vertex move ``d`` from ``p`` reaches: ``p`` itself for a hold (SPEC §11)."""
    return p if d == HOLD else nbrs[p * 6 + d]


@dataclass(frozen=True)
class ImplicitDecision:
    """Every intermediate of one implicit decision, per aircraft (``None`` if landed).

    ``conflicts`` lists the pairs ``(i, j)``, ``i < j``, whose nominal moves conflict;
    ``give_way`` is the set ``G``; ``first_order`` is ``m1``; ``moves`` the final moves.
    ``lookahead_conflicts`` (rules with ``lookahead = 2`` only) lists the pairs whose
    coming moves are free but whose second nominal moves conflict.  ``followings``
    (rules with ``following = "give_way"`` only) lists the pairs ``(i, j)`` where ``i``'s
    nominal move enters ``j``'s vertex and they do not swap: ``i`` gives way.
    """

    nominal: tuple[int | None, ...]
    conflicts: tuple[tuple[int, int], ...]
    give_way: frozenset[int]
    first_order: tuple[int | None, ...]
    moves: Moves
    lookahead_conflicts: tuple[tuple[int, int], ...] = ()
    followings: tuple[tuple[int, int], ...] = ()


def _followings(pos, target, air, conflicts) -> tuple[tuple[int, int], ...]:
    """``(follower, leader)`` pairs: the follower's nominal move enters the leader's vertex
    (SPEC §5, "no following"); a swap is a conflict already and is left out."""
    swaps = set(conflicts)
    out = []
    for i in air:
        for j in air:
            if j != i and target[i] == pos[j] and (min(i, j), max(i, j)) not in swaps:
                out.append((i, j))
    return tuple(out)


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
    no_follow = rules.following == FOLLOW_GIVE_WAY
    followings = _followings(pos, target, air, conflicts) if no_follow else ()
    give.update(i for i, _ in followings)
    # With no following, a give-way candidate that enters a vertex occupied now is blocked
    # (a hold enters none: its own vertex is not another's).
    occupied = frozenset(pos[k] for k in air) if no_follow else frozenset()
    hold = rules.hold

    m1: list[int | None] = list(nominal)
    m1_target = list(target)
    for k in give:
        # hold = "give_way": the first-order move is a hold, its target the own vertex (§11).
        m1[k] = HOLD if hold == HOLD_GIVE_WAY else (nominal[k] + rules.give_way_turn) % 6
        m1_target[k] = _reach(nbrs, pos[k], m1[k])

    def clashes(i: int, u: int, judges) -> bool:
        return (u != pos[i] and u in occupied) or any(pair_conflict(pos[i], u, pos[j], m1_target[j]) for j in judges)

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
            if hold != HOLD_NEVER:  # no free re-choice: hold, neither m1 nor the fallback list (§11)
                final[i] = HOLD
            elif m1_target[i] == NO_VERTEX:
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
        followings=followings,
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


# -- decision records (explanations; the moves are implicit_decision's) -----------------
@dataclass(frozen=True)
class ConflictSeen:
    """One conflict as aircraft ``i`` reads it.

    ``kind`` is the conflict of the two nominal moves (``"vertex"`` or ``"edge"``);
    ``kind`` is ``"follow"`` for a following conflict (``following = "give_way"``: ownship's
    nominal move enters ``other``'s vertex; ``action`` is then ``"follow"``, ownship gives way);
    ``theta`` the angle of conflict in degrees (the intruder's nominal direction relative
    to ownship's, counter-clockwise); ``action`` the table's entry at ``theta``;
    ``head_on_reference``/``head_on_direction`` the direction read by the head-on rule
    (``None`` unless ``action == "head_on"``).  ``lookahead``: a conflict of the second
    nominal moves (rules with ``lookahead = 2``), judged at their angle.
    """

    other: int
    kind: str
    theta: int
    action: str
    gives_way: bool
    head_on_reference: str | None = None
    head_on_direction: int | None = None
    lookahead: bool = False


@dataclass(frozen=True)
class MoveTried:
    """A candidate move of a give-way aircraft and what blocked it.

    ``role`` is ``"give_way"`` (the first-order move), ``"rechoice"`` or ``"fallback"``;
    ``turn`` is in 60° steps from the nominal direction (negative = right); ``target``
    the vertex reached (:data:`~models.lattice.NO_VERTEX`: it leaves the lattice).
    ``blocked_by`` lists ``(aircraft, "vertex" | "edge")``: the first-order moves it
    conflicts with, among the aircraft the rule judges it against (stand-on or
    higher-priority aircraft for the give-way move, everyone for a re-choice; for the
    fallback, which nothing blocks, the conflicts it is flown into).
    """

    role: str
    turn: int
    direction: int
    target: int
    blocked_by: tuple[tuple[int, str], ...]
    chosen: bool


@dataclass(frozen=True)
class ImplicitRecord:
    """Why one airborne aircraft makes its move (:func:`implicit_records`)."""

    aircraft: int
    position: int
    heading: int
    nominal: int
    conflicts: tuple[ConflictSeen, ...]
    gives_way: bool
    first_order: int
    tried: tuple[MoveTried, ...]
    outcome: str
    move: int

    def to_json(self, lattice) -> dict:
        """The trace form (``decisions[t].aircraft[k]``): coordinates, directions 0..5, degrees."""
        def xy(v: int) -> list[int] | None:
            return None if v == NO_VERTEX else list(lattice.coords[v])

        conflicts = []
        for c in self.conflicts:
            doc = {"with": c.other, "kind": c.kind, "theta": c.theta, "action": c.action, "gives_way": c.gives_way}
            if c.head_on_reference is not None:
                doc["head_on"] = {"reference": c.head_on_reference, "direction": c.head_on_direction}
            if c.lookahead:
                doc["lookahead"] = True
            conflicts.append(doc)
        return {
            "at": xy(self.position),
            "heading": self.heading,
            "nominal": self.nominal,
            "conflicts": conflicts,
            "gives_way": self.gives_way,
            "first_order": self.first_order,
            "tried": [
                {"role": m.role, "turn": 60 * m.turn, "direction": m.direction, "to": xy(m.target),
                 "blocked_by": [{"aircraft": j, "kind": kind} for j, kind in m.blocked_by], "chosen": m.chosen}
                for m in self.tried
            ],
            "outcome": self.outcome,
            "move": self.move,
        }


def _seen(rules: RightOfWay, i: int, j: int, kind: str, a_i: int, a_j: int, h_i: int, *, lookahead: bool) -> ConflictSeen:
    steps = (a_j - a_i) % 6
    action = rules.action(steps)
    ref = direction = None
    if action == "head_on":
        ref = rules.head_on_reference
        direction = a_i if ref == "nominal" or h_i is None else h_i
    return ConflictSeen(j, kind, 60 * steps, action, rules.gives_way(a_i, a_j, h_i), ref, direction, lookahead)


def implicit_records(
    scenario: Scenario, state: State, rules: RightOfWay = DEFAULT_RULES
) -> tuple[ImplicitRecord | None, ...]:
    """Every airborne aircraft's decision, step by step of SPEC §5 (``None`` if landed).

    The moves are those of :func:`implicit_decision` (the record is derived from its
    result and checked against it: a disagreement raises ``RuntimeError``); what is added
    is *why*: the angle and the table's entry for each conflict, and for a give-way
    aircraft every candidate tried with the aircraft (or the lattice edge) that blocked
    it.  Complexity :math:`O(N^2)`.
    """
    dec = implicit_decision(scenario, state, rules)
    lat = scenario.lattice
    nbrs = lat.neighbours
    prio = scenario.priorities
    pos, heads = state.positions, state.headings
    n = len(pos)
    air = [k for k in range(n) if pos[k] is not None]
    nominal = dec.nominal
    target = {k: nbrs[pos[k] * 6 + nominal[k]] for k in air}
    m1_target = {k: _reach(nbrs, pos[k], dec.first_order[k]) for k in air}
    seen: dict[int, list[ConflictSeen]] = {k: [] for k in air}
    for i, j in dec.conflicts:
        kind = pair_conflict(pos[i], target[i], pos[j], target[j])
        seen[i].append(_seen(rules, i, j, kind, nominal[i], nominal[j], heads[i], lookahead=False))
        seen[j].append(_seen(rules, j, i, kind, nominal[j], nominal[i], heads[j], lookahead=False))
    if dec.lookahead_conflicts:
        second = _second_moves(scenario, nominal, target)
        for i, j in dec.lookahead_conflicts:
            (b_i, u_i), (b_j, u_j) = second[i], second[j]
            kind = pair_conflict(target[i], u_i, target[j], u_j)
            seen[i].append(_seen(rules, i, j, kind, b_i, b_j, nominal[i], lookahead=True))
            seen[j].append(_seen(rules, j, i, kind, b_j, b_i, nominal[j], lookahead=True))

    for i, j in dec.followings:
        steps = (nominal[j] - nominal[i]) % 6
        seen[i].append(ConflictSeen(j, "follow", 60 * steps, "follow", True))

    def blockers(i: int, u: int, judges) -> tuple[tuple[int, str], ...]:
        if u == NO_VERTEX:
            return ()
        out = []
        for j in judges:
            kind = pair_conflict(pos[i], u, pos[j], m1_target[j])
            if kind is not None:
                out.append((j, kind))
        if (dec.followings or rules.following == FOLLOW_GIVE_WAY) and u != pos[i]:
            # No following: entering any airborne aircraft's vertex blocks (SPEC §5).
            out.extend((j, "follow") for j in air if j != i and pos[j] == u)
        return tuple(out)

    records: list[ImplicitRecord | None] = [None] * n
    for i in air:
        a = nominal[i]
        tried: list[MoveTried] = []
        if i not in dec.give_way:
            outcome = "stand_on" if seen[i] else "nominal"
            move = a
        else:
            others = [j for j in air if j != i]
            binding = [j for j in others if j not in dec.give_way or prio[j] < prio[i]]
            m1 = dec.first_order[i]
            blocked = blockers(i, m1_target[i], binding)
            free = m1_target[i] != NO_VERTEX and not blocked
            turn = 0 if m1 == HOLD else rules.give_way_turn  # hold = "give_way": m1 is a hold (§11)
            tried.append(MoveTried("give_way", turn, m1, m1_target[i], blocked, free))
            outcome, move = "give_way", m1
            if not free:
                outcome = None
                for s in rules.rechoice:
                    d = (a + s) % 6
                    u = nbrs[pos[i] * 6 + d]
                    blocked = blockers(i, u, others)
                    ok = u != NO_VERTEX and not blocked
                    tried.append(MoveTried("rechoice", s, d, u, blocked, ok))
                    if ok:
                        outcome, move = "rechoice", d
                        break
                if outcome is None and rules.hold != HOLD_NEVER:
                    outcome, move = "hold", HOLD
                elif outcome is None and m1_target[i] != NO_VERTEX:
                    outcome, move = "kept", m1
                elif outcome is None:
                    for s in rules.fallback:
                        d = (a + s) % 6
                        u = nbrs[pos[i] * 6 + d]
                        tried.append(MoveTried("fallback", s, d, u, blockers(i, u, others), u != NO_VERTEX))
                        if u != NO_VERTEX:
                            outcome, move = "fallback", d
                            break
        if move != dec.moves[i]:
            raise RuntimeError(f"decision record of aircraft {i} disagrees with the implicit resolver")
        records[i] = ImplicitRecord(
            i, pos[i], heads[i], a, tuple(seen[i]), i in dec.give_way, dec.first_order[i], tuple(tried), outcome, move
        )
    return tuple(records)


def _second_moves(scenario: Scenario, nominal, target) -> dict[int, tuple[int, int]]:
    """Each aircraft's second nominal move ``(direction, vertex)`` (as in :func:`_second_step_conflicts`)."""
    lat = scenario.lattice
    nav = nav_table(lat)
    V = lat.size
    dests = scenario.destinations
    out = {}
    for k, a in enumerate(nominal):
        if a is not None and target[k] != dests[k]:
            b = nav[(target[k] * 6 + a) * V + dests[k]]
            out[k] = (b, lat.neighbours[target[k] * 6 + b])
    return out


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

        :class:`~resolvers.implicit_batch.ImplicitBatch` implements ``lookahead`` 1 and 2,
        with following legal and no holds only (SPEC §11: the explorer's generic path runs holds).
        """
        if self.rules.following != "legal" or self.rules.hold != HOLD_NEVER:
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

    def decision_recorder(self, scenario: Scenario):
        """``state -> {"round": None, "aircraft": [record | None, ...]}`` (trace form).

        The records explain :meth:`policy`'s moves (see :func:`implicit_records`).
        """
        rules, lat = self.rules, scenario.lattice

        def record(state: State) -> dict:
            recs = implicit_records(scenario, state, rules)
            return {"round": None, "aircraft": [None if r is None else r.to_json(lat) for r in recs]}

        return record
