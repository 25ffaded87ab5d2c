"""SPIN's trail as an ``aam-trace/1`` trace (SPEC §9).

``spin -t`` replays pan's trail and prints the model's own lines: one ``CONFIGURATION``
line (origin and destination ids of every aircraft), one ``STEP t`` line per time step
(position and heading of every aircraft, ``255`` for a landed one; positions before
landing, as a trace shows them) and, for a non-progress cycle, SPIN's
``<<<<<START OF CYCLE>>>>>`` marker after the step where the cycle starts.

The trace is not transcribed from the trail: the configuration's canonical index is
recovered from its plans, the configuration is re-simulated with the executable resolver
(:func:`models.dynamics.simulate`) and the run's trace document is built by
:func:`checkers.traces.format.run_to_trace`, so ``check-trace`` replays it by
construction.  What makes the trail count is :func:`run_from_trail`'s check that every
state SPIN printed is the state the simulator reaches at that time, and that the
violation SPIN reported is the run's outcome; any difference is raised as
:class:`TrailMismatch` — two encodings of the rules disagree, a finding, never hidden.
"""

from __future__ import annotations

from dataclasses import dataclass

from models.disturbance import DisturbedRun, fly
from models.dynamics import FUEL_EMERGENCY, LIVELOCK, LOSS_OF_SEPARATION, Run, simulate
from models.errors import TraceError
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace, FlightPlan
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from checkers.traces.format import run_to_trace

from .promela import NONE

__all__ = [
    "CYCLE_MARKER",
    "Trail",
    "TrailMismatch",
    "compare_runs",
    "parse_runs",
    "parse_trail",
    "run_from_trail",
    "trail_to_trace",
    "disturbed_run_from_trail",
    "disturbed_trail_to_trace",
]

CYCLE_MARKER = "<<<<<START OF CYCLE>>>>>"


class TrailMismatch(RuntimeError):
    """SPIN's trail and the executable resolver disagree (a bug in one of the encodings)."""


@dataclass(frozen=True)
class Trail:
    """The printed content of a replayed trail.

    ``steps[t]`` is ``(positions, headings)`` at time ``t`` (``None`` for landed aircraft);
    ``cycle_at`` the time of the state where SPIN's cycle starts (non-progress cycles).
    """

    plans: tuple[FlightPlan, ...]
    steps: tuple[tuple[tuple[int | None, ...], tuple[int | None, ...]], ...]
    cycle_at: int | None = None
    #: The delays SPIN chose (``DELAY t i`` lines), sorted: a schedule of SPEC §10.
    schedule: tuple[tuple[int, int], ...] = ()
    #: The non-compliant aircraft (``NONCOMPLIANT i`` line), if the model has one.
    noncompliant: int | None = None


def _value(x: str) -> int | None:
    v = int(x)
    return None if v == NONE else v


def parse_trail(text: str) -> Trail:
    """Read ``spin -t`` output; :class:`TrailMismatch` if it is not a trail of our model."""
    plans: tuple[FlightPlan, ...] | None = None
    steps: list = []
    cycle_at = None
    delays: list[tuple[int, int]] = []
    noncompliant = None
    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith("DELAY"):
            _, t, i = line.split()
            delays.append((int(t), int(i)))
        elif line.startswith("NONCOMPLIANT"):
            noncompliant = int(line.split()[1])
        elif line.startswith("CONFIGURATION"):
            ids = [int(x) for x in line.split()[1:]]
            plans = tuple(FlightPlan(ids[k], ids[k + 1]) for k in range(0, len(ids), 2))
        elif line.startswith("STEP"):
            fields = line.split()
            t = int(fields[1])
            if t != len(steps):
                raise TrailMismatch(f"the trail's steps are not consecutive: STEP {t} after {len(steps)} steps")
            values = [_value(x) for x in fields[2:]]
            steps.append((tuple(values[0::2]), tuple(values[1::2])))
        elif CYCLE_MARKER in line:
            cycle_at = len(steps) - 1
    if plans is None or not steps:
        raise TrailMismatch("the trail printed no CONFIGURATION or no STEP line (not a trail of this model?)")
    return Trail(plans, tuple(steps), cycle_at, tuple(sorted(delays)), noncompliant)


