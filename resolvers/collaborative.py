"""The collaborative resolver: one negotiation round per step (SPEC §6).

Every aircraft ranks its in-lattice moves by (distance to its destination after the move,
turn from its nominal direction, right before left); the round allocates next-step
resources (the vertex reached and the edge flown) in the agreed priority order.

* ``collaborative``: the lexicographically best conflict-free joint move — aircraft claim
  in priority order and an aircraft left with no free option makes the one above it
  concede to its next free option (chronological backtracking).  Because the claims are
  tried in rank order, depth first, the first complete allocation found *is* the
  lexicographic minimum of the rank vector taken in priority order.
* ``holds`` (SPEC §11, either resolver): a hold is every aircraft's last option; its
  resources are its own vertex and no edge, so it collides with a claim entering that
  vertex (:func:`pair_conflict` with the vertex as the target) and with nothing else.
* ``collaborative-greedy``: the same round without backtracking — plain serial
  allocation, an aircraft with no free option keeping its first option.  It is also
  the fallback of ``collaborative`` when no conflict-free joint move exists; the
  decision records that it fell back, and the dynamics then record the loss of
  separation.

Collisions are :func:`models.dynamics.pair_conflict` (same vertex, or a swap; the same
edge in the same direction needs the same start vertex, which two airborne aircraft
never share).
"""

from __future__ import annotations

from dataclasses import dataclass

from models.dynamics import Policy, pair_conflict
from models.lattice import NO_VERTEX, Lattice
from models.navigation import nav_table, turn_key
from models.state import HOLD, Moves, Scenario, State

from .base import Resolver

__all__ = [
    "CollaborativeDecision",
    "ranked_options",
    "collaborative_decision",
    "CollaborativeResolver",
    "CollaborativeGreedyResolver",
    "collaborative_record",
]

#: Events kept per round in a decision record (the depth-first search is 6^N at worst).
MAX_EVENTS = 200

#: One option: (direction, vertex reached).
Option = tuple[int, int]


@dataclass(frozen=True)
class CollaborativeDecision:
    """The result of one negotiation round, per aircraft (``None`` if landed).

    ``ranks[k]`` is the rank (0 = nominal) of the option aircraft ``k`` got;
    ``conflict_free`` says whether the joint move has no colliding pair; ``fallback`` is
    true when the round with backtracking found no conflict-free joint move and used
    serial allocation instead; ``claims`` counts option claims tried (the work done).
    """

    options: tuple[tuple[Option, ...] | None, ...]
    ranks: tuple[int | None, ...]
    moves: Moves
    conflict_free: bool
    fallback: bool
    claims: int


def ranked_options(lattice: Lattice, p: int, nominal: int, dest: int) -> tuple[Option, ...]:
    """In-lattice moves from ``p`` ranked by (distance to ``dest`` after, turn from ``nominal``).

    The turn key is :func:`models.navigation.turn_key` (magnitude, right before left), so
    the nominal move is first.  Memoised per lattice; :math:`O(1)` after the first call.
    """
    table = lattice.cache.setdefault("collaborative_options", {})
    key = (p * 6 + nominal) * lattice.size + dest
    opts = table.get(key)
    if opts is None:
        nbrs = lattice.neighbours
        cands = [(d, nbrs[p * 6 + d]) for d in range(6) if nbrs[p * 6 + d] != NO_VERTEX]
        cands.sort(key=lambda du: (lattice.dist(du[1], dest), turn_key(nominal, du[0])))
        opts = table[key] = tuple(cands)
    return opts


def _collides(p: int, u: int, pos: list[int], claimed: list[int], others: list[int]) -> bool:
    return any(pair_conflict(p, u, pos[j], claimed[j]) for j in others)


def _serial(
    order: list[int], pos: list[int], opts: dict[int, tuple[Option, ...]], log: list | None = None
) -> tuple[dict[int, int], int]:
    """Serial allocation in ``order``; no free option keeps the first.  Returns (ranks, claims).

    ``log``, when given, receives the round's events (:func:`_log_claim`); it never
    changes the allocation.
    """
    claimed = [NO_VERTEX] * len(pos)
    done: list[int] = []
    ranks: dict[int, int] = {}
    claims = 0
    for k in order:
        rank = 0
        found = False
        for r, (_, u) in enumerate(opts[k]):
            claims += 1
            if not _collides(pos[k], u, pos, claimed, done):
                rank = r
                found = True
                if log is not None:
                    _log_claim(log, k, r, pos, claimed, done, u)
                break
            if log is not None:
                _log_claim(log, k, r, pos, claimed, done, u)
        if not found and log is not None:
            log.append(("keeps_first", k, 0, ()))
        ranks[k] = rank
        claimed[k] = opts[k][rank][1]
        done.append(k)
    return ranks, claims


