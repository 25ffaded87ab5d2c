"""A resolver's transition system: initial states, successors and labels (for explorers).

The explicit-state explorer (:mod:`checkers.explore.explorer`) knows this interface and nothing
of any resolver.  A resolver is wrapped by duck typing — anything with
``policy(scenario) -> Policy`` — so that ``models`` never imports ``resolvers``.

States are *keys*, hashable values:

* a **canonical key** is the tuple of ``(position, heading, destination)`` of the
  airborne aircraft listed in priority order (landed ones dropped).  It is the state of
  :class:`CanonicalSystem`, for resolvers whose decision depends only on those values and
  the *relative* priority order (they declare ``canonical_states = True``); different
  configurations and priority orders then share states;
* :class:`ScenarioSystem` keys are ``(scenario id, State)``: no sharing, for any other
  resolver (a planner that fixes its plan at ``t = 0``, say); exploring them is exactly
  simulating each scenario;
* the empty tuple is "all landed" and a :class:`Collision` is the state after a step that
  lost separation; both are terminal (no successors).

A state's slot ``k`` is the ``k``-th airborne aircraft in priority order; a transition
says which slots land, so that an explorer can map slots back to aircraft.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Callable, Hashable, Sequence, cast

from .dynamics import LOSS_OF_SEPARATION, LossOfSeparation, Policy, step
from .geometry import step_min_sq
from .lattice import Lattice
from .state import Scenario, State, initial_state
from .traffic import Configuration, FlightPlan

__all__ = [
    "ALL_LANDED",
    "Key",
    "Collision",
    "Transition",
    "TransitionSystem",
    "CanonicalSystem",
    "ScenarioSystem",
    "system_for",
    "slot_order",
    "relabel",
]

ALL_LANDED = "all_landed"
Key = Hashable
#: Builds a scenario's policy; ``resolver.policy`` is one.
PolicyFactory = Callable[[Scenario], Policy]
#: The keys of :class:`CanonicalSystem`: airborne ``(position, heading, destination)`` by priority.
CanonicalKey = tuple[tuple[int, int, int], ...]
#: The keys of :class:`ScenarioSystem`: ``(scenario id, State)``.
ScenarioKey = tuple[int, State]


@dataclass(frozen=True)
class Collision:
    """The terminal state after a step that lost separation.

    ``losses`` are numbered by the *slots* of the state the step left (see
    :class:`Transition`), with ``t = 1`` (one step after that state).
    """

    losses: tuple[LossOfSeparation, ...]


@dataclass(frozen=True)
class Transition:
    """One step from a state: the successor key, the moves and the slots that landed.

    ``moves[k]`` is slot ``k``'s direction; ``arrived[k]`` the vertex it reached (its
    destination if it landed); ``landed`` the slots that landed, ascending; ``closest``
    the step's exact squared closest approach of two aircraft (:mod:`models.geometry`;
    ``None`` with fewer than two airborne).
    """

    target: Key
    moves: tuple[int | None, ...]
    arrived: tuple[int | None, ...]
    landed: tuple[int, ...]
    closest: object = None


def slot_order(scenario: Scenario) -> tuple[int, ...]:
    """Aircraft ids in priority order (slot ``k`` of the initial state is this ``[k]``)."""
    return tuple(sorted(range(scenario.n), key=lambda k: scenario.priorities[k]))


class TransitionSystem(ABC):
    """States, one step and labels of a resolver's closed-loop system.

    Subclasses decide what a state key holds.  ``successors`` returns a tuple of
    transitions: one for a deterministic resolver, several for a nondeterministic one,
    none for a terminal state.
    """

    #: Whether different scenarios can reach the same key (worth one shared visited set).
    shares_states: bool = True
    #: The min-distance rule of the separation check (:func:`models.dynamics.separation_losses`).
    min_distance: float | None = None
    #: Whether transitions measure their closest approach (``Transition.closest``): an
    #: :math:`O(N^2)` pass per step that only margins need (``None`` when not measured).
    measure: bool = True

    def __init__(self, lattice: Lattice) -> None:
        self.lattice = lattice

    @abstractmethod
    def initial(self, scenario: Scenario) -> Key:
        """The key of ``scenario``'s state at ``t = 0``."""

    @abstractmethod
    def successors(self, key: Key) -> tuple[Transition, ...]:
        """Every transition from ``key`` (empty for a terminal state)."""

    def labels(self, key: Key) -> frozenset[str]:
        """``{"loss_of_separation"}``, ``{"all_landed"}`` or the empty set."""
        if isinstance(key, Collision):
            return frozenset({LOSS_OF_SEPARATION})
        if self.airborne(key) == 0:
            return frozenset({ALL_LANDED})
        return frozenset()

    @abstractmethod
    def airborne(self, key: Key) -> int:
        """Number of airborne aircraft (slots) in a non-collision state."""

    def _transition(self, scenario: Scenario, state: State, policy: Policy, wrap: Callable[[State], Key]) -> Transition:
        """One :func:`models.dynamics.step` from ``state``, its result keyed by ``wrap``.

        ``state`` lists only airborne aircraft (slot order), so slots are aircraft here.
        """
        moves = policy(state)
        result = step(scenario, state, moves, 0, min_distance=self.min_distance)
        if result.losses:
            target: Key = Collision(result.losses)
        else:
            target = wrap(result.state)
        return Transition(target, tuple(moves), tuple(result.arrived), tuple(result.landed),
                          _closest(self.lattice, state.positions, result.arrived) if self.measure else None)