def parse_runs(text: str) -> list[Trail]:
    """Every ``CONFIGURATION`` block of pan's printed output (:func:`~.runner.every_run`)."""
    blocks: list[list[str]] = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("CONFIGURATION"):
            blocks.append([stripped])
        elif stripped.startswith("STEP") and blocks:
            blocks[-1].append(stripped)
    return [parse_trail("\n".join(block)) for block in blocks]


def compare_runs(
    runs: list[Trail], *, lattice: Lattice, space: ConfigurationSpace, rules: RightOfWay, limit: int = 10
) -> tuple[int, int, list[str]]:
    """Compare SPIN's fuel-free runs with the simulator's: ``(configurations, states, differences)``.

    Each run must have the simulator's arrivals and headings at every time ``0..end_t``,
    and end where the simulator's ends (landing, loss of separation, repeated state).
    At most ``limit`` differences are listed.  Complexity: one simulation per run.
    """
    resolver = ImplicitResolver(rules=rules)
    differences: list[str] = []
    states = 0
    for trail in runs:
        index = space.rank(trail.plans)
        scenario = Scenario.of(lattice, space.unrank(index))
        run = simulate(scenario, resolver.policy(scenario), fuel=1)
        want = tuple(zip(run.arrivals, run.arrival_headings))
        states += len(trail.steps)
        if trail.steps != want and len(differences) < limit:
            t = next((t for t, (a, b) in enumerate(zip(trail.steps, want)) if a != b), min(len(want), len(trail.steps)))
            differences.append(
                f"configuration {index}: SPIN's run has {len(trail.steps)} states, the simulator's {len(want)}; "
                f"first difference at t = {t}: SPIN {trail.steps[t] if t < len(trail.steps) else 'ended'}, "
                f"simulator {want[t] if t < len(want) else 'ended'}"
            )
    return len(runs), states, differences


def run_from_trail(
    trail: Trail, *, lattice: Lattice, space: ConfigurationSpace, rules: RightOfWay, fuel: int, error: str
) -> Run:
    """The simulator's run of the trail's configuration, checked against the trail.

    ``error`` is pan's error line: ``assertion violated !(lost)`` (loss of separation),
    ``assertion violated !(fuel_emergency)`` or ``non-progress cycle``.
    Complexity :math:`O(T·N^2)` for a run of ``T`` steps.
    """
    index = space.rank(trail.plans)
    configuration = space.unrank(index)
    scenario = Scenario.of(lattice, configuration)
    resolver = ImplicitResolver(rules=rules)
    run = simulate(scenario, resolver.policy(scenario), fuel=fuel)
    period = None if run.cycle_start is None else run.end_t - run.cycle_start
    for t, (positions, headings) in enumerate(trail.steps):
        if t <= run.end_t:
            u = t
        elif period is not None:
            # Past the repeated state the run goes round its cycle again; nobody lands on
            # a cycle, so the times cycle_start+1 .. end_t stand for every later lap.
            u = run.cycle_start + 1 + (t - run.cycle_start - 1) % period
        else:
            raise TrailMismatch(f"configuration {index}: SPIN's trail goes on to t = {t}, the run ends at t = {run.end_t}")
        want = (run.arrivals[u], run.arrival_headings[u])
        if (positions, headings) != want:
            raise TrailMismatch(
                f"configuration {index}, t = {t}: SPIN has positions {positions} headings {headings}, "
                f"the simulator {want[0]} {want[1]}"
            )
    last = len(trail.steps) - 1
    if "non-progress cycle" in error:
        if run.subkind != LIVELOCK:
            raise TrailMismatch(f"configuration {index}: SPIN found a non-progress cycle, the simulator {run.outcome}/{run.subkind}")
        if trail.cycle_at is None or trail.cycle_at < run.cycle_start or (last - trail.cycle_at) % period:
            raise TrailMismatch(
                f"configuration {index}: SPIN's cycle (from t = {trail.cycle_at} to {last}) is not the run's "
                f"(from t = {run.cycle_start}, period {period})"
            )
    elif "!(lost)" in error:
        if run.outcome != LOSS_OF_SEPARATION or run.los.t != last:
            raise TrailMismatch(f"configuration {index}: SPIN lost separation at t = {last}, the simulator has {run.outcome} at t = {run.end_t}")
    elif "!(fuel_emergency)" in error:
        if run.outcome != FUEL_EMERGENCY or last != fuel:
            raise TrailMismatch(f"configuration {index}: SPIN ran out of fuel at t = {last}, the simulator has {run.outcome}")
    else:
        raise TrailMismatch(f"configuration {index}: unexpected SPIN error {error!r}")
    return run


