import json

from models.lattice import hex_lattice, parse_lattice
from models.navigation import (
    closer_directions,
    initial_direction,
    initial_table,
    is_initial_tie,
    nav_table,
    nominal_direction,
    turn_key,
)

from .helpers import D

HEX2 = parse_lattice("hex:2")


def v(q, r, lat=HEX2):
    return lat.vertex(q, r)


def test_hex2_has_78_exact_bearing_ties():
    ties = sum(is_initial_tie(HEX2, p, d) for p in range(19) for d in range(19) if p != d)
    assert ties == 78


def test_initial_tie_goes_clockwise_of_the_bearing():
    # (0,0) -> (1,1): bearing 30°, E and NE equally close: clockwise is E
    assert closer_directions(HEX2, v(0, 0), v(1, 1)) == (D["E"], D["NE"])
    assert is_initial_tie(HEX2, v(0, 0), v(1, 1))
    assert initial_direction(HEX2, v(0, 0), v(1, 1)) == D["E"]
    # (0,0) -> (-1,-1): bearing 210°, W and SW: clockwise of 210° is W (180°)
    assert initial_direction(HEX2, v(0, 0), v(-1, -1)) == D["W"]
    # (0,0) -> (1,-2): bearing 270° between SW (240°) and SE (300°): clockwise is SW
    assert initial_direction(HEX2, v(0, 0), v(1, -2)) == D["SW"]


def test_initial_direction_is_closest_to_bearing():
    # (-2,0) -> (2,-1): bearing slightly south of east; E is closest though SE is also closer
    assert set(closer_directions(HEX2, v(-2, 0), v(2, -1))) == {D["E"], D["SE"]}
    assert initial_direction(HEX2, v(-2, 0), v(2, -1)) == D["E"]
    # (-2,2) -> (2,-2): straight SE
    assert initial_direction(HEX2, v(-2, 2), v(2, -2)) == D["SE"]


def test_keep_heading_else_smallest_turn():
    p, dest = v(0, 0), v(2, -1)  # D* = {E, SE}
    assert nominal_direction(HEX2, p, D["SE"], dest) == D["SE"]
    assert nominal_direction(HEX2, p, D["NE"], dest) == D["E"]  # right 60 beats right 120
    assert nominal_direction(HEX2, p, D["SW"], dest) == D["SE"]  # left 60 beats left 120
    assert nominal_direction(HEX2, p, D["W"], dest) == D["SE"]  # left 120 beats a 180° turn


def test_turn_ties_go_right_and_u_turn_counts_as_right():
    assert turn_key(D["NE"], D["E"]) < turn_key(D["NE"], D["NW"])  # right 60 before left 60
    assert turn_key(D["E"], D["SW"]) < turn_key(D["E"], D["NW"])  # right 120 before left 120
    assert turn_key(D["E"], D["W"]) == (3, 0)


def test_tie_to_the_right_on_a_lattice_with_obstacles(tmp_path):
    # With the NE neighbour of the origin missing, D* can hold two directions 120° apart;
    # an aircraft heading between them must turn right.
    full = hex_lattice(2)
    f = tmp_path / "hole.json"
    f.write_text(json.dumps([list(c) for c in full.coords if c != (0, 1)]))
    lat = parse_lattice(str(f))
    found = 0
    for p in range(lat.size):
        for dest in range(lat.size):
            if p == dest:
                continue
            cands = closer_directions(lat, p, dest)
            for h in range(6):
                if h in cands:
                    continue
                lefts = [d for d in cands if turn_key(h, d)[1] == 1]
                rights = [d for d in cands if turn_key(h, d)[1] == 0]
                for left in lefts:
                    for r in rights:
                        if turn_key(h, left)[0] == turn_key(h, r)[0] == min(turn_key(h, d)[0] for d in cands):
                            found += 1
                            assert nominal_direction(lat, p, h, dest) == r
    assert found > 0


def test_tables_equal_functions():
    lat = hex_lattice(2)
    nav, init = nav_table(lat), initial_table(lat)
    V = lat.size
    for p in range(V):
        for dest in range(V):
            if p == dest:
                continue
            assert init[p * V + dest] == initial_direction(lat, p, dest)
            for h in range(6):
                assert nav[(p * 6 + h) * V + dest] == nominal_direction(lat, p, h, dest)


def test_free_flight_is_a_straight_line_with_at_most_one_turn():
    V = HEX2.size
    init = initial_table(HEX2)
    nav = nav_table(HEX2)
    for o in range(V):
        for dest in range(V):
            if o == dest:
                continue
            p, h, turns, steps = o, init[o * V + dest], 0, 0
            while p != dest:
                d = nav[(p * 6 + h) * V + dest]
                turns += d != h
                p, h, steps = HEX2.neighbour(p, d), d, steps + 1
            assert steps == HEX2.dist(o, dest)
            assert turns <= 1


def test_nominal_path_is_the_run_of_an_aircraft_flying_alone():
    """The one free flight (models.navigation.nominal_path) is the reference simulator's run of
    one aircraft, for every plan of hex:2, and the SMC sampler's and the hypothesis kit's paths."""
    import pytest

    from models.dynamics import simulate
    from models.navigation import nominal_path
    from models.state import Scenario
    from models.traffic import Configuration, FlightPlan
    from resolvers.implicit import ImplicitResolver

    from checkers.smc.conflicts import nominal_paths
    from checkers.testing import strategies

    lat = parse_lattice("hex:2")
    plans = [FlightPlan(o, d) for o in range(lat.size) for d in range(lat.size) if o != d]
    rows = nominal_paths(lat, plans)
    resolver = ImplicitResolver()
    for plan, row in zip(plans, rows.tolist()):
        path = nominal_path(lat, plan.origin, plan.destination)
        sc = Scenario.of(lat, Configuration((plan,)))
        run = simulate(sc, resolver.policy(sc), fuel=20)
        assert path == tuple(a[0] for a in run.arrivals)
        assert len(path) == lat.dist(plan.origin, plan.destination) + 1
        assert tuple(v for v in row if v >= 0) == path == strategies.nominal_path(lat, plan)
    assert len(plans) == 19 * 18
    with pytest.raises(ValueError, match="destination other than its origin"):
        nominal_path(lat, 3, 3)
