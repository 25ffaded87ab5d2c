"""Ready-made properties for any resolver or rule table: the public testing kit, part 2.

Each property is a plain function that returns ``None`` when it holds and raises
:class:`PropertyFailure` (an :class:`AssertionError`, so pytest and hypothesis treat it
as a failed test) when it does not.  The message names the property, the scenario and
the state in lattice coordinates, and — for properties about runs — the path of an
``aam-trace/1`` trace (SPEC §9) that ``check-trace`` replays and ``show-trace`` draws.
Under hypothesis the last trace written is the shrunk counterexample: hypothesis
re-runs the minimal example last, and the file name depends only on the property and
the test, so each failing attempt overwrites the previous one.

Traces go to ``trace_dir`` if given, else to ``$AAM_TRACE_DIR``, else to
``<tempdir>/aam-traces``.  A run that starts from a drawn (possibly unreachable) state
is written with the trace's optional ``"start"`` key.

Properties
----------
=========================================  ===============================================
:func:`assert_keeps_separation`            no loss of separation within ``steps`` steps
:func:`assert_moves_are_edges`             every move is a lattice edge, one per airborne
:func:`assert_exactly_one_gives_way`       a table resolves a pairwise conflict one way
:func:`assert_no_livelock_within`          no collective state repeats within ``steps``
:func:`assert_safe`                        everyone lands within the fuel, no LoS
:func:`assert_not_worse_than_optimal`      landing times within a ratio of the optimum
=========================================  ===============================================
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

from models.dynamics import LOSS_OF_SEPARATION, SAFE, Run, simulate, step
from models.errors import InvalidMoveError
from models.lattice import DIRECTION_NAMES
from models.navigation import nav_table
from models.state import Moves, Scenario, State, initial_state
from resolvers.base import Resolver
from resolvers.registry import as_resolver
from resolvers.rules import RightOfWay

from checkers.traces.format import run_to_trace, write_trace

__all__ = [
    "PropertyFailure",
    "Conflict",
    "assert_keeps_separation",
    "assert_moves_are_edges",
    "assert_exactly_one_gives_way",
    "assert_no_livelock_within",
    "assert_safe",
    "assert_not_worse_than_optimal",
    "describe_state",
]


class PropertyFailure(AssertionError):
    """A property does not hold.  ``trace`` is the counterexample document (or ``None``)
    and ``trace_path`` where it was written."""

    def __init__(self, message: str, *, trace: dict | None = None, trace_path: Path | None = None) -> None:
        super().__init__(message)
        self.trace = trace
        self.trace_path = trace_path


@dataclass(frozen=True)
class Conflict:
    """A pairwise conflict as the rule table sees it (SPEC §5).

    ``nominal`` is ``(a_i, a_j)``, the two nominal directions; ``headings`` the two
    last-flown headings (read only by a table whose head-on reference is ``"heading"``);
    ``kind`` is ``"vertex"`` or ``"edge"`` (a swap).  The angle seen by aircraft ``i`` is
    ``60·((a_j − a_i) mod 6)``.
    """

    nominal: tuple[int, int]
    headings: tuple[int, int]
    kind: str = "vertex"

    @property
    def angle(self) -> int:
        """θ seen by the first aircraft, in degrees."""
        return 60 * ((self.nominal[1] - self.nominal[0]) % 6)

    @classmethod
    def between(cls, scenario: Scenario, state: State, i: int, j: int) -> "Conflict | None":
        """The conflict of aircraft ``i`` and ``j`` on their nominal moves in ``state``,
        or ``None`` if they do not conflict (or one has landed).  :math:`O(1)`."""
        from models.dynamics import pair_conflict

        lat = scenario.lattice
        pos, heads = state.positions, state.headings
        if pos[i] is None or pos[j] is None:
            return None
        nav, V = nav_table(lat), lat.size
        a_i = nav[(pos[i] * 6 + heads[i]) * V + scenario.destinations[i]]
        a_j = nav[(pos[j] * 6 + heads[j]) * V + scenario.destinations[j]]
        kind = pair_conflict(pos[i], lat.neighbour(pos[i], a_i), pos[j], lat.neighbour(pos[j], a_j))
        return None if kind is None else cls((a_i, a_j), (heads[i], heads[j]), kind)


# -- reporting ------------------------------------------------------------------------
def describe_state(scenario: Scenario, state: State) -> str:
    """One line per aircraft: position, heading, destination and priority, in coordinates."""
    lat = scenario.lattice
    lines = [f"lattice {lat.spec} ({lat.size} vertices)"]
    for k, (p, h) in enumerate(zip(state.positions, state.headings)):
        dest = lat.coords[scenario.destinations[k]]
        if p is None:
            lines.append(f"  aircraft {k}: landed (destination {dest})")
        else:
            lines.append(
                f"  aircraft {k}: at {lat.coords[p]} heading {60 * h}° {DIRECTION_NAMES[h]}, "
                f"destination {dest}, priority {scenario.priorities[k]}"
            )
    return "\n".join(lines)


def _trace_dir(trace_dir: str | Path | None) -> Path:
    d = Path(trace_dir or os.environ.get("AAM_TRACE_DIR") or Path(tempfile.gettempdir()) / "aam-traces")
    d.mkdir(parents=True, exist_ok=True)
    return d


def _trace_name(prop: str) -> str:
    # PYTEST_CURRENT_TEST is "path::test_name (call)": one file per test and property, so
    # hypothesis's final re-run of the shrunk example is the file left behind.
    test = os.environ.get("PYTEST_CURRENT_TEST", "").split(" ")[0].split("::")[-1]
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{prop}-{test}" if test else prop) + ".json"


def _resolver_doc(resolver: Resolver) -> tuple[str, dict | None]:
    return resolver.name, resolver.describe()


def _rules_name(resolver: Resolver) -> str:
    doc = resolver.describe()
    return f" with rules {doc['name']!r}" if isinstance(doc, dict) and "name" in doc else ""


def _fail(prop: str, headline: str, scenario: Scenario, state: State, *, trace: dict | None, trace_dir) -> None:
    path = None
    parts = [f"{prop}: {headline}", describe_state(scenario, state)]
    if trace is not None:
        path = write_trace(_trace_dir(trace_dir) / _trace_name(prop), trace)
        parts.append(f"trace: {path}   (replay: check-trace {path}; draw: show-trace {path})")
        parts.append(json.dumps(trace, separators=(",", ":")))
    raise PropertyFailure("\n".join(parts), trace=trace, trace_path=path)


def _run_trace(run: Run, resolver: Resolver) -> dict:
    name, rules = _resolver_doc(resolver)
    try:  # with each step's decision record, so show-trace --explain needs no re-simulation
        return run_to_trace(run, resolver=name, rules=rules, decisions=resolver)
    except (RuntimeError, InvalidMoveError):  # a resolver whose records do not explain its moves
        return run_to_trace(run, resolver=name, rules=rules)


def _run(resolver: Resolver, scenario: Scenario, state: State | None, fuel: int) -> tuple[Run, State]:
    start = initial_state(scenario) if state is None else state
    return simulate(scenario, resolver.policy(scenario), fuel=fuel, start=start), start


# -- properties -----------------------------------------------------------------------
def assert_keeps_separation(
    resolver: Resolver,
    scenario: Scenario,
    state: State | None = None,
    *,
    steps: int | None = None,
    fuel: int = 20,
    trace_dir: str | Path | None = None,
) -> None:
    """No loss of separation (SPEC §3) within ``steps`` steps from ``state``.

    Parameters
    ----------
    resolver : Resolver
    scenario : Scenario
    state : State, optional
        Where to start; the initial state (t = 0) if omitted.
    steps : int, optional
        Horizon; ``None`` checks the whole run, fuel-free continuation included, until
        everyone lands or a state repeats.  ``steps=1`` is the local, one-step property.
    fuel : int
        Fuel written into the trace (a loss after ``fuel`` still counts here).

    Raises
    ------
    PropertyFailure
        With the run as a trace.  Cost: one simulation, :math:`O(T·N^2)`.
    """
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    run, start = _run(resolver, scenario, state, max(fuel, steps or 0))
    los = run.los
    if los is None or (steps is not None and los.t > steps):
        return
    lat = scenario.lattice
    where = lat.coords[los.vertex] if los.kind == "vertex" else tuple(lat.coords[v] for v in los.edge)
    _fail(
        "assert_keeps_separation",
        f"aircraft {los.aircraft[0]} and {los.aircraft[1]} lose separation ({los.kind} {where}) "
        f"at t={los.t} under the {resolver.name} resolver{_rules_name(resolver)}",
        scenario,
        start,
        trace=_run_trace(run, resolver),
        trace_dir=trace_dir,
    )


def _bad_move(scenario: Scenario, state: State, moves: Moves) -> str | None:
    if len(moves) != scenario.n:
        return f"{len(moves)} moves for {scenario.n} aircraft"
    try:  # the step is the one place that knows what a legal move is
        step(scenario, state, moves, 0)
    except InvalidMoveError as exc:
        return str(exc)
    return None


def assert_moves_are_edges(
    resolver: Resolver, scenario: Scenario, state: State, *, trace_dir: str | Path | None = None
) -> None:
    """Every airborne aircraft gets one direction along a lattice edge, landed ones ``None``.

    There are no holds and no exits (SPEC §3).  The failure's trace holds only the state
    (time 0, ``"start"`` if not initial) and a violation of kind ``"invalid_move"``;
    ``show-trace`` draws it, and replaying it reproduces the resolver's bug as an
    :class:`~models.errors.InvalidMoveError`.  Cost: one decision.
    """
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    moves = resolver.decide(scenario, state)
    problem = _bad_move(scenario, state, moves)
    if problem is None:
        return
    # A run of no step: the trace format is written by checkers.traces only.
    stopped = Run(
        scenario=scenario, fuel=1, outcome=SAFE, subkind=None, flown=(0,) * scenario.n,
        landed_at=(None,) * scenario.n, los=None, losses=(), states=(state,), arrivals=(state.positions,),
        arrival_headings=(state.headings,), cycle_start=None, end_t=0,
    )
    trace = {
        **_run_trace(stopped, resolver),
        "outcome": "invalid_move",
        "violation": {"kind": "invalid_move", "t": 0, "moves": list(moves), "problem": problem},
    }
    _fail("assert_moves_are_edges", problem, scenario, state, trace=trace, trace_dir=trace_dir)


def assert_exactly_one_gives_way(rules: RightOfWay, conflict: Conflict) -> None:
    """Of the two aircraft of a pairwise conflict, exactly one gives way (SPEC §5 table).

    Neither giving way means both fly into the conflict; both giving way (both turning
    right) is the classic symmetric manoeuvre that can meet again.  Cost: :math:`O(1)`.
    """
    (a_i, a_j), (h_i, h_j) = conflict.nominal, conflict.headings
    gi = rules.gives_way(a_i, a_j, h_i)
    gj = rules.gives_way(a_j, a_i, h_j)
    if gi != gj:
        return
    who = "both give way" if gi else "neither gives way"
    theta_i, theta_j = conflict.angle, (360 - conflict.angle) % 360
    raise PropertyFailure(
        f"assert_exactly_one_gives_way: {who} in a {conflict.kind} conflict under rules {rules.name!r}\n"
        f"  aircraft i: nominal {60 * a_i}° {DIRECTION_NAMES[a_i]}, heading {60 * h_i}°, sees θ={theta_i}° "
        f"-> {rules.action(theta_i // 60)}\n"
        f"  aircraft j: nominal {60 * a_j}° {DIRECTION_NAMES[a_j]}, heading {60 * h_j}°, sees θ={theta_j}° "
        f"-> {rules.action(theta_j // 60)}"
    )


def assert_no_livelock_within(
    resolver: Resolver,
    scenario: Scenario,
    state: State | None = None,
    *,
    steps: int,
    fuel: int = 20,
    trace_dir: str | Path | None = None,
) -> None:
    """No collective state repeats within ``steps`` steps from ``state`` (SPEC §5).

    A repetition is a livelock (the resolver is deterministic, so the run cycles for
    ever); the trace's violation gives the cycle's start.  Cost: one simulation.
    """
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    run, start = _run(resolver, scenario, state, fuel)
    if run.cycle_start is None or run.end_t > steps:
        return
    _fail(
        "assert_no_livelock_within",
        f"the collective state of t={run.cycle_start} repeats at t={run.end_t} (livelock within {steps} steps)",
        scenario,
        start,
        trace=_run_trace(run, resolver),
        trace_dir=trace_dir,
    )


def assert_safe(
    resolver: Resolver,
    scenario: Scenario,
    state: State | None = None,
    *,
    fuel: int = 20,
    trace_dir: str | Path | None = None,
) -> None:
    """Outcome ``safe`` (SPEC §8): everyone lands within ``fuel``, no loss of separation.

    Cost: one simulation.
    """
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    run, start = _run(resolver, scenario, state, fuel)
    if run.outcome == SAFE:
        return
    detail = run.outcome if run.outcome == LOSS_OF_SEPARATION else f"{run.outcome} ({run.subkind})"
    _fail("assert_safe", f"outcome {detail} with fuel {fuel}", scenario, start,
          trace=_run_trace(run, resolver), trace_dir=trace_dir)


def assert_not_worse_than_optimal(
    resolver: Resolver,
    scenario: Scenario,
    *,
    fuel: int = 20,
    max_ratio: float = 1.0,
    slack: int = 0,
    solver: str = "cbc",
    time_limit: float | None = 60.0,
    trace_dir: str | Path | None = None,
) -> None:
    """The resolver's run from take-off is within ``max_ratio × optimum + slack`` (SPEC §7).

    The oracle is :func:`resolvers.strategic.strategic_optimum`, the minimum sum of
    landing times of a conflict-free plan within ``fuel``.  Fails when the resolver is
    not ``safe`` although a plan exists, when its sum of landing times exceeds the bound,
    and — a bug in the oracle or the simulator — when it beats the optimum or is safe
    where the oracle proves a fuel emergency unavoidable.  An ``unknown`` oracle result
    (time limit without proof) checks nothing: it is never taken for an optimum.

    Cost: one simulation and one optimum (shortest-path shortcuts first, a MIP at worst).
    """
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    from resolvers.strategic import INFEASIBLE, OPTIMAL, strategic_optimum

    optimum = strategic_optimum(scenario.lattice, scenario.configuration, fuel=fuel, solver=solver, time_limit=time_limit)
    if optimum.status not in (OPTIMAL, INFEASIBLE):
        return
    run, start = _run(resolver, scenario, None, fuel)
    total = sum(run.flown) if run.outcome == SAFE else None
    if optimum.status == INFEASIBLE:
        if total is None:
            return
        headline = f"the run is safe (Σ landing times {total}) but the oracle proves no plan lands everyone within fuel {fuel}"
    elif total is None:
        headline = f"outcome {run.outcome} where a conflict-free plan lands everyone (optimum Σ landing times {optimum.total})"
    elif total < optimum.total:
        headline = f"Σ landing times {total} beats the proven optimum {optimum.total} (oracle or simulator bug)"
    elif total > max_ratio * optimum.total + slack:
        headline = (
            f"Σ landing times {total} > {max_ratio} × optimum {optimum.total} + {slack} "
            f"(optimal landing times {list(optimum.plan.landing_times)}, the resolver's {list(run.flown)})"
        )
    else:
        return
    _fail("assert_not_worse_than_optimal", headline, scenario, start, trace=_run_trace(run, resolver), trace_dir=trace_dir)
