import pytest

from models.dynamics import FUEL_EMERGENCY, LATE, LOSS_OF_SEPARATION, SAFE, separation_losses, simulate, step
from models.errors import InvalidMoveError
from models.lattice import hex_lattice
from models.state import initial_state

from .helpers import D, scenario_at

HEX3 = hex_lattice(3)


def test_landing_collision_at_a_shared_destination():
    sc, st = scenario_at(HEX3, [((-1, 0), "E", (0, 0)), ((1, 0), "W", (0, 0))])
    res = step(sc, st, (D["E"], D["W"]), 0)
    assert [(loss.t, loss.aircraft, loss.kind, loss.vertex) for loss in res.losses] == [(1, (0, 1), "vertex", HEX3.vertex(0, 0))]
    assert res.landed == (0, 1)  # both land, and landing ones still count for separation


def test_swap_is_an_edge_loss():
    sc, st = scenario_at(HEX3, [((0, 0), "E", (3, 0)), ((1, 0), "W", (-3, 0))])
    res = step(sc, st, (D["E"], D["W"]), 4)
    (los,) = res.losses
    assert (los.t, los.kind, los.edge) == (5, "edge", (HEX3.vertex(0, 0), HEX3.vertex(1, 0)))


def test_following_is_legal():
    sc, st = scenario_at(HEX3, [((0, 0), "E", (3, 0)), ((-1, 0), "E", (2, 0))])
    assert step(sc, st, (D["E"], D["E"]), 0).losses == ()


def test_three_aircraft_rotation_is_legal():
    sc, st = scenario_at(
        HEX3, [((0, 0), "E", (3, 0)), ((1, 0), "NW", (-3, 3)), ((0, 1), "SW", (0, -3))]
    )
    res = step(sc, st, (D["E"], D["NW"], D["SW"]), 0)
    assert res.losses == ()
    assert res.state.positions == (HEX3.vertex(1, 0), HEX3.vertex(0, 1), HEX3.vertex(0, 0))


def test_reported_pair_is_smallest_vertex_before_edge():
    # 1 and 2 swap, 0 and 2 meet at a vertex? no: 0 and 1 meet at a vertex, 1 and 2 swap
    before = (10, 11, 12)
    after = (12, 12, 11)
    losses = separation_losses(before, after, 3)
    assert [(loss.aircraft, loss.kind) for loss in losses] == [((0, 1), "vertex"), ((1, 2), "edge")]
    assert min(losses) == losses[0]


def test_moves_must_be_edges_and_landed_aircraft_do_not_move():
    sc, st = scenario_at(HEX3, [((3, 0), "E", (0, 0))])
    with pytest.raises(InvalidMoveError, match="not a lattice edge"):
        step(sc, st, (D["E"],), 0)
    with pytest.raises(InvalidMoveError):
        step(sc, st, (None,), 0)


def test_fuel_is_inclusive_and_late_versus_safe():
    sc, _ = scenario_at(HEX3, [((-3, 0), "E", (3, 0))])  # 6 edges straight east
    def east(s):
        return tuple(None if p is None else D["E"] for p in s.positions)

    assert simulate(sc, east, fuel=6).outcome == SAFE  # landing at t = F is in time
    run = simulate(sc, east, fuel=5)
    assert (run.outcome, run.subkind, run.flown, run.landed_at) == (FUEL_EMERGENCY, LATE, (5,), (6,))


def test_livelock_is_a_repeated_collective_state():
    sc, st = scenario_at(HEX3, [((0, 0), "E", (3, -3))])
    # a policy that circles a hexagon for ever: turn left every step
    def circle(s):
        return tuple(None if p is None else (h + 1) % 6 for p, h in zip(s.positions, s.headings))

    run = simulate(sc, circle, fuel=20)
    assert run.outcome == FUEL_EMERGENCY and run.subkind == "livelock"
    assert run.states[run.cycle_start] == run.states[-1]
    assert run.cycle_start == 0 and run.end_t == 6
    assert run.flown == (20,)


def test_loss_after_fuel_is_a_late_fuel_emergency():
    sc, _ = scenario_at(HEX3, [((-3, 0), "E", (3, 0)), ((3, 0), "W", (-3, 0))])
    def straight(s):
        return tuple(None if p is None else h for p, h in zip(s.positions, s.headings))

    assert simulate(sc, straight, fuel=3).outcome == LOSS_OF_SEPARATION  # they meet at t = 3
    run = simulate(sc, straight, fuel=2)
    assert (run.outcome, run.subkind) == (FUEL_EMERGENCY, LATE)


def test_initial_heading_is_the_first_nominal_move():
    sc, _ = scenario_at(HEX3, [((0, 0), "W", (1, 1))])
    assert initial_state(sc).headings == (D["E"],)  # tie at 30°: clockwise


def test_a_hold_keeps_vertex_and_heading_is_entered_by_nobody_and_swaps_with_nobody():
    from models.state import HOLD

    # 0 holds at (0,0) heading NE; 1 moves W from (1,0) into it: a vertex loss, not an edge one.
    sc, st = scenario_at(HEX3, [((0, 0), "NE", (3, 0)), ((1, 0), "W", (-3, 0))])
    res = step(sc, st, (HOLD, D["W"]), 0)
    assert [(loss.kind, loss.vertex) for loss in res.losses] == [("vertex", HEX3.vertex(0, 0))]
    assert res.headings[0] == D["NE"] and res.arrived[0] == HEX3.vertex(0, 0)
    # A hold next to a mover that goes elsewhere loses nothing and costs one step of time.
    res = step(sc, st, (HOLD, D["E"]), 0)
    assert res.losses == () and res.state.positions[0] == HEX3.vertex(0, 0)
    with pytest.raises(InvalidMoveError):
        step(sc, st, (HOLD + 1, D["E"]), 0)
