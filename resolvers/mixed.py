"""Mixed equipage: collaborative and implicit aircraft in one fleet (SPEC §13).

``E`` is the set of equipped aircraft.  In each step every aircraft not in ``E`` decides by
the implicit rules (SPEC §5) over *all* airborne aircraft, equipped ones included and
judged exactly as if unequipped; the aircraft in ``E`` run the collaborative round (SPEC
§6) in which each airborne aircraft not in ``E`` takes part with one fixed option, its
nominal move (the only move an equipped aircraft can predict).  Both halves are the
existing code: :func:`resolvers.implicit.implicit_decision` and
:func:`resolvers.collaborative.collaborative_decision` with ``fixed``; this module only
says who takes which half's move.

A *lost round* (SPEC §13, "Lost coordination") makes an equipped aircraft unequipped for
one step: :func:`mixed_decision` takes the step's effective set ``E \\ lost``.
``E`` = everyone is the collaborative resolver and ``E`` = nobody the implicit one
(tests pin both).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from models.disturbance import Coordinated
from models.dynamics import Policy
from models.errors import ResolverError
from models.state import Moves, Scenario, State

from .base import Resolver
from .collaborative import CollaborativeDecision, collaborative_decision, collaborative_record
from .implicit import ImplicitDecision, implicit_decision, implicit_records
from .rules import DEFAULT_RULES, RightOfWay

__all__ = ["MixedDecision", "mixed_decision", "MixedResolver", "equipage_sets", "normalise_equipped"]


@dataclass(frozen=True)
class MixedDecision:
    """One step of a mixed fleet: who was equipped, both halves, and the moves flown.

    ``implicit`` is ``None`` when every airborne aircraft is equipped, ``round`` when none
    is (nothing to negotiate).  ``moves[k]`` is the round's move for ``k`` in
    ``equipped``, the implicit move otherwise.
    """

    equipped: frozenset[int]
    implicit: ImplicitDecision | None
    round: CollaborativeDecision | None
    moves: Moves


def mixed_decision(
    scenario: Scenario, state: State, *, equipped: Iterable[int], rules: RightOfWay = DEFAULT_RULES
) -> MixedDecision:
    """Everybody's move in a fleet where ``equipped`` negotiate and the others do not.

    Parameters
    ----------
    scenario, state
        As for every resolver.
    equipped
        Aircraft indices that take part in the collaborative round in this step.
    rules
        The implicit rule table the unequipped aircraft apply (SPEC §5).

    Returns
    -------
    MixedDecision
        Complexity: one implicit decision and one collaborative round, each only if needed.
    """
    eq = frozenset(equipped)
    air = state.airborne
    plain = frozenset(k for k in air if k not in eq)
    imp = implicit_decision(scenario, state, rules) if plain else None
    rnd = collaborative_decision(scenario, state, fixed=plain) if len(plain) < len(air) else None
    moves = tuple(
        None if state.positions[k] is None else (imp.moves[k] if k in plain else rnd.moves[k])
        for k in range(len(state.positions))
    )
    return MixedDecision(eq, imp, rnd, moves)


def normalise_equipped(equipped: Iterable[int], n: int | None = None) -> tuple[int, ...]:
    """``equipped`` as a sorted tuple of distinct indices; :class:`ResolverError` if not.

    Raises
    ------
    ResolverError
        For a non-integer, a negative or duplicate index, or (given ``n``) one ``>= n``.
    """
    out: list[int] = []
    for k in equipped:
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ResolverError(f"an equipped aircraft is an index >= 0, not {k!r}")
        if k in out:
            raise ResolverError(f"aircraft {k} is listed twice among the equipped")
        if n is not None and k >= n:
            raise ResolverError(f"aircraft {k} is not one of the {n} aircraft (indices 0..{n - 1})")
        out.append(k)
    return tuple(sorted(out))


def equipage_sets(n: int) -> tuple[tuple[int, ...], ...]:
    """Every non-empty proper subset of ``0..n-1`` (``--equipped mixed``), in bitmask order.

    Mask ``m`` (``1 <= m < 2^n - 1``) holds aircraft ``k`` when bit ``k`` is set; this is
    the documented order of ``robustness.by_set``.
    """
    return tuple(tuple(k for k in range(n) if m >> k & 1) for m in range(1, (1 << n) - 1))


class MixedResolver(Resolver):
    """A mixed fleet (SPEC §13): ``equipped`` negotiate, the others follow ``rules``.

    Indices name aircraft in the canonical order (SPEC §2); an index beyond a
    configuration's aircraft is refused when that configuration is flown.
    """

    name = "mixed"
    #: The decision depends on *which* aircraft are equipped, which a canonical key (airborne
    #: aircraft by relative priority, landed ones dropped) forgets: no sharing.
    canonical_states = False

    def __init__(self, *, equipped: list[int] | None = None, rules: RightOfWay = DEFAULT_RULES) -> None:
        if equipped is None:  # --resolver mixed alone: the fleet is not defined
            raise ResolverError("the mixed resolver needs its equipped aircraft: give {equipped} LIST (check-safety, "
                                "check-probability) or equipped=[...]")
        self.equipped = normalise_equipped(equipped)
        self.rules = rules

    def _check(self, scenario: Scenario) -> frozenset[int]:
        normalise_equipped(self.equipped, scenario.n)
        return frozenset(self.equipped)

    def decide(self, scenario: Scenario, state: State) -> Moves:
        return mixed_decision(scenario, state, equipped=self._check(scenario), rules=self.rules).moves

    def policy(self, scenario: Scenario) -> Policy:
        eq, rules = self._check(scenario), self.rules
        return lambda state: mixed_decision(scenario, state, equipped=eq, rules=rules).moves

    def coordinated(self, scenario: Scenario) -> Coordinated:
        """The policy under lost rounds (SPEC §13): ``moves(state, lost)`` with the equipped
        aircraft in ``lost`` unequipped for the step."""
        eq, rules = self._check(scenario), self.rules
        return Coordinated(lambda state, lost: mixed_decision(scenario, state, equipped=eq - lost, rules=rules).moves,
                           eq)

    def with_equipped(self, equipped: Iterable[int]) -> "MixedResolver":
        """The same fleet rules with another equipped set (``--equipped mixed`` tries each)."""
        return MixedResolver(equipped=list(equipped), rules=self.rules)

    def describe(self) -> dict:
        return self.rules.to_dict()

    def options(self) -> dict:
        return {"equipped": list(self.equipped)}

    def decision_recorder(self, scenario: Scenario):
        """``state -> record`` in trace form: the round for the equipped, the rules for the others.

        ``round`` is the collaborative round (``None`` if nobody equipped is airborne);
        each aircraft's entry is its implicit record (unequipped) or its round entry
        (equipped), with ``"equipped"`` saying which.  ``record(state, lost)`` records the
        step with the aircraft in ``lost`` unequipped (a lost round, SPEC §13).
        """
        eq, rules, lat = self._check(scenario), self.rules, scenario.lattice
        return lambda state, lost=frozenset(): mixed_record(scenario, state, equipped=eq - lost, rules=rules,
                                                            lattice=lat)


def mixed_record(scenario: Scenario, state: State, *, equipped: frozenset[int], rules: RightOfWay, lattice) -> dict:
    """One step's decision record of a mixed fleet (see :meth:`MixedResolver.decision_recorder`)."""
    air = state.airborne
    plain = frozenset(k for k in air if k not in equipped)
    rnd = collaborative_record(scenario, state, fixed=plain) if len(plain) < len(air) else None
    recs = implicit_records(scenario, state, rules) if plain else None
    aircraft: list[dict | None] = []
    for k in range(len(state.positions)):
        if state.positions[k] is None:
            aircraft.append(None)
        elif k in plain:
            aircraft.append({**recs[k].to_json(lattice), "equipped": False})
        else:
            aircraft.append({**rnd["aircraft"][k], "equipped": True})
    return {"round": None if rnd is None else {**rnd["round"], "fixed": sorted(plain)}, "aircraft": aircraft}
