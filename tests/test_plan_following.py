"""Strategic as plan-following under disturbances (SPEC §10, "Plan-following").

The plan's c-th move is flown at the aircraft's c-th undelayed step: a delayed aircraft
flies the rest of its plan a step late, and nobody re-plans.  Hand-checked cases on
hex:2 configurations whose plans are shortest paths (no MIP: fast).
"""

from __future__ import annotations

import pytest

from models.disturbance import PlanFollowing, canonical_witnesses, decide, fly
from models.dynamics import LOSS_OF_SEPARATION, SAFE
from models.lattice import parse_lattice
from models.navigation import nominal_path
from models.state import Scenario, initial_state
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

pytest.importorskip("pulp")

LATTICE = parse_lattice("hex:2")
SPACE2 = ConfigurationSpace(LATTICE, 2, min_len=4)


def _strategic(index: int, space: ConfigurationSpace = SPACE2):
    resolver = make_resolver("strategic")
    sc = Scenario.of(LATTICE, space.unrank(index))
    _, plan = resolver.plan_for(sc)
    return sc, resolver, plan


def _positions(run, k: int) -> list[int]:
    """Aircraft k's vertex at t = 0 .. its landing (positions before removal)."""
    out = []
    for t, arrived in enumerate(run.arrivals):
        if arrived[k] is None:
            break
        out.append(arrived[k])
        if run.landed_at[k] == t:
            break
    return out


def test_without_disturbance_plan_following_flies_the_plan():
    # The plan-following policy and the state-table policy fly the same run.
    checked = 0
    for index in range(0, 1050, 53):
        sc, resolver, plan = _strategic(index)
        following = fly(sc, resolver.disturbed_policy(sc), fuel=20)
        table = fly(sc, resolver.policy(sc), fuel=20)
        assert following.states == table.states and following.outcome == table.outcome
        for k, path in enumerate(plan.paths):
            assert _positions(following, k) == list(path)
        checked += 1
    assert checked == 20


def test_a_delayed_aircraft_flies_the_rest_of_its_plan_a_step_late():
    # Configuration 3: plans (0,1,2,6,11) and (2,5,9,8,7), both shortest paths.
    sc, resolver, plan = _strategic(3)
    assert plan.paths == ((0, 1, 2, 6, 11), (2, 5, 9, 8, 7))
    run = fly(sc, resolver.disturbed_policy(sc), fuel=20, schedule=[(1, 1)])
    assert run.outcome == SAFE
    assert _positions(run, 0) == [0, 1, 2, 6, 11]          # unchanged, lands at t = 4
    assert _positions(run, 1) == [2, 5, 5, 9, 8, 7]        # waits at 5, then the same path
    assert run.landed_at == (4, 5) and run.flown == (4, 5)
    # Two delays of the same aircraft: two steps late.
    run = fly(sc, resolver.disturbed_policy(sc), fuel=20, schedule=[(0, 1), (3, 1)])
    assert _positions(run, 1) == [2, 2, 5, 9, 9, 8, 7] and run.landed_at[1] == 6


def test_plan_following_loses_separation_where_the_plan_has_following():
    # Configuration 0: aircraft 0's plan enters aircraft 1's origin as aircraft 1 leaves it.
    sc, resolver, plan = _strategic(0)
    assert plan.paths[0][1] == plan.paths[1][0] == 1
    policy = resolver.disturbed_policy(sc)
    run = fly(sc, policy, fuel=20, schedule=[(0, 1)])
    assert run.outcome == LOSS_OF_SEPARATION
    assert (run.los.t, run.los.aircraft, run.los.kind, run.los.vertex) == (1, (0, 1), "vertex", 1)
    assert canonical_witnesses(sc, policy, fuel=20, budget=1).loss_of_separation == ((0, 1),)
    # Configuration 3's plans have no following: robust to one delay.
    sc3, resolver3, _ = _strategic(3)
    assert canonical_witnesses(sc3, resolver3.disturbed_policy(sc3), fuel=20, budget=1).robust


def test_noncompliant_aircraft_flies_nominal_the_others_their_plans():
    # Configuration 8: aircraft 1's plan (3,4,5,10,15,11) detours; its nominal flight
    # (3,4,5,6,11) meets aircraft 0, which follows its plan (0,1,2,6,11), at 6 at t = 3.
    sc, resolver, plan = _strategic(8)
    assert plan.paths == ((0, 1, 2, 6, 11), (3, 4, 5, 10, 15, 11))
    assert nominal_path(LATTICE, sc.origins[1], sc.destinations[1]) == (3, 4, 5, 6, 11)
    run = fly(sc, resolver.disturbed_policy(sc), fuel=20, noncompliant=1)
    assert run.outcome == LOSS_OF_SEPARATION
    assert (run.los.t, run.los.aircraft, run.los.vertex) == (3, (0, 1), 6)
    assert _positions(run, 0) == [0, 1, 2, 6] and _positions(run, 1) == [3, 4, 5, 6]
    # Aircraft 0 non-compliant: its nominal flight is its plan here, aircraft 1 follows its own.
    run = fly(sc, resolver.disturbed_policy(sc), fuel=20, noncompliant=0)
    assert run.outcome == SAFE and _positions(run, 1) == list(plan.paths[1])


def test_progress_counts_undelayed_steps_and_state_policies_still_work():
    sc = Scenario.of(LATTICE, SPACE2.unrank(3))
    implicit = make_resolver("implicit").policy(sc)
    seen = []

    def moves(state, progress):
        seen.append(progress)
        return implicit(state)

    run = fly(sc, PlanFollowing(moves), fuel=20, schedule=[(0, 1), (2, 0)])
    assert seen[:4] == [(0, 0), (1, 0), (2, 1), (2, 2)]
    assert run.states == fly(sc, implicit, fuel=20, schedule=[(0, 1), (2, 0)]).states
    state = initial_state(sc)
    assert decide(implicit, state, (0, 0)) == implicit(state)
