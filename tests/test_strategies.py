"""The public strategies draw exactly what they document, and shrink to small examples.

"Shrink to small" is pinned only where it is the strategies' own doing: the simplest
example (``find`` with a predicate every value satisfies, which hypothesis answers with
its all-zero choice sequence whatever its shrinker's passes) is the documented minimum.
How far the shrinker gets with a predicate that is hard to satisfy (2 aircraft or 3 for
a collision) is hypothesis's heuristic, which changes between versions (6.175 stopped at
3 aircraft where 6.1xx reached 2): such tests assert that the example satisfies the
predicate and lies within the strategy's bounds, and that the small example exists.
"""

import pytest
from hypothesis import HealthCheck, find, given, settings
from hypothesis import strategies as st

from models.dynamics import simulate
from models.errors import ConfigurationError
from models.lattice import hex_lattice, para_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from models.traffic import flight_plans as all_plans
from resolvers.implicit import ImplicitResolver, implicit_decision
from resolvers.rules import DEFAULT_RULES, HEAD_ON, STAND_ON, RightOfWay

from checkers.testing.properties import Conflict
from checkers.testing.strategies import (
    configurations,
    conflicts,
    flight_plans,
    lattices,
    plan_groups,
    reachable_states,
    rule_tables,
    scenarios,
    states,
)

from .helpers import Hits

H2 = hex_lattice(2)
FIND = settings(derandomize=True, database=None, max_examples=3000, suppress_health_check=list(HealthCheck))
#: The paper's table with 180° standing on: every head-on pair collides.
NO_HEAD_ON = ImplicitResolver(rules=DEFAULT_RULES.with_(actions=((60, "give_way"), (120, "give_way"), (180, STAND_ON)), name="no-head-on"))


def loses_separation(resolver, scenario) -> bool:
    return simulate(scenario, resolver.policy(scenario), fuel=20).los is not None


# -- lattices ---------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)  # lattice building can exceed 200 ms on a shared machine
@given(lattices(max_obstacles=4, min_origins=2))
def test_lattices_are_connected_shapes_minus_obstacles_with_enough_origins(lat):
    base_spec = lat.spec.split("-minus-")[0]
    shape, size = base_spec.split(":")
    base = hex_lattice(int(size)) if shape == "hex" else para_lattice(*map(int, size.split("x")))
    assert set(lat.coords) <= set(base.coords)
    assert ("-minus-" in lat.spec) == (lat.size < base.size)
    assert len(plan_groups(lat, 4)) >= 2
    assert lat.to_networkx().number_of_edges() > 0
    # The distance table is complete: a disconnected lattice would have raised.
    assert all(d >= 0 for d in lat.distances)


def test_hex_only_lattices_start_at_the_smallest_radius_with_a_plan():
    # hex:1 has diameter 2 < 4, so the smallest hex lattice with a plan is hex:2.
    assert find(lattices(shapes=("hex",)), lambda _: True, settings=FIND) == H2
    assert find(lattices(shapes=("hex",), min_len=1), lambda _: True, settings=FIND) == hex_lattice(1)


def test_unknown_shape_is_refused():
    with pytest.raises(ValueError):
        lattices(shapes=("square",))


# -- plans and configurations -------------------------------------------------------------
@given(flight_plans(H2, min_len=3))
def test_flight_plans_respect_the_minimum_length(plan):
    assert H2.dist(plan.origin, plan.destination) >= 3


def test_flight_plans_shrink_to_the_first_canonical_plan():
    assert find(flight_plans(H2), lambda _: True, settings=FIND) == all_plans(H2, 4)[0]


@settings(max_examples=100)
@given(configurations(H2, (1, 5)))
def test_configurations_agree_with_the_canonical_enumeration(conf):
    assert 1 <= conf.n <= 5
    assert list(conf.plans) == sorted(conf.plans)
    assert len(set(conf.origins)) == conf.n
    assert ConfigurationSpace(H2, conf.n).unrank(conf.index) == conf


def test_configurations_of_a_count_start_at_index_0_and_counts_at_the_minimum():
    # the simplest configuration of a range of counts is the smallest count's first one
    for bounds, n in [((1, 6), 1), ((3, 6), 3), (3, 3)]:
        conf = find(configurations(H2, bounds), lambda _: True, settings=FIND)
        assert (conf.n, conf.index) == (n, 0), bounds
    conf = find(configurations(H2, (1, 6)), lambda c: c.n >= 3, settings=FIND)
    assert 3 <= conf.n <= 6 and ConfigurationSpace(H2, conf.n).unrank(conf.index) == conf


