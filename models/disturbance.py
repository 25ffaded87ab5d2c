"""Runs in an imperfect world: delayed and non-compliant aircraft (SPEC §10).

This module is the *reference* path for every disturbance engine (the compiled kernel,
the branching explorer, SPIN, Z3 BMC, the probability engines): one run under one
disturbance, flown step by step with :func:`models.dynamics.step`, and the plain
enumeration of schedules that defines the canonical witnesses.  It is small and slow on
purpose; the fast engines are tested against it.

Semantics, in one place (SPEC §10):

* a disturbance changes what an aircraft *flies*, never what the resolvers decide: the
  policy is asked for moves from the state at ``t`` exactly as in a perfect world;
* a *delayed* aircraft stays on its vertex for the step and keeps its heading;
* a *non-compliant* aircraft flies its nominal move ``nav(p, h, dest)`` in every step;
* fuel counts steps: the run ends at ``t = F`` whatever happened.  A loss of separation
  in a step ``t → t+1`` with ``t + 1 ≤ F`` is a loss; otherwise an aircraft still airborne
  at ``F`` is a fuel emergency.  There is no livelock/late split under disturbances.

Nothing here knows a resolver; a resolver is reached only through a
:data:`~models.dynamics.Policy`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Iterable, Iterator, Sequence

from .dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE, LossOfSeparation, Policy, RunRecorder, StepResult, step
from .errors import TraceError
from .navigation import nominal_direction
from .state import Moves, Scenario, State, initial_state

__all__ = [
    "Delay",
    "Schedule",
    "DisturbedRun",
    "fly",
    "noncompliant_policy",
    "normalise_schedule",
    "schedules",
    "canonical_witnesses",
    "Witnesses",
    "Delays",
    "NonCompliance",
    "Disturbance",
    "RobustResult",
    "Successor",
    "delay_sets",
    "successors",
    "PlanFollowing",
    "decide",
    "LostRounds",
    "MixedEquipage",
    "Coordinated",
    "lost_sets",
    "lost_successors",
]

#: One delay: aircraft ``i`` is a step late in the step ``t → t+1``.
Delay = tuple[int, int]
#: A set of delays, kept as a tuple sorted ascending (the canonical form of SPEC §10).
Schedule = tuple[Delay, ...]


@dataclass(frozen=True)
class _Budget:
    """A worst case over every schedule of at most ``budget`` pairs ``(t, i)`` (``what`` names them)."""

    budget: int
    what: ClassVar[str] = "delay"

    def __post_init__(self) -> None:
        if isinstance(self.budget, bool) or not isinstance(self.budget, int) or self.budget < 1:
            raise ValueError(f"the {self.what} budget must be an integer >= 1, not {self.budget!r}")


@dataclass(frozen=True)
class Delays(_Budget):
    """Worst case over every schedule of at most ``budget`` delays (``check-safety --delays K``)."""

    def as_dict(self) -> dict[str, object]:
        """The ``disturbance`` key of a ``--json`` summary."""
        return {"kind": "delay", "budget": self.budget}


@dataclass(frozen=True)
class NonCompliance:
    """One non-compliant aircraft: ``aircraft`` ``None`` means each in turn (``--noncompliant any``)."""

    aircraft: int | None = None

    def __post_init__(self) -> None:
        if self.aircraft is not None and (isinstance(self.aircraft, bool) or not isinstance(self.aircraft, int)
                                          or self.aircraft < 0):
            raise ValueError(f"the non-compliant aircraft must be an index >= 0 or None, not {self.aircraft!r}")

    def as_dict(self) -> dict[str, object]:
        return {"kind": "noncompliant", "aircraft": "any" if self.aircraft is None else self.aircraft}

    def candidates(self, n: int) -> range:
        """The aircraft tried in turn, in priority order."""
        return range(n) if self.aircraft is None else range(self.aircraft, self.aircraft + 1)


@dataclass(frozen=True)
class LostRounds(_Budget):
    """Worst case over every schedule of at most ``budget`` lost rounds (SPEC §13, ``--lost-messages K``).

    A lost round ``(t, i)``: equipped aircraft ``i`` takes no part in the round of the step
    ``t → t+1`` and is treated (and decides) as unequipped for that step.
    """

    what: ClassVar[str] = "lost-round"

    def as_dict(self) -> dict[str, Any]:
        return {"kind": "lost", "budget": self.budget}


@dataclass(frozen=True)
class MixedEquipage:
    """Worst case over equipage (SPEC §13, ``--equipped mixed``): each set of ``sets`` in turn.

    ``sets`` are the equipped sets tried, each a sorted tuple of aircraft, in the
    documented order (bit masks ascending, :func:`resolvers.mixed.equipage_sets`).
    """

    sets: tuple[tuple[int, ...], ...]

    def as_dict(self) -> dict[str, Any]:
        return {"kind": "equipage", "equipped": "mixed"}


#: What a robustness check asks about.
Disturbance = Delays | NonCompliance | LostRounds | MixedEquipage


@dataclass(frozen=True)
class Coordinated:
    """A policy whose moves also depend on which equipped aircraft lost their round (SPEC §13).

    ``moves(state, lost)`` gives everyone's move when the aircraft in ``lost`` (a subset of
    the airborne members of ``equipped``) take no part in the step's round.  With ``lost``
    empty it is the undisturbed policy.
    """

    moves: Callable[[State, frozenset[int]], Moves]
    equipped: frozenset[int]


#: Each aircraft's count of undelayed steps flown so far (its progress along a plan).
Progress = tuple[int, ...]


@dataclass(frozen=True)
class PlanFollowing:
    """A policy that follows a plan: its moves depend on each aircraft's progress too.

    ``moves(state, progress)`` gives everyone's move, where ``progress[k]`` is the number
    of steps aircraft ``k`` has flown (its undelayed steps so far): the plan's ``c``-th
    move is flown at the aircraft's ``c``-th undelayed step, so a delayed aircraft flies
    the rest of its plan a step late, the planner not told (SPEC §10, "Plan-following").
    Without disturbances ``progress[k] = t`` for every airborne aircraft.  An aircraft
    that is not where its plan puts it (only a non-compliant one) may get ``None``: its
    flown move is its nominal one.  Ordinary state-only policies need no wrapper.
    """

    moves: Callable[[State, Progress], Moves]


def decide(policy: "Policy | PlanFollowing", state: State, progress: Progress) -> Moves:
    """The moves ``policy`` decides at ``state``: a :class:`PlanFollowing` also reads ``progress``."""
    if isinstance(policy, PlanFollowing):
        return policy.moves(state, progress)
    return policy(state)


@dataclass(frozen=True)
class RobustResult:
    """One configuration's answer under a disturbance (what every disturbance engine returns).

    For :class:`Delays` and :class:`LostRounds`: ``witnesses`` (``noncompliant`` is ``None``).  For
    :class:`NonCompliance`: ``noncompliant[i]`` is the outcome with aircraft ``i``
    non-compliant (``None`` for an aircraft not tried), ``witnesses`` is ``None``.  For
    :class:`MixedEquipage`: ``by_set``.
    """

    index: int
    witnesses: "Witnesses | None" = None
    noncompliant: tuple[str | None, ...] | None = None
    #: For :class:`MixedEquipage`: the outcome per equipped set, in the order of its ``sets``.
    by_set: tuple[str, ...] | None = None
    #: ``witnesses`` are schedules of lost rounds (:class:`LostRounds`), not of delays.
    lost: bool = False

    @property
    def loss_of_separation(self) -> bool:
        if self.witnesses is not None:
            return self.witnesses.loss_of_separation is not None
        return LOSS_OF_SEPARATION in (self.noncompliant or self.by_set or ())

    @property
    def fuel_emergency(self) -> bool:
        if self.witnesses is not None:
            return self.witnesses.fuel_emergency is not None
        return FUEL_EMERGENCY in (self.noncompliant or self.by_set or ())

    @property
    def robust(self) -> bool:
        return not (self.loss_of_separation or self.fuel_emergency)


@dataclass(frozen=True)
class DisturbedRun:
    """One run to ``t = F`` (or an earlier end) under a delay schedule or a non-compliant aircraft.

    ``states[t]`` is the collective state at ``t`` (after landing); ``arrivals[t]`` the
    positions at ``t`` before landed aircraft are removed (as in
    :class:`~models.dynamics.Run`).  ``delayed[t]`` is the set of aircraft delayed in the
    step ``t → t+1``; ``lost`` the lost rounds (SPEC §13).  ``flown[k]`` is aircraft ``k``'s landing time, the time of the loss
    for an aircraft airborne at a loss of separation, or ``F`` if it never landed.
    """

    scenario: Scenario
    fuel: int
    schedule: Schedule
    noncompliant: int | None
    outcome: str
    los: LossOfSeparation | None
    losses: tuple[LossOfSeparation, ...]
    flown: tuple[int, ...]
    landed_at: tuple[int | None, ...]
    states: tuple[State, ...]
    arrivals: tuple[tuple[int | None, ...], ...]
    arrival_headings: tuple[tuple[int | None, ...], ...]
    delayed: tuple[frozenset[int], ...]
    end_t: int
    #: The lost rounds flown (SPEC §13), sorted ``(t, i)``; ``()`` for a run without.
    lost: Schedule = ()
    #: The run was flown under lost rounds (a :class:`Coordinated` policy), even an empty schedule.
    coordinated: bool = False


def normalise_schedule(schedule: Iterable[Sequence[int]], *, what: str = "delay") -> Schedule:
    """``schedule`` as sorted distinct ``(t, i)`` pairs; :class:`TraceError` if malformed.

    ``what`` names a pair in messages (``"delay"``, ``"lost round"``)."""
    out: set[Delay] = set()
    for pair in schedule:
        if len(pair) != 2 or not all(isinstance(x, int) and not isinstance(x, bool) for x in pair):
            raise TraceError(f"a {what} is a pair [t, aircraft] of integers, not {list(pair)!r}")
        if pair[0] < 0 or pair[1] < 0:
            raise TraceError(f"{what} {list(pair)}: time and aircraft must be non-negative")
        delay = (pair[0], pair[1])
        if delay in out:
            raise TraceError(f"{what} {list(pair)} is listed twice")
        out.add(delay)
    return tuple(sorted(out))


def noncompliant_policy(scenario: Scenario, policy: "Policy | PlanFollowing", aircraft: int) -> "Policy | PlanFollowing":
    """``policy`` with ``aircraft`` flying its nominal move instead of its decided one.

    The others' moves are decided by ``policy`` from the same state, with ``aircraft``
    taking part as if it complied (SPEC §10): only what it flies changes.  A
    :class:`PlanFollowing` policy stays one (the others follow their plans).
    """
    lattice = scenario.lattice
    dest = scenario.destinations[aircraft]

    def override(state: State, moves: Moves) -> Moves:
        flown = list(moves)
        p, h = state.positions[aircraft], state.headings[aircraft]
        if p is not None and h is not None:  # (an airborne aircraft has a heading)
            flown[aircraft] = nominal_direction(lattice, p, h, dest)
        return tuple(flown)

    if isinstance(policy, PlanFollowing):
        return PlanFollowing(lambda state, progress: override(state, policy.moves(state, progress)))
    return lambda state: override(state, policy(state))


def fly(
    scenario: Scenario,
    policy: "Policy | PlanFollowing | Coordinated",
    *,
    fuel: int,
    schedule: Iterable[Sequence[int]] = (),
    noncompliant: int | None = None,
    strict: bool = True,
    lost: Iterable[Sequence[int]] = (),
) -> DisturbedRun:
    """Fly ``scenario`` to ``t = fuel`` under ``schedule`` and/or a non-compliant aircraft.

    With ``strict`` (the default) every delay must name an aircraft airborne at its time,
    before ``fuel`` and before the run ended: a schedule that does not is a
    :class:`TraceError` (a tampered trace).  ``policy`` may be a :class:`PlanFollowing`
    (told each aircraft's count of undelayed steps).  ``lost`` is a schedule of lost rounds
    (SPEC §13); ``policy`` must then be a :class:`Coordinated`, and each pair must name an
    equipped aircraft airborne at its time (with ``strict``).  Complexity: ``O(F)`` policy calls.
    """
    sched = normalise_schedule(schedule)
    lost_sched = normalise_schedule(lost, what="lost round")
    coordinated = policy if isinstance(policy, Coordinated) else None
    if lost_sched and coordinated is None:
        raise TraceError("lost rounds need a resolver with equipped aircraft (SPEC §13)")
    if coordinated is not None and (sched or noncompliant is not None):
        raise TraceError("lost rounds are not combined with delays or non-compliance (SPEC §13)")
    if noncompliant is not None:
        if not 0 <= noncompliant < scenario.n:
            raise TraceError(f"non-compliant aircraft {noncompliant} is not one of the {scenario.n} aircraft")
        assert not isinstance(policy, Coordinated)  # refused above: lost rounds with non-compliance
        policy = noncompliant_policy(scenario, policy, noncompliant)
    what = "lost round" if coordinated is not None else "delay"
    by_t: dict[int, set[int]] = {}
    for t, i in lost_sched if coordinated is not None else sched:
        by_t.setdefault(t, set()).add(i)
    state = initial_state(scenario)
    run = RunRecorder.start(state)
    delayed_steps: list[frozenset[int]] = []
    progress = [0] * scenario.n
    while run.t < fuel and not state.all_landed:
        t = run.t
        late = frozenset(by_t.pop(t, ()))
        if strict:
            for i in sorted(late):
                if i >= scenario.n or state.positions[i] is None:
                    raise TraceError(f"{what} [{t}, {i}]: aircraft {i} is not airborne at t = {t}")
                if coordinated is not None and i not in coordinated.equipped:
                    raise TraceError(f"{what} [{t}, {i}]: aircraft {i} is not equipped")
        late = frozenset(i for i in late if i < scenario.n and state.positions[i] is not None)
        if coordinated is not None:  # a lost round changes the decision, not the flight
            moves, late = coordinated.moves(state, late & coordinated.equipped), frozenset()
        else:
            assert not isinstance(policy, Coordinated)
            moves = decide(policy, state, tuple(progress))
        result = step(scenario, state, moves, t, delayed=late)
        for k in state.airborne:
            progress[k] += k not in late
        delayed_steps.append(late)
        if run.record(result):
            break
        state = result.state
    if strict and by_t:
        t0, i0 = min((tt, i) for tt, s in by_t.items() for i in s)
        raise TraceError(f"{what} [{t0}, {i0}] comes after the run ended at t = {run.t}")
    # Fuel counts steps (the run stopped at t = F): no cycle, so no livelock/late split.
    outcome, _, flown = run.classify(fuel=fuel)
    return DisturbedRun(
        scenario=scenario, fuel=fuel, schedule=sched, noncompliant=noncompliant, outcome=outcome, flown=flown,
        delayed=tuple(delayed_steps), lost=lost_sched, coordinated=coordinated is not None, **run.trajectory(),
    )


def schedules(scenario: Scenario, policy: "Policy | PlanFollowing", *, fuel: int, budget: int) -> Iterator[tuple[Schedule, DisturbedRun]]:
    """Every valid schedule of at most ``budget`` delays with its run, fewest delays first,
    then in lexicographic order of the sorted list of ``(t, i)`` (the canonical order).

    A schedule is valid when each delay names an aircraft airborne at its time in the run
    under that schedule (so a delay after the run ended is not a schedule).  This is the
    plain definition the fast engines are tested against; it re-flies every schedule from
    ``t = 0``.  For a :class:`Coordinated` policy the schedules are of lost rounds of its
    equipped aircraft (SPEC §13).  Complexity: ``O((F·N)^budget)`` runs.
    """
    for size in range(budget + 1):
        yield from _schedules_of_size(scenario, policy, fuel=fuel, size=size, prefix=())


def _schedules_of_size(scenario: Scenario, policy: "Policy | PlanFollowing | Coordinated", *, fuel: int, size: int,
                       prefix: Schedule) -> Iterator[tuple[Schedule, DisturbedRun]]:
    # A Coordinated policy (SPEC §13) is disturbed by lost rounds of its equipped aircraft.
    if isinstance(policy, Coordinated):
        run = fly(scenario, policy, fuel=fuel, lost=prefix)
    else:
        run = fly(scenario, policy, fuel=fuel, schedule=prefix)
    if size == len(prefix):
        yield prefix, run
        return
    # Extensions are tried in ascending order of the next delay, which must come after the
    # last one (a schedule is a sorted list): the enumeration is then lexicographic.
    last = prefix[-1] if prefix else (-1, -1)
    for t in range(max(last[0], 0), run.end_t):
        for i in run.states[t].airborne:
            if (t, i) <= last or (isinstance(policy, Coordinated) and i not in policy.equipped):
                continue
            yield from _schedules_of_size(scenario, policy, fuel=fuel, size=size, prefix=prefix + ((t, i),))


@dataclass(frozen=True)
class Witnesses:
    """The canonical witnesses of one configuration (SPEC §10), ``None`` where there is none."""

    loss_of_separation: Schedule | None
    fuel_emergency: Schedule | None

    @property
    def robust(self) -> bool:
        return self.loss_of_separation is None and self.fuel_emergency is None


def canonical_witnesses(scenario: Scenario, policy: "Policy | PlanFollowing", *, fuel: int, budget: int) -> Witnesses:
    """The fewest-delays, then lexicographically smallest, schedule ending in each failure.

    The two are found independently: a configuration can have both.  ``[]`` (the empty
    schedule) when the undisturbed run already fails that way.
    """
    found: dict[str, Schedule] = {}
    for sched, run in schedules(scenario, policy, fuel=fuel, budget=budget):
        if run.outcome != SAFE and run.outcome not in found:
            found[run.outcome] = sched
            if len(found) == 2:
                break
    return Witnesses(found.get(LOSS_OF_SEPARATION), found.get(FUEL_EMERGENCY))


@dataclass(frozen=True)
class Successor:
    """One branch of the step ``t → t+1`` from a state: who is delayed, and what follows.

    ``outcome`` is where the run ends after this step — :data:`LOSS_OF_SEPARATION` (a
    loss in the step), :data:`SAFE` (everyone has landed), :data:`FUEL_EMERGENCY`
    (``t + 1 = F`` with someone airborne) — or ``None`` when the run goes on from
    ``step.state`` at ``t + 1``.  ``delayed`` is a subset of the airborne aircraft;
    ``progress`` each aircraft's count of undelayed steps after this one (what a
    :class:`PlanFollowing` policy reads; a state-only policy ignores it).
    """

    delayed: frozenset[int]
    step: StepResult
    outcome: str | None
    progress: Progress = ()


def delay_sets(state: State) -> tuple[frozenset[int], ...]:
    """Every subset of ``state``'s airborne aircraft, in the order of its bit mask.

    Bit ``b`` of the mask stands for the ``b``-th airborne aircraft in index order, so the
    empty set (the undisturbed step) comes first and the set of all of them last.  Every
    engine that lists a state's branches lists them in this order.  ``2^m`` sets for ``m``
    airborne aircraft.
    """
    air = state.airborne
    return tuple(frozenset(a for b, a in enumerate(air) if mask >> b & 1) for mask in range(1 << len(air)))


def successors(scenario: Scenario, policy: "Policy | PlanFollowing", state: State, t: int, *, fuel: int,
               progress: Progress | None = None) -> tuple[Successor, ...]:
    """Every branch of the step ``t → t+1`` from ``state`` (SPEC §10), in :func:`delay_sets` order.

    The one transition function of the disturbed dynamics: the moves are decided once,
    from ``state`` (a disturbance never changes a decision; a :class:`PlanFollowing`
    policy also reads ``progress``, each aircraft's undelayed steps so far, default ``t``
    for everyone: the undisturbed history), and each delay set is flown with
    :func:`models.dynamics.step`.  Under random delays each airborne aircraft is late
    independently with probability ``p``, so a branch with ``k`` of ``m`` airborne aircraft
    delayed has probability ``p^k (1-p)^(m-k)``; the worst-case engines take every branch.
    ``state`` must have an airborne aircraft and ``t < fuel`` (else the run has ended).
    Complexity: one policy call and ``2^m`` steps of :math:`O(N^2)`.
    """
    if not 0 <= t < fuel:
        raise ValueError(f"t = {t} is not a step before the fuel {fuel}")
    if state.all_landed:
        raise ValueError("every aircraft has landed: the run has ended")
    progress = (t,) * scenario.n if progress is None else tuple(progress)
    moves = decide(policy, state, progress)
    air = state.airborne
    out = []
    for late in delay_sets(state):
        result = step(scenario, state, moves, t, delayed=late)
        after = tuple(c + (k in air and k not in late) for k, c in enumerate(progress))
        out.append(Successor(late, result, _step_outcome(result, t, fuel), after))
    return tuple(out)


def _step_outcome(result: StepResult, t: int, fuel: int) -> str | None:
    """Where the run ends after the step ``t → t+1`` (``Successor.outcome``), ``None`` if it goes on."""
    if result.losses:
        return LOSS_OF_SEPARATION
    if result.state.all_landed:
        return SAFE
    return FUEL_EMERGENCY if t + 1 >= fuel else None


def lost_sets(state: State, equipped: frozenset[int]) -> tuple[frozenset[int], ...]:
    """Every subset of the airborne equipped aircraft, in the order of its bit mask (as
    :func:`delay_sets`: bit ``b`` is the ``b``-th airborne equipped aircraft; empty first)."""
    air = tuple(k for k in state.airborne if k in equipped)
    return tuple(frozenset(a for b, a in enumerate(air) if mask >> b & 1) for mask in range(1 << len(air)))


def lost_successors(scenario: Scenario, policy: Coordinated, state: State, t: int, *, fuel: int,
                    progress: Progress | None = None) -> tuple[Successor, ...]:
    """Every branch of the step ``t → t+1`` under lost rounds (SPEC §13), in :func:`lost_sets` order.

    Unlike a delay, a lost round changes the *decision*: each branch is decided afresh
    (``policy.moves(state, lost)``) and flown with :func:`models.dynamics.step`, nobody
    delayed.  ``Successor.delayed`` holds the branch's lost set.  Under random loss each
    equipped airborne aircraft loses its round with probability ``q``: a branch with ``k``
    of ``m`` lost has probability ``q^k (1-q)^(m-k)``.  Complexity: ``2^m`` decisions.
    """
    if not 0 <= t < fuel:
        raise ValueError(f"t = {t} is not a step before the fuel {fuel}")
    if state.all_landed:
        raise ValueError("every aircraft has landed: the run has ended")
    progress = (t,) * scenario.n if progress is None else tuple(progress)
    out = []
    for lost in lost_sets(state, policy.equipped):
        result = step(scenario, state, policy.moves(state, lost), t)
        out.append(Successor(lost, result, _step_outcome(result, t, fuel), tuple(c + 1 for c in progress)))
    return tuple(out)