def trail_to_trace(
    trail: Trail, *, lattice: Lattice, space: ConfigurationSpace, rules: RightOfWay, fuel: int, min_len: int, error: str
) -> dict:
    """The ``aam-trace/1`` document of the trail's configuration (checked against the trail)."""
    run = run_from_trail(trail, lattice=lattice, space=space, rules=rules, fuel=fuel, error=error)
    resolver = ImplicitResolver(rules=rules)
    return run_to_trace(run, resolver="implicit", rules=resolver.describe(), min_len=min_len, options=resolver.options())


def disturbed_run_from_trail(
    trail: Trail, *, lattice: Lattice, space: ConfigurationSpace, rules: RightOfWay, fuel: int, error: str
) -> DisturbedRun:
    """The reference run (:func:`models.disturbance.fly`) of a disturbed model's trail, checked.

    The trail's configuration is flown under the trail's schedule (``DELAY`` lines) or
    with its non-compliant aircraft, by the reference semantics of SPEC §10; every state
    SPIN printed must be the run's, and the run must end in the violation pan reported
    (``!(lost)``: a loss of separation at SPIN's last step; ``!(fuel_emergency)``: a fuel
    emergency at ``t = fuel``).  :class:`TrailMismatch` otherwise (a tampered schedule, a
    delay of a landed aircraft, or two encodings that disagree).
    """
    index = space.rank(trail.plans)
    scenario = Scenario.of(lattice, space.unrank(index))
    policy = ImplicitResolver(rules=rules).policy(scenario)
    try:
        run = fly(scenario, policy, fuel=fuel, schedule=trail.schedule, noncompliant=trail.noncompliant)
    except TraceError as exc:
        raise TrailMismatch(f"configuration {index}: SPIN's schedule is not one of SPEC §10: {exc}") from None
    want = tuple(zip(run.arrivals, run.arrival_headings))
    if trail.steps != want:
        t = next((t for t, (a, b) in enumerate(zip(trail.steps, want)) if a != b), min(len(want), len(trail.steps)))
        raise TrailMismatch(
            f"configuration {index} under {_what(trail)}: SPIN's run and the reference differ at t = {t} "
            f"(SPIN {trail.steps[t] if t < len(trail.steps) else 'ended'}, reference {want[t] if t < len(want) else 'ended'})"
        )
    if "!(lost)" in error:
        ok = run.outcome == LOSS_OF_SEPARATION
    elif "!(fuel_emergency)" in error:
        ok = run.outcome == FUEL_EMERGENCY and run.end_t == fuel
    else:
        raise TrailMismatch(f"configuration {index}: unexpected SPIN error {error!r} for a disturbed model")
    if not ok:
        raise TrailMismatch(f"configuration {index} under {_what(trail)}: SPIN reported {error!r}, "
                            f"the reference has {run.outcome}")
    return run


def _what(trail: Trail) -> str:
    if trail.noncompliant is not None:
        return f"non-compliant aircraft {trail.noncompliant}"
    return f"delays {[list(d) for d in trail.schedule]}"


def disturbed_trail_to_trace(
    trail: Trail, *, lattice: Lattice, space: ConfigurationSpace, rules: RightOfWay, fuel: int, min_len: int, error: str
) -> dict:
    """The ``aam-trace/1`` witness of a disturbed trail, with its ``"disturbance"`` key.

    ``{"kind": "delay", "schedule": [[t, i], ...]}`` or ``{"kind": "noncompliant",
    "aircraft": i}``, written by :func:`checkers.traces.format.run_to_trace` like every
    witness trace of SPEC §10.
    """
    run = disturbed_run_from_trail(trail, lattice=lattice, space=space, rules=rules, fuel=fuel, error=error)
    resolver = ImplicitResolver(rules=rules)
    # The one witness writer (run_to_trace of a DisturbedRun adds "disturbance").
    return run_to_trace(run, resolver="implicit", rules=resolver.describe(), min_len=min_len,
                        options=resolver.options())