def test_a_collision_is_found_on_hex2_and_a_two_aircraft_one_exists():
    conf = find(configurations(H2, (1, 4)), lambda c: loses_separation(NO_HEAD_ON, Scenario.of(H2, c)), settings=FIND)
    assert 2 <= conf.n <= 4 and loses_separation(NO_HEAD_ON, Scenario.of(H2, conf))
    # the smallest collision the strategy can reach, found without relying on shrinking
    pair = find(configurations(H2, 2), lambda c: loses_separation(NO_HEAD_ON, Scenario.of(H2, c)), settings=FIND)
    assert pair.n == 2 and loses_separation(NO_HEAD_ON, Scenario.of(H2, pair))


def test_a_collision_is_found_on_any_lattice():
    scenario = find(scenarios(lattices(), (1, 4)), lambda s: loses_separation(NO_HEAD_ON, s), settings=FIND)
    assert 2 <= scenario.n <= 4 and loses_separation(NO_HEAD_ON, scenario)
    # the simplest scenario is one aircraft on the smallest lattice
    simplest = find(scenarios(lattices(), (1, 4)), lambda _: True, settings=FIND)
    assert (simplest.n, simplest.lattice) == (1, H2)


def test_strategy_counts_work_and_impossible_counts_are_refused():
    conf = find(configurations(H2, st.integers(2, 3)), lambda _: True, settings=FIND)
    assert conf.n == 2
    with pytest.raises(ConfigurationError):
        configurations(H2, 13)  # only 12 vertices of hex:2 have a plan of length 4
    with pytest.raises(TypeError):
        configurations(lattices(), 2)  # ids mean nothing without a fixed lattice


# -- states -----------------------------------------------------------------------------
@settings(max_examples=100)
@given(states(lattices(max_obstacles=2, min_len=1), (1, 6), any_priorities=True))
def test_states_are_arbitrary_valid_airborne_states(pair):
    scenario, state = pair
    assert len(set(state.positions)) == scenario.n == len(state.headings)
    assert all(0 <= h < 6 for h in state.headings)
    assert all(p != d for p, d in zip(state.positions, scenario.destinations))
    assert scenario.origins == state.positions
    assert list(scenario.configuration.plans) == sorted(scenario.configuration.plans)
    assert sorted(scenario.priorities) == list(range(scenario.n))


def test_states_reach_unreachable_headings_and_any_priority_order():
    # Heading West at the westmost vertex of hex:2: no run reaches it (no exits).
    west = H2.vertex(-2, 0)
    scenario, state = find(states(H2, (1, 3)), lambda p: west in p[1].positions and p[1].headings[p[1].positions.index(west)] == 3, settings=FIND)
    assert 1 <= scenario.n <= 3 and state.headings[state.positions.index(west)] == 3
    scenario, _ = find(states(H2, 3, any_priorities=True), lambda p: p[0].priorities != (0, 1, 2), settings=FIND)
    assert sorted(scenario.priorities) == [0, 1, 2]


@settings(max_examples=40)
@given(reachable_states(ImplicitResolver(), H2, (1, 4)))
def test_reachable_states_are_states_of_the_run(pair):
    scenario, state = pair
    run = simulate(scenario, ImplicitResolver().policy(scenario), fuel=20)
    assert state in run.states[: max(run.end_t, 1)]
    assert not state.all_landed


# -- rules and conflicts ---------------------------------------------------------------------
@settings(max_examples=100)
@given(rule_tables())
def test_rule_tables_round_trip_through_the_rules_file_format(rules):
    assert RightOfWay.from_dict(rules.to_dict()) == rules
    assert rules.fallback[-1] == 0  # the nominal move: the resolver's last resort always exists


def test_rule_tables_shrink_to_the_default_table():
    assert find(rule_tables(name=DEFAULT_RULES.name), lambda _: True, settings=FIND) == DEFAULT_RULES
    assert find(rule_tables(), lambda _: True, settings=FIND).with_(name=DEFAULT_RULES.name) == DEFAULT_RULES
    other = find(rule_tables(), lambda r: r.action(3) != HEAD_ON, settings=FIND)
    assert other.action(3) != HEAD_ON and RightOfWay.from_dict(other.to_dict()) == other


@given(conflicts())
def test_conflicts_are_geometrically_possible(conflict):
    a_i, a_j = conflict.nominal
    assert a_i != a_j  # θ = 0 never conflicts
    assert conflict.kind == "vertex" or (a_j - a_i) % 6 == 3  # only opposite moves swap


#: Both sides may answer "no conflict": count the examples where they agree on some.
CONFLICTS_FOUND = Hits(8, "a state with a conflict")


@CONFLICTS_FOUND.require
@settings(max_examples=100)
@given(states(H2, (2, 5)))
def test_conflict_between_agrees_with_the_implicit_decision(pair):
    scenario, state = pair
    listed = set(implicit_decision(scenario, state).conflicts)
    if listed:
        CONFLICTS_FOUND()
    found = {
        (i, j)
        for i in range(scenario.n)
        for j in range(i + 1, scenario.n)
        if Conflict.between(scenario, state, i, j) is not None
    }
    assert found == listed