class CanonicalSystem(TransitionSystem):
    """States shared between configurations: airborne ``(pos, heading, dest)`` by priority.

    Correct for a resolver whose decision depends only on the airborne aircraft's
    positions, headings, destinations and relative priorities (SPEC §5 and §6 do).
    Successors rebuild a small scenario from the key — plans ``(pos, dest)``, priorities
    ``0..m-1`` — and call the resolver's policy on it.
    """

    def __init__(self, lattice: Lattice, policy_factory: PolicyFactory) -> None:
        super().__init__(lattice)
        self.policy_factory = policy_factory

    def initial(self, scenario: Scenario) -> Key:
        s0 = initial_state(scenario)
        plans = scenario.configuration.plans
        return tuple((s0.positions[k], s0.headings[k], plans[k].destination) for k in slot_order(scenario))

    def airborne(self, key: Key) -> int:
        return len(cast(CanonicalKey, key))

    def successors(self, key: Key) -> tuple[Transition, ...]:
        if isinstance(key, Collision) or not key:
            return ()
        scenario, state = self.decode(key)

        def wrap(s: State) -> Key:
            return tuple((p, h, d) for (p, h, d) in zip(s.positions, s.headings, scenario.destinations) if p is not None)

        return (self._transition(scenario, state, self.policy_factory(scenario), wrap),)

    def decode(self, key: Key) -> tuple[Scenario, State]:
        """The scenario (plans from the current positions) and state a key stands for."""
        airborne = cast(CanonicalKey, key)
        conf = Configuration(tuple(FlightPlan(p, d) for p, _, d in airborne))
        scenario = Scenario(self.lattice, conf, tuple(range(len(airborne))))
        return scenario, State(tuple(p for p, _, _ in airborne), tuple(h for _, h, _ in airborne))


class ScenarioSystem(TransitionSystem):
    """One private state space per scenario: keys ``(scenario id, State)``.

    For resolvers that do not declare canonical states.  The policy is built once per
    scenario and called in run order, as :func:`models.dynamics.simulate` does.
    """

    shares_states = False

    def __init__(self, lattice: Lattice, policy_factory: PolicyFactory) -> None:
        super().__init__(lattice)
        self.policy_factory = policy_factory
        self._scenarios: list[tuple[Scenario, Policy]] = []
        self._ids: dict[Scenario, int] = {}

    def initial(self, scenario: Scenario) -> Key:
        sid = self._ids.get(scenario)
        if sid is None:
            sid = self._ids[scenario] = len(self._scenarios)
            self._scenarios.append((scenario, self.policy_factory(scenario)))
        # Slots are aircraft in priority order; the State keeps the aircraft order.
        return (sid, initial_state(scenario))

    def airborne(self, key: Key) -> int:
        return len(cast(ScenarioKey, key)[1].airborne)

    def successors(self, key: Key) -> tuple[Transition, ...]:
        if isinstance(key, Collision):
            return ()
        sid, state = cast(ScenarioKey, key)
        if state.all_landed:
            return ()
        scenario, policy = self._scenarios[sid]
        order = slot_order(scenario)
        slots = [k for k in order if state.positions[k] is not None]
        moves = policy(state)
        result = step(scenario, state, moves, 0, min_distance=self.min_distance)
        rank = {k: s for s, k in enumerate(slots)}
        if result.losses:
            # Renumber the pair by slots so that every system reports losses alike.
            target: Key = Collision(tuple(relabel(x, rank) for x in result.losses))
        else:
            target = (sid, result.state)
        return (
            Transition(
                target,
                tuple(moves[k] for k in slots),
                tuple(result.arrived[k] for k in slots),
                tuple(sorted(rank[k] for k in result.landed)),
                _closest(self.lattice, state.positions, result.arrived) if self.measure else None,
            ),
        )


def relabel(los: LossOfSeparation, ids: Sequence[int] | dict[int, int], t: int | None = None) -> LossOfSeparation:
    """``los`` with aircraft ``ids[i]``, ``ids[j]`` (kept ``i < j``, edge swapped to match).

    ``t`` replaces the time (a slot-numbered loss is relative to its state).
    """
    i, j = ids[los.aircraft[0]], ids[los.aircraft[1]]
    t = los.t if t is None else t
    if i < j:
        return LossOfSeparation(t, (i, j), los.kind, los.vertex, los.edge, los.distance, los.segments)
    edge = None if los.edge is None else (los.edge[1], los.edge[0])
    segments = None if los.segments is None else (los.segments[1], los.segments[0])
    return LossOfSeparation(t, (j, i), los.kind, los.vertex, edge, los.distance, segments)


def _closest(lattice: Lattice, before: Sequence[int | None], after: Sequence[int | None]) -> Any:
    closest = step_min_sq(lattice.coords, before, after)
    return None if closest is None else closest[0]


def system_for(lattice: Lattice, resolver: Any, *, min_distance: float | None = None, measure: bool = True) -> TransitionSystem:
    """The transition system of ``resolver`` (duck-typed: ``policy`` and optionally
    ``canonical_states``) on ``lattice``; ``min_distance`` the rule of its separation check;
    ``measure``: transitions carry their closest approach (for margins)."""
    if getattr(resolver, "canonical_states", False):
        system: TransitionSystem = CanonicalSystem(lattice, resolver.policy)
    else:
        system = ScenarioSystem(lattice, resolver.policy)
    system.min_distance = min_distance
    system.measure = measure
    return system
