"""Hand-worked implicit-resolver scenarios (SPEC §5) with their expected moves."""

from models.dynamics import LOSS_OF_SEPARATION, SAFE, simulate
from models.lattice import hex_lattice, parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver, implicit_decision
from resolvers.registry import make_resolver
from resolvers.rules import DEFAULT_RULES

from .helpers import D, scenario_at

HEX4 = hex_lattice(4)
HEX2 = parse_lattice("hex:2")


def decide(aircraft, lattice=HEX4, rules=DEFAULT_RULES):
    sc, st = scenario_at(lattice, aircraft)
    return implicit_decision(sc, st, rules)


def test_head_on_at_distance_two_west_bound_gives_way():
    dec = decide([((-1, 0), "E", (3, 0)), ((1, 0), "W", (-3, 0))])
    assert dec.nominal == (D["E"], D["W"])
    assert dec.conflicts == ((0, 1),)
    assert dec.give_way == {1}  # heading 180° is in the give-way set, 0° is not
    assert dec.moves == (D["E"], D["NW"])  # right 60° of West


def test_head_on_at_distance_one_is_a_swap_resolved_the_same_way():
    dec = decide([((0, 0), "E", (4, 0)), ((1, 0), "W", (-3, 0))])
    assert dec.conflicts == ((0, 1),)
    assert dec.give_way == {1}
    assert dec.moves == (D["E"], D["NW"])


def test_head_on_north_south_the_south_bound_gives_way():
    # NE (60°) versus SW (240°): the one heading into the south hemisphere turns
    dec = decide([((0, -1), "NE", (0, 3)), ((0, 1), "SW", (0, -3))])
    assert dec.give_way == {1}
    assert dec.moves == (D["NE"], D["W"])


def test_60_degree_crossing_ownship_with_intruder_on_its_left_rear_gives_way():
    # A heads E, B heads NE (θ_A = 60°): A gives way turning right (SE), B stands on
    dec = decide([((-1, 0), "E", (3, 0)), ((0, -1), "NE", (0, 3))])
    assert dec.conflicts == ((0, 1),)
    assert dec.give_way == {0}
    assert dec.moves == (D["SE"], D["NE"])


def test_120_degree_crossing():
    # A heads E, B heads NW (θ_A = 120°, θ_B = 240°): A gives way, B stands on
    dec = decide([((-1, 0), "E", (3, 0)), ((1, -1), "NW", (-3, 3))])
    assert dec.give_way == {0}
    assert dec.moves == (D["SE"], D["NW"])


def test_following_pair_has_no_conflict():
    dec = decide([((0, 0), "E", (3, 0)), ((-1, 0), "E", (2, 0))])
    assert dec.conflicts == () and dec.give_way == frozenset()
    assert dec.moves == (D["E"], D["E"])


def test_three_aircraft_rotation_is_not_a_conflict():
    dec = decide([((0, 0), "E", (4, 0)), ((1, 0), "NW", (-3, 4)), ((0, 1), "SW", (0, -4))])
    assert dec.conflicts == ()
    assert dec.moves == (D["E"], D["NW"], D["SW"])


def test_give_way_into_the_boundary_rechooses():
    # B on the north rim of hex:2 heading W meets A head-on.  Right 60° of W (NW) and
    # right 120° (NE) both leave the lattice, so B takes left 60° (SW).
    dec = decide([((-2, 2), "E", (0, 2)), ((0, 2), "W", (-2, 2))], lattice=HEX2)
    assert dec.give_way == {1}
    assert dec.first_order == (D["E"], D["NW"])
    assert dec.moves == (D["E"], D["SW"])


def test_blocked_give_way_keeps_m1_when_nothing_is_free():
    # hex:2 at t=3 of N=4 configuration 7961 (worked by hand in the README): aircraft 3
    # at (1,1) heading E for (2,0) meets 0 at (2,0) (θ=120°) and gives way; m1 = SW runs
    # into aircraft 1 landing at (1,1) (a swap); right 120° (W) meets aircraft 2's (0,1),
    # left 60° and left 120° leave the lattice: nothing is free, so it keeps m1.
    dec = decide(
        [((2, -1), "NE", (2, 0)), ((1, 0), "E", (1, 1)), ((0, 2), "NW", (0, -2)), ((1, 1), "E", (2, 0))],
        lattice=HEX2,
    )
    assert dec.nominal == (D["NE"], D["NE"], D["SW"], D["SE"])
    assert dec.conflicts == ((0, 3),)
    assert dec.give_way == {3}
    assert dec.first_order[3] == D["SW"]
    assert dec.moves == (D["NE"], D["NE"], D["SW"], D["SW"])


def test_landing_conflict_at_shared_destination_is_resolved():
    # both one edge from the same destination: one lands, the other gives way
    sc, st = scenario_at(HEX4, [((-1, 0), "E", (0, 0)), ((1, 0), "W", (0, 0))])
    run = simulate(sc, ImplicitResolver().policy(sc), fuel=20)
    assert run.outcome == SAFE
    assert run.landed_at[0] == 1 and run.landed_at[1] > 1


def test_the_first_n4_loss_of_separation_on_hex2():
    # index 7961: aircraft 3 gives way to 0 by turning into aircraft 1's edge; its
    # re-choices are blocked by aircraft 2 and the boundary, so it keeps m1 and swaps.
    space = ConfigurationSpace(HEX2, 4)
    conf = space.unrank(7961)
    sc = Scenario.of(HEX2, conf)
    run = simulate(sc, make_resolver("implicit").policy(sc), fuel=20)
    assert run.outcome == LOSS_OF_SEPARATION
    assert (run.los.t, run.los.aircraft, run.los.kind) == (4, (1, 3), "edge")
    assert {HEX2.coords[v] for v in run.los.edge} == {(1, 0), (1, 1)}


def test_outcome_table_n2_and_n3_default_rules():
    # regression pins for the reference simulator (see README "Findings")
    r = make_resolver("implicit")
    for n, safe in [(2, 1_050), (3, 13_840)]:
        outcomes = [simulate(Scenario.of(HEX2, c), r.policy(Scenario.of(HEX2, c)), fuel=20).outcome
                    for c in ConfigurationSpace(HEX2, n)]
        assert outcomes.count(SAFE) == safe == len(outcomes)
