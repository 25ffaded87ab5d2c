"""The strategic MIP (SPEC §7): agreement with an independent joint-state search, the exact
shortcuts against the plain MIP, statuses, hand-checked scenarios, and the resolver."""

from __future__ import annotations

import heapq
import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.dynamics import FUEL_EMERGENCY, LATE, SAFE
from models.lattice import NO_VERTEX, hex_lattice, parse_lattice
from models.traffic import Configuration, ConfigurationSpace
from resolvers.mip import INFEASIBLE, OPTIMAL, UNKNOWN, solve_mip
from resolvers.plans import Plan, plan_is_valid, shortest_path_plan, without_cycles
from resolvers.registry import make_resolver
from resolvers.strategic import StrategicResolver, strategic_optimum

from checkers.results import run_configuration
from checkers.testing.strategies import configurations, lattices

from .helpers import Hits

HEX2 = hex_lattice(2)


def joint_search_optimum(lattice, configuration, fuel):
    """Independent exact method: A* over joint positions of the no-hold, land-and-leave
    dynamics.  Cost of a step = aircraft airborne during it, so a path's cost is the sum of
    landing times; h = Σ remaining distances is consistent.  None if nobody-late is impossible."""
    dests = configuration.destinations
    n = configuration.n

    def h(pos):
        return sum(lattice.dist(p, d) for p, d in zip(pos, dests) if p is not None)

    start = configuration.origins
    tie = itertools.count()  # positions hold None: never compare them
    frontier = [(h(start), 0, next(tie), 0, start)]
    best = {(start, 0): 0}
    while frontier:
        _, g, _, t, pos = heapq.heappop(frontier)
        if all(p is None for p in pos):
            return g
        if best.get((pos, t), g) < g:
            continue
        air = [k for k in range(n) if pos[k] is not None]
        if any(lattice.dist(pos[k], dests[k]) > fuel - t for k in air):
            continue
        choices = [[w for w in lattice.neighbours[pos[k] * 6 : pos[k] * 6 + 6] if w != NO_VERTEX] for k in air]
        for targets in itertools.product(*choices):
            if len(set(targets)) < len(targets):
                continue  # two at one vertex (a landing one counts)
            moved = dict(zip(air, targets))
            if any(moved[i] == pos[j] and moved[j] == pos[i] for i, j in itertools.combinations(air, 2)):
                continue  # swap
            nxt = tuple(None if k not in moved or moved[k] == dests[k] else moved[k] for k in range(n))
            g2 = g + len(air)
            key = (nxt, t + 1)
            if g2 < best.get(key, 1 << 30):
                best[key] = g2
                heapq.heappush(frontier, (g2 + h(nxt), g2, next(tie), t + 1, nxt))
    return None


@st.composite
def small_problems(draw):
    lat = draw(lattices(max_radius=2, max_side=4, max_obstacles=2, min_len=2, min_origins=3))
    conf = draw(configurations(lat, (2, 3), min_len=2))
    longest = max(lat.dist(p.origin, p.destination) for p in conf.plans)
    fuel = longest + draw(st.integers(-1, 3))  # tight fuel, so infeasible cases occur
    return lat, conf, max(fuel, 1)


#: Both answers must occur: agreeing on "infeasible" alone would check little.
INFEASIBLE_AGREED = Hits(10, "both infeasible")
OPTIMUM_AGREED = Hits(40, "both the same optimum")


@INFEASIBLE_AGREED.require
@OPTIMUM_AGREED.require
@settings(max_examples=150, deadline=None)
@given(small_problems())
def test_mip_agrees_with_joint_state_search(problem):
    lat, conf, fuel = problem
    expected = joint_search_optimum(lat, conf, fuel)
    (INFEASIBLE_AGREED if expected is None else OPTIMUM_AGREED)()
    plain = strategic_optimum(lat, conf, fuel=fuel, shortcuts=False)
    fast = strategic_optimum(lat, conf, fuel=fuel)
    for opt in (plain, fast):
        if expected is None:
            assert opt.status == INFEASIBLE and opt.total is None and opt.plan is None
        else:
            assert opt.status == OPTIMAL and opt.total == expected
            assert plan_is_valid(lat, conf, opt.plan, fuel=fuel) and opt.plan.total == expected
    # Only an aircraft farther than its fuel is decided without the MIP.
    assert plain.used_mip or max(lat.dist(p.origin, p.destination) for p in conf.plans) > fuel


@settings(max_examples=40, deadline=None)
@given(configurations(HEX2, (2, 4)))
def test_shortcuts_agree_with_plain_mip_on_hex2(conf):
    fast = strategic_optimum(HEX2, conf, fuel=8)
    plain = strategic_optimum(HEX2, conf, fuel=8, shortcuts=False)
    assert (fast.status, fast.total) == (plain.status, plain.total)
    sp, exhausted = shortest_path_plan(HEX2, conf)
    lower = sum(HEX2.dist(p.origin, p.destination) for p in conf.plans)
    # A conflict-free shortest-path combination exists exactly when the optimum is Σ dist.
    assert exhausted and (sp is not None) == (plain.total == lower)