def _log_claim(log: list, k: int, r: int, pos: list[int], claimed: list[int], above: list[int], u: int) -> None:
    """Append ``("claim", k, rank, blocked_by)``: who, among the claims standing, blocks it."""
    blocked = tuple(j for j in above if pair_conflict(pos[k], u, pos[j], claimed[j]))
    log.append(("claim", k, r, blocked))


def _backtracking(
    order: list[int], pos: list[int], opts: dict[int, tuple[Option, ...]], log: list | None = None
) -> tuple[dict[int, int] | None, int]:
    """Depth-first claims in ``order``: the lexicographically first conflict-free ranks.

    Worst case :math:`O(6^N)` claims; in practice a handful, since most rounds have no
    conflict and the first claim of each aircraft stands.  ``log``, when given, receives
    the claims, each aircraft left with no free option and each concession, in order.
    """
    claimed = [NO_VERTEX] * len(pos)
    ranks: dict[int, int] = {}
    claims = 0

    def claim(level: int) -> bool:
        nonlocal claims
        if level == len(order):
            return True
        k = order[level]
        above = order[:level]
        for r, (_, u) in enumerate(opts[k]):
            claims += 1
            if log is not None:
                _log_claim(log, k, r, pos, claimed, above, u)
            if _collides(pos[k], u, pos, claimed, above):
                continue
            claimed[k], ranks[k] = u, r
            if claim(level + 1):
                return True
            if log is not None:
                log.append(("concede", k, r, ()))
        claimed[k] = NO_VERTEX  # concede: the aircraft above moves to its next option
        if log is not None:
            log.append(("no_free_option", k, None, ()))
        return False

    return (ranks if claim(0) else None), claims


def collaborative_decision(
    scenario: Scenario, state: State, *, backtracking: bool = True, log: list | None = None, holds: bool = False,
    fixed: frozenset[int] = frozenset(),
) -> CollaborativeDecision:
    """One negotiation round (SPEC §6) for every airborne aircraft.

    Parameters
    ----------
    scenario, state
        Who flies where, with the agreed priorities ``scenario.priorities`` (0 highest).
    backtracking
        ``True`` for the lexicographically best conflict-free joint move (falling back to
        serial allocation when none exists), ``False`` for serial allocation only.
    log
        A list that receives the round's events as ``(event, aircraft, rank, blocked_by)``
        tuples: ``claim`` (``blocked_by``: the aircraft whose standing claims it collides
        with, empty if it stands), ``concede`` (the aircraft gives up that claim because
        those below it found no free option), ``no_free_option``, ``fallback`` (the round
        starts serial allocation) and ``keeps_first`` (serial: nothing free, the first
        option kept).  Recording never changes the moves.
    holds
        SPEC §11: every aircraft's last option is a hold (:data:`~models.state.HOLD`, to its
        own vertex).
    fixed
        Aircraft that take part with exactly one option, their nominal move (SPEC §13: the
        unequipped aircraft of a mixed fleet, and equipped ones whose messages are lost).
        Nobody can make them concede; when their options collide among themselves, or an
        aircraft has no option free of them, no conflict-free joint move exists and the
        round falls back to serial allocation with the fixed options included.
    """
    lat = scenario.lattice
    nav = nav_table(lat)
    V = lat.size
    dests = scenario.destinations
    pos = list(state.positions)
    n = len(pos)
    air = [k for k in range(n) if pos[k] is not None]
    opts = {k: ranked_options(lat, pos[k], nav[(pos[k] * 6 + state.headings[k]) * V + dests[k]], dests[k]) for k in air}
    if holds:  # the last option: stay (resources: the own vertex, no edge)
        opts = {k: (*o, (HOLD, pos[k])) for k, o in opts.items()}
    for k in fixed:
        if k in opts:
            opts[k] = opts[k][:1]  # the nominal move is ranked first (distance, then no turn)
    order = sorted(air, key=lambda k: scenario.priorities[k])
    fallback = False
    ranks: dict[int, int] | None = None
    claims = 0
    if backtracking:
        ranks, claims = _backtracking(order, pos, opts, log)
        fallback = ranks is None
        if fallback and log is not None:
            log.append(("fallback", None, None, ()))
    if ranks is None:
        ranks, more = _serial(order, pos, opts, log)
        claims += more
    targets = {k: opts[k][ranks[k]][1] for k in air}
    conflict_free = not fallback and not any(
        pair_conflict(pos[i], targets[i], pos[j], targets[j]) for x, i in enumerate(air) for j in air[x + 1 :]
    )
    return CollaborativeDecision(
        options=tuple(opts.get(k) for k in range(n)),
        ranks=tuple(ranks.get(k) for k in range(n)),
        moves=tuple(opts[k][ranks[k]][0] if k in ranks else None for k in range(n)),
        conflict_free=conflict_free,
        fallback=fallback,
        claims=claims,
    )


