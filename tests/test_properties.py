"""Hypothesis properties of the foundation, built on the public strategies kit."""

from hypothesis import given, settings
from hypothesis import strategies as st

from models.dynamics import OUTCOMES, simulate
from models.lattice import NO_VERTEX, hex_lattice
from models.navigation import initial_direction, nominal_direction
from resolvers.implicit import ImplicitResolver, implicit_decision
from resolvers.rules import DEFAULT_RULES

from checkers.results import Tally, run_configuration
from checkers.testing.strategies import configurations, lattices, scenarios, states
from checkers.traces.format import parse_trace, replay, run_to_trace

from .helpers import Hits

ANY_LATTICE = lattices(max_obstacles=3, min_len=1)


@given(states(ANY_LATTICE, st.integers(1, 6)))
def test_every_implicit_move_is_a_lattice_edge(pair):
    scenario, state = pair
    moves = implicit_decision(scenario, state).moves
    for p, d in zip(state.positions, moves):
        assert d is not None and 0 <= d < 6
        assert scenario.lattice.neighbour(p, d) != NO_VERTEX


@given(states(ANY_LATTICE, 1))
def test_navigation_reduces_distance_by_one(pair):
    scenario, state = pair
    lat = scenario.lattice
    (p,), (h,), (dest,) = state.positions, state.headings, scenario.destinations
    for d in (nominal_direction(lat, p, h, dest), initial_direction(lat, p, dest)):
        nxt = lat.neighbour(p, d)
        assert nxt != NO_VERTEX
        assert lat.dist(nxt, dest) == lat.dist(p, dest) - 1


#: Most drawn states have no conflict: the loop below must still check enough of them.
CONFLICTS_CHECKED = Hits(20, "a pairwise conflict checked")


@CONFLICTS_CHECKED.require
@settings(max_examples=300)
@given(states(hex_lattice(3), st.integers(2, 6)))
def test_exactly_one_aircraft_gives_way_in_each_pairwise_conflict(pair):
    scenario, state = pair
    dec = implicit_decision(scenario, state)
    for i, j in dec.conflicts:
        CONFLICTS_CHECKED()
        a_i, a_j = dec.nominal[i], dec.nominal[j]
        assert DEFAULT_RULES.gives_way(a_i, a_j) != DEFAULT_RULES.gives_way(a_j, a_i)
        # and the give-way set G records exactly that aircraft
        giver = i if DEFAULT_RULES.gives_way(a_i, a_j) else j
        assert giver in dec.give_way
    involved = {k for pair_ in dec.conflicts for k in pair_}
    assert dec.give_way <= involved


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_summary_counts_add_up(data):
    lat = data.draw(lattices(max_radius=2, max_side=4, min_len=3, min_origins=3))
    n = data.draw(st.integers(1, 3))
    confs = data.draw(st.lists(configurations(lat, n, min_len=3), min_size=1, max_size=8))
    fuel = data.draw(st.integers(1, 12))
    tally = Tally(lat)
    resolver = ImplicitResolver()
    for conf in confs:
        tally.add(run_configuration(lat, conf, resolver, fuel=fuel))
    m = tally.metrics()
    o = m["outcomes"]
    assert sum(o[k] for k in OUTCOMES) == m["configurations"] == len(confs)
    assert o["livelock"] + o["late"] == o["fuel_emergency"]
    assert m["p_fuel_emergency"] == o["fuel_emergency"] / len(confs)
    if m["inefficiency"] is not None and o["fuel_emergency"] == 0:
        # nobody beats the shortest path (an aircraft out of fuel counts F, maybe < dist)
        assert m["inefficiency"] >= 1.0


@settings(max_examples=60, deadline=None)
@given(scenarios(None, st.integers(1, 4), min_len=2), st.integers(1, 15))
def test_every_run_replays_from_its_trace(scenario, fuel):
    run = simulate(scenario, ImplicitResolver().policy(scenario), fuel=fuel)
    doc = run_to_trace(run, resolver="implicit", rules=DEFAULT_RULES.to_dict())
    assert replay(parse_trace(doc)) == []
    assert len(doc["steps"]) == run.end_t + 1
    flown_ok = all(f <= fuel for f in run.flown)
    assert flown_ok