def test_highs_and_cbc_agree():
    space = ConfigurationSpace(HEX2, 4)
    for conf in space.sample(5, 3):
        a = strategic_optimum(HEX2, conf, fuel=10, shortcuts=False, solver="cbc")
        b = strategic_optimum(HEX2, conf, fuel=10, shortcuts=False, solver="highs")
        # The total a second way (the exact shortcuts, then at most one MIP), not a.total itself.
        expected = strategic_optimum(HEX2, conf, fuel=10).total
        assert expected is not None
        assert (a.status, a.total) == (b.status, b.total) == (OPTIMAL, expected)


def _head_on():
    # Along the row r = 0 both shortest paths are unique and meet at (0, 0) at t = 2.
    return Configuration.from_coords(HEX2, [((-2, 0), (2, 0)), ((2, 0), (-2, 0))])


def test_head_on_needs_one_detour_edge():
    conf = _head_on()
    plan, exhausted = shortest_path_plan(HEX2, conf)
    assert plan is None and exhausted
    opt = strategic_optimum(HEX2, conf, fuel=20)
    assert (opt.status, opt.total, opt.lower_bound) == (OPTIMAL, 9, 9)
    assert sorted(opt.plan.landing_times) == [4, 5]
    mip = solve_mip(HEX2, conf, horizons=[20, 20])
    assert (mip.status, mip.total) == (OPTIMAL, 9)


def test_head_on_without_spare_fuel_is_infeasible_and_flies_late():
    conf = _head_on()
    assert strategic_optimum(HEX2, conf, fuel=4).status == INFEASIBLE
    assert solve_mip(HEX2, conf, horizons=[4, 4]).status == INFEASIBLE
    run = run_configuration(HEX2, conf, StrategicResolver(fuel=4), fuel=4)
    assert (run.outcome, run.subkind) == (FUEL_EMERGENCY, LATE)
    assert sorted(run.run.landed_at) == [4, 5]


def test_time_limit_is_unknown_never_optimal():
    lat = parse_lattice("hex:3")
    conf = ConfigurationSpace(lat, 6, min_len=6).unrank(12345)
    result = solve_mip(lat, conf, horizons=[14] * 6, time_limit=0.001)
    assert result.status == UNKNOWN


def test_without_cycles_cuts_a_loop():
    # One aircraft flies round the triangle (0,0) (1,0) (0,1) once before leaving.
    v = HEX2.vertex
    loop = (v(0, 0), v(1, 0), v(0, 1), v(0, 0), v(-1, 0), v(-2, 0))
    conf = Configuration.from_coords(HEX2, [((0, 0), (-2, 0))])
    assert plan_is_valid(HEX2, conf, Plan((loop,)))
    cut = without_cycles(Plan((loop,)))
    assert cut.paths == ((v(0, 0), v(-1, 0), v(-2, 0)),)
    assert plan_is_valid(HEX2, conf, cut)


def test_resolver_flies_the_optimum():
    resolver = make_resolver("strategic")
    space = ConfigurationSpace(HEX2, 3)
    for conf in space.sample(150, 7):
        result = run_configuration(HEX2, conf, resolver, fuel=20)
        assert result.outcome == SAFE
        assert sum(result.flown) == strategic_optimum(HEX2, conf, fuel=20).total


def test_priorities_change_the_plan_not_the_optimum():
    from models.state import Scenario

    resolver = StrategicResolver()
    conf = ConfigurationSpace(HEX2, 4).unrank(5466)
    totals = set()
    for prio in itertools.permutations(range(4)):
        opt, plan = resolver.plan_for(Scenario.of(HEX2, conf, prio))
        assert plan_is_valid(HEX2, conf, plan, fuel=20)
        totals.add((opt.total, plan.total))
    expected = strategic_optimum(HEX2, conf, fuel=20).total
    assert expected is not None and totals == {(expected, expected)}


def test_bad_solver_is_a_one_line_error():
    from models.errors import OptionError

    with pytest.raises(OptionError, match="unknown MIP solver"):
        StrategicResolver(solver="gurobi")


def test_mip_cases_of_hex2_agree_with_joint_state_search():
    """The hard cases (the shortcuts fail, the MIP decides) of an N = 3 sample, fuel 20."""
    space = ConfigurationSpace(HEX2, 3)
    checked = 0
    for conf in space.sample(1500, 11):
        opt = strategic_optimum(HEX2, conf, fuel=20)
        if opt.used_mip:
            assert opt.total == joint_search_optimum(HEX2, conf, 20)
            checked += 1
    assert checked >= 5