def collaborative_record(
    scenario: Scenario, state: State, *, backtracking: bool = True, holds: bool = False,
    fixed: frozenset[int] = frozenset(),
) -> dict:
    """The round of one step in trace form: ``{"round": {...}, "aircraft": [...]}``.

    ``round`` holds the claim order, every event of the negotiation (coordinates for
    vertices; at most :data:`MAX_EVENTS`, ``"truncated"`` says if more), ``fallback`` and
    ``conflict_free``; each airborne aircraft its ranked options, the rank it got and
    its move.  The moves are :func:`collaborative_decision`'s, recorded in the same call
    (``fixed`` as there).
    """
    lat = scenario.lattice
    log: list = []
    dec = collaborative_decision(scenario, state, backtracking=backtracking, log=log, holds=holds, fixed=fixed)

    def xy(v: int) -> list[int]:
        return list(lat.coords[v])

    events = []
    for event, k, r, blocked in log[:MAX_EVENTS]:
        doc: dict = {"event": event}
        if k is not None:
            doc["aircraft"] = k
        if r is not None:
            d, u = dec.options[k][r]
            doc.update(rank=r, direction=d, to=xy(u))
        if event == "claim":
            doc["blocked_by"] = list(blocked)
        events.append(doc)
    order = sorted(state.airborne, key=lambda k: scenario.priorities[k])
    aircraft = []
    for k, opts in enumerate(dec.options):
        if opts is None:
            aircraft.append(None)
            continue
        aircraft.append({
            "at": xy(state.positions[k]),
            "heading": state.headings[k],
            "nominal": opts[0][0],
            "options": [[d, xy(u)] for d, u in opts],
            "rank": dec.ranks[k],
            "move": dec.moves[k],
        })
    return {
        "round": {
            "kind": "collaborative",
            "backtracking": backtracking,
            **({"holds": True} if holds else {}),
            "order": order,
            "events": events,
            **({"truncated": len(log)} if len(log) > MAX_EVENTS else {}),
            "claims": dec.claims,
            "fallback": dec.fallback,
            "conflict_free": dec.conflict_free,
        },
        "aircraft": aircraft,
    }


class CollaborativeResolver(Resolver):
    """Collaborative Airspace Allocation with backtracking (SPEC §6)."""

    name = "collaborative"
    backtracking = True
    #: The round reads only positions, headings, destinations and the relative priority
    #: order, so the explorer may share states across configurations (models.system).
    canonical_states = True

    def __init__(self, *, holds: bool = False) -> None:
        #: SPEC §11: a hold is every aircraft's last option (``--holds``).
        self.holds = holds

    def options(self) -> dict:
        """The constructor options a trace records (none unless holds)."""
        return {"holds": True} if self.holds else {}

    def decide(self, scenario: Scenario, state: State) -> Moves:
        return collaborative_decision(scenario, state, backtracking=self.backtracking, holds=self.holds).moves

    def policy(self, scenario: Scenario) -> Policy:
        backtracking, holds = self.backtracking, self.holds
        return lambda state: collaborative_decision(scenario, state, backtracking=backtracking, holds=holds).moves

    def decision_recorder(self, scenario: Scenario):
        """``state -> record`` in trace form (:func:`collaborative_record`)."""
        backtracking, holds = self.backtracking, self.holds
        return lambda state: collaborative_record(scenario, state, backtracking=backtracking, holds=holds)


class CollaborativeGreedyResolver(CollaborativeResolver):
    """The round without backtracking: serial allocation in priority order (SPEC §6 variant)."""

    name = "collaborative-greedy"
    backtracking = False
