"""Common dynamics: one synchronous step, separation, landing, fuel and outcomes (SPEC §3, §8).

This module is the *reference* path: small, readable and used by every encoding's tests
as the ground truth.  Nothing here knows a resolver; a resolver is reached only through a
:data:`Policy`, a function from state to moves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Callable, TypedDict

from .errors import InvalidMoveError
from .geometry import closer_than, distance, pair_min_sq, step_min_sq
from .lattice import NO_VERTEX
from .state import HOLD, Moves, Scenario, State, initial_state

__all__ = [
    "Policy",
    "LossOfSeparation",
    "StepResult",
    "Run",
    "step",
    "separation_losses",
    "pair_conflict",
    "simulate",
    "classify",
    "RunRecorder",
    "Trajectory",
    "SAFE",
    "LOSS_OF_SEPARATION",
    "FUEL_EMERGENCY",
    "LIVELOCK",
    "LATE",
    "OUTCOMES",
]

SAFE = "safe"
LOSS_OF_SEPARATION = "loss_of_separation"
FUEL_EMERGENCY = "fuel_emergency"
LIVELOCK = "livelock"
LATE = "late"
OUTCOMES = (SAFE, LOSS_OF_SEPARATION, FUEL_EMERGENCY)

#: Decides every airborne aircraft's move from the current state.
Policy = Callable[[State], Moves]


@dataclass(frozen=True, order=True)
class LossOfSeparation:
    """A loss of separation in step ``t-1 → t`` between aircraft ``i < j``.

    ``kind`` is ``"vertex"`` (both at ``vertex`` at time ``t``), ``"edge"`` (they swapped
    along ``edge``, given as ``(i's start, j's start)``) or, under a min-distance rule
    (``check-safety --min-distance D``), ``"distance"``: lattice-separated, but closer
    than ``D`` along their segments; ``distance`` is how close (edge lengths) and
    ``segments`` the two segments ``((i's start, i's end), (j's start, j's end))`` as
    vertex ids.  Reporting order (SPEC §3): smallest pair first, and within a pair vertex,
    then edge, then distance (a pair reported as vertex or edge is not also a distance loss).
    """

    t: int
    aircraft: tuple[int, int]
    kind: str
    vertex: int | None = None
    edge: tuple[int, int] | None = None
    distance: float | None = None
    segments: tuple[tuple[int, int], tuple[int, int]] | None = None


@dataclass(frozen=True)
class StepResult:
    """Where everyone is at ``t+1`` before landing, who lands, and what went wrong."""

    arrived: tuple[int | None, ...]
    headings: tuple[int | None, ...]
    landed: tuple[int, ...]
    losses: tuple[LossOfSeparation, ...]
    state: State  # after landing: the collective state at t+1


def pair_conflict(p_i: int | None, u_i: int, p_j: int | None, u_j: int) -> str | None:
    """The conflict between moves ``p_i → u_i`` and ``p_j → u_j``, if any.

    ``"vertex"`` when both arrive at the same vertex, ``"edge"`` when they swap, else
    ``None``.  A move that leaves the lattice (:data:`NO_VERTEX`) conflicts with nothing.
    This one predicate is the separation rule of SPEC §3 and the conflict geometry that
    the implicit and collaborative resolvers reason with.
    """
    if u_i == NO_VERTEX or u_j == NO_VERTEX:
        return None
    if u_i == u_j:
        return "vertex"
    if u_i == p_j and u_j == p_i:
        return "edge"
    return None


def separation_losses(
    before: tuple[int | None, ...], after: tuple[int | None, ...], t: int, *,
    coords: tuple[tuple[int, int], ...] | None = None, min_distance: float | None = None,
) -> tuple[LossOfSeparation, ...]:
    """Every vertex and swap conflict of one step, in reporting order.

    Following (entering the vertex another just left) and rotations are legal: only equal
    arrival vertices and exchanged positions count.  With ``min_distance`` (the lattice's
    ``coords`` are then needed) a pair that keeps lattice separation but comes closer than
    ``min_distance`` edge lengths along its segments (:mod:`models.geometry`) is a
    ``"distance"`` loss.  This function is the one definition of the separation rule;
    every engine's tests pin it.  Complexity :math:`O(N^2)`.
    """
    if min_distance is not None and coords is None:
        raise ValueError("a min-distance rule needs the lattice's coordinates")
    out = []
    n = len(after)
    for i in range(n):
        ai, bi = after[i], before[i]
        if ai is None:
            continue
        for j in range(i + 1, n):
            aj, bj = after[j], before[j]
            if aj is None:
                continue
            kind = pair_conflict(bi, ai, bj, aj)
            if kind == "vertex":
                out.append(LossOfSeparation(t, (i, j), "vertex", vertex=ai))
            elif kind == "edge":
                assert bi is not None and bj is not None  # a swap: each started where the other arrived
                out.append(LossOfSeparation(t, (i, j), "edge", edge=(bi, bj)))
            elif min_distance is not None:
                assert coords is not None and bi is not None and bj is not None  # checked above; both were airborne
                d2 = pair_min_sq(coords[bi], coords[ai], coords[bj], coords[aj])
                if closer_than(d2, min_distance):
                    out.append(LossOfSeparation(t, (i, j), "distance", distance=distance(d2),
                                                segments=((bi, ai), (bj, aj))))
    return tuple(out)


def step(
    scenario: Scenario, state: State, moves: Moves, t: int, *, delayed: frozenset[int] = frozenset(),
    min_distance: float | None = None,
) -> StepResult:
    """Apply one synchronous step ``t → t+1``.

    ``delayed`` holds the airborne aircraft that are a step late (SPEC §10): each stays on
    its vertex and keeps its heading whatever its move was, so it cannot land, a vertex
    loss is reported when another enters its vertex, and it swaps with nobody.  This is
    the one definition of the delay step; every disturbance engine is tested against it.
    ``min_distance``: the min-distance rule of :func:`separation_losses` (``None``: the
    lattice's separation only); a delayed aircraft is a segment of length 0.
    A move :data:`~models.state.HOLD` (SPEC §11) is flown exactly as a delay: the hold is
    decided and a delay is suffered, but the step they make is the same.

    Raises
    ------
    InvalidMoveError
        If an airborne aircraft has no move, a landed one has one, or a move leaves the
        lattice (a resolver bug: there are no exits).
    """
    nbrs = scenario.lattice.neighbours
    dests = scenario.destinations
    arrived: list[int | None] = []
    headings: list[int | None] = []
    for k, (p, d) in enumerate(zip(state.positions, moves)):
        if p is None:
            if d is not None:
                raise InvalidMoveError(f"aircraft {k} has landed but was given move {d}")
            arrived.append(None)
            headings.append(None)
            continue
        if d is None or not 0 <= d <= HOLD or (d != HOLD and nbrs[p * 6 + d] == NO_VERTEX):
            raise InvalidMoveError(
                f"aircraft {k} at {scenario.lattice.coords[p]} was given move {d}, "
                "which is not a lattice edge"
            )
        if d == HOLD or k in delayed:
            arrived.append(p)
            headings.append(state.headings[k])
            continue
        arrived.append(nbrs[p * 6 + d])
        headings.append(d)
    arrived_t = tuple(arrived)
    losses = separation_losses(state.positions, arrived_t, t + 1, coords=scenario.lattice.coords,
                               min_distance=min_distance)
    landed = tuple(k for k, v in enumerate(arrived_t) if v is not None and v == dests[k])
    positions = list(arrived_t)
    heads = list(headings)
    for k in landed:
        positions[k] = None
        heads[k] = None
    return StepResult(arrived_t, tuple(headings), landed, losses, State(tuple(positions), tuple(heads)))


@dataclass(frozen=True)
class Run:
    """The whole story of one scenario, fuel-free continuation included.

    ``states[t]`` is the collective state at time ``t`` (after landing).  ``min_sq`` is the
    exact squared ``min_distance`` of the run (:mod:`models.geometry`): the closest two
    airborne aircraft came along their segments in the steps flown within the fuel
    (``t + 1 ≤ fuel``), ``None`` if no two were airborne together; ``min_distance_rule``
    the rule the run was checked against (``None``: lattice separation only).  The run stops at
    the first loss of separation, when everyone has landed, or when a collective state
    repeats (``cycle_start`` is the earlier time of the repeated state, and
    ``states[-1] == states[cycle_start]``).  ``landed_at[k]`` is aircraft ``k``'s landing
    time.  ``arrivals[t]`` holds positions at ``t`` *before* removal, so a trace can show
    an aircraft at its destination at its landing time.
    """

    scenario: Scenario
    fuel: int
    outcome: str
    subkind: str | None
    flown: tuple[int, ...]
    landed_at: tuple[int | None, ...]
    los: LossOfSeparation | None
    losses: tuple[LossOfSeparation, ...]
    states: tuple[State, ...]
    arrivals: tuple[tuple[int | None, ...], ...]
    arrival_headings: tuple[tuple[int | None, ...], ...]
    cycle_start: int | None
    end_t: int
    min_sq: "Fraction | None" = None
    min_distance_rule: float | None = None

    @property
    def min_distance(self) -> float | None:
        """The run's smallest distance between two airborne aircraft, in edge lengths."""
        return distance(self.min_sq)


def classify(
    *, landed_at: "list[int | None] | tuple[int | None, ...]", los: LossOfSeparation | None, cycle_start: int | None, fuel: int
) -> tuple[str, str | None, tuple[int, ...]]:
    """Outcome, subkind and ``flown`` of a fuel-free run (SPEC §3, §8).

    ``landed_at`` holds landing times (``None``: never landed); ``los`` the first loss of
    separation, if the run ended with one; ``cycle_start`` the time of the repeated state,
    if it ended in a cycle.  Fuel is applied here only, so an explorer that stores
    steps-to-outcome per state classifies with the same rule.  Complexity :math:`O(N)`.
    """
    if los is not None and los.t <= fuel:
        outcome, subkind = LOSS_OF_SEPARATION, None
    elif los is None and cycle_start is None and all(x is not None and x <= fuel for x in landed_at):
        outcome, subkind = SAFE, None
    else:
        outcome = FUEL_EMERGENCY
        subkind = LIVELOCK if cycle_start is not None else LATE
    if los is not None and outcome == LOSS_OF_SEPARATION:  # (the outcome implies the loss)
        flown = tuple(x if x is not None else los.t for x in landed_at)
    else:
        flown = tuple(x if x is not None and x <= fuel else fuel for x in landed_at)
    return outcome, subkind, flown


class Trajectory(TypedDict):
    """What a recorded run shares with every run type (:meth:`RunRecorder.trajectory`)."""

    landed_at: tuple[int | None, ...]
    los: LossOfSeparation | None
    losses: tuple[LossOfSeparation, ...]
    states: tuple[State, ...]
    arrivals: tuple[tuple[int | None, ...], ...]
    arrival_headings: tuple[tuple[int | None, ...], ...]
    end_t: int


@dataclass
class RunRecorder:
    """The bookkeeping every reference run shares (:func:`simulate`, :func:`models.disturbance.fly`).

    It keeps the trajectory (``states``, ``arrivals``, ``arrival_headings``: time 0 first),
    the landing times, the first loss of separation and the time reached; the runs keep
    only what is theirs (the fuel-free cycle check of :func:`simulate`, the delays of
    :func:`~models.disturbance.fly`).  Mutable, unlike the runs it builds: it is filled
    step by step and read once.  Aircraft already landed in the first state count as
    landed at time 0.
    """

    states: list[State]
    arrivals: list[tuple[int | None, ...]] = field(default_factory=list)
    arrival_headings: list[tuple[int | None, ...]] = field(default_factory=list)
    landed_at: list[int | None] = field(default_factory=list)
    los: LossOfSeparation | None = None
    losses: tuple[LossOfSeparation, ...] = ()
    t: int = 0

    @classmethod
    def start(cls, state: State) -> "RunRecorder":
        """A run at time 0 in ``state``.

        Parameters
        ----------
        state
            The collective state at time 0 (the initial state, or a test's start).

        Returns
        -------
        RunRecorder
            Its trajectory holds ``state`` only; nobody has landed unless already in ``state``.
        """
        return cls([state], [state.positions], [state.headings], [None if p is not None else 0 for p in state.positions])

    def record(self, result: StepResult) -> bool:
        """Record the step ``t → t+1`` (:func:`step`'s result) and advance ``t``.

        Parameters
        ----------
        result
            The step from the last state recorded.

        Returns
        -------
        bool
            Whether the step lost separation (``los`` is then its first loss and the run
            ends); otherwise the aircraft that landed get ``t + 1`` as landing time.
        """
        self.t += 1
        self.states.append(result.state)
        self.arrivals.append(result.arrived)
        self.arrival_headings.append(result.headings)
        if result.losses:
            self.losses = result.losses
            self.los = result.losses[0]
            return True
        for k in result.landed:
            self.landed_at[k] = self.t
        return False

    def classify(self, *, fuel: int, cycle_start: int | None = None) -> tuple[str, str | None, tuple[int, ...]]:
        """:func:`classify` of the run recorded so far.

        Parameters
        ----------
        fuel
            SPEC §8's fuel.
        cycle_start
            The earlier time of a repeated state, if the run ended in a cycle
            (:func:`simulate`; a run under disturbances, which stops at the fuel, has none).

        Returns
        -------
        tuple
            ``(outcome, subkind, flown)``.
        """
        return classify(landed_at=self.landed_at, los=self.los, cycle_start=cycle_start, fuel=fuel)

    def trajectory(self) -> Trajectory:
        """The fields :class:`Run` and :class:`~models.disturbance.DisturbedRun` share, as tuples.

        Returns
        -------
        Trajectory
            Keyword arguments of either run type.
        """
        return Trajectory(landed_at=tuple(self.landed_at), los=self.los, losses=self.losses, states=tuple(self.states),
                          arrivals=tuple(self.arrivals), arrival_headings=tuple(self.arrival_headings), end_t=self.t)


def simulate(
    scenario: Scenario, policy: Policy, *, fuel: int, start: State | None = None, min_distance: float | None = None,
    margins: bool = True,
) -> Run:
    """Run ``policy`` from the initial state and classify the outcome (SPEC §3, §8).

    The run continues past ``fuel`` without fuel until it lands everyone, loses separation
    or repeats a collective state, which splits fuel emergencies into ``livelock`` and
    ``late``.  It always terminates: the collective state space is finite.

    ``start`` replaces the initial state (it is then time 0 of the run, with ``fuel``
    still to fly): property tests and traces start from arbitrary states this way.
    Aircraft already landed in ``start`` count as landed at time 0 (``flown`` 0).
    ``min_distance`` adds the min-distance rule to the separation check (:func:`step`).
    ``margins``: measure ``min_sq`` (an :math:`O(N^2)` pass per step, about 40 % of a run
    at N = 4; the hot callers ask for it only under ``--margins``).
    """
    state = initial_state(scenario) if start is None else start
    run = RunRecorder.start(state)
    seen = {state: 0}
    cycle_start = None
    coords = scenario.lattice.coords
    min_sq = None
    while not state.all_landed:
        result = step(scenario, state, policy(state), run.t, min_distance=min_distance)
        if margins and run.t < fuel:
            closest = step_min_sq(coords, state.positions, result.arrived)
            if closest is not None and (min_sq is None or closest[0] < min_sq):
                min_sq = closest[0]
        if run.record(result):
            break
        state = result.state
        if state.all_landed:
            break
        if state in seen:
            cycle_start = seen[state]
            break
        seen[state] = run.t
    outcome, subkind, flown = run.classify(fuel=fuel, cycle_start=cycle_start)
    return Run(scenario=scenario, fuel=fuel, outcome=outcome, subkind=subkind, flown=flown, cycle_start=cycle_start,
               min_sq=min_sq, min_distance_rule=min_distance, **run.trajectory())
