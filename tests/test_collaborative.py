"""The collaborative resolver (SPEC §6): the negotiation round against brute force, a
hand-checked case where the round without backtracking fails, and exact campaign counts."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings

from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE, simulate
from models.lattice import NO_VERTEX, hex_lattice
from models.navigation import nav_table
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.collaborative import (
    CollaborativeGreedyResolver,
    CollaborativeResolver,
    collaborative_decision,
    ranked_options,
)
from resolvers.registry import make_resolver

from checkers.results import run_configuration
from checkers.testing.strategies import lattices, states

from .helpers import every_outcome

HEX2 = hex_lattice(2)


def _options_by_definition(lattice, p, nominal, dest):
    """SPEC §6 read literally: in-lattice moves by (distance after, |turn|, right first)."""

    def key(d):
        u = lattice.neighbours[p * 6 + d]
        left = (d - nominal) % 6
        magnitude = min(left, 6 - left)
        right_first = 0 if left == 0 or left >= 3 else 1  # a 180° turn counts as right
        return (lattice.dist(u, dest), magnitude, right_first)

    dirs = [d for d in range(6) if lattice.neighbours[p * 6 + d] != NO_VERTEX]
    return [(d, lattice.neighbours[p * 6 + d]) for d in sorted(dirs, key=key)]


def _collide(p, u, q, w):
    return u == w or (u == q and w == p)


def _brute_force(scenario, state):
    """The lexicographically least conflict-free rank vector over *all* joint moves, or None."""
    lat = scenario.lattice
    nav = nav_table(lat)
    air = sorted(
        (k for k, p in enumerate(state.positions) if p is not None), key=lambda k: scenario.priorities[k]
    )
    opts = {
        k: _options_by_definition(
            lat,
            state.positions[k],
            nav[(state.positions[k] * 6 + state.headings[k]) * lat.size + scenario.destinations[k]],
            scenario.destinations[k],
        )
        for k in air
    }
    best = None
    for ranks in itertools.product(*(range(len(opts[k])) for k in air)):
        targets = {k: opts[k][r][1] for k, r in zip(air, ranks)}
        if any(
            _collide(state.positions[i], targets[i], state.positions[j], targets[j])
            for i, j in itertools.combinations(air, 2)
        ):
            continue
        if best is None or ranks < best:
            best = ranks
    return air, opts, best


@settings(max_examples=300, deadline=None)
@given(states(lattices(max_radius=2, max_side=4, max_obstacles=3, min_len=1), (1, 6), any_priorities=True))
def test_round_equals_brute_force(drawn):
    scenario, state = drawn
    air, opts, best = _brute_force(scenario, state)
    decision = collaborative_decision(scenario, state)
    for k in air:
        assert list(decision.options[k]) == opts[k]
    if best is None:
        # No conflict-free joint move: serial allocation, recorded as a fallback.
        greedy = collaborative_decision(scenario, state, backtracking=False)
        assert decision.fallback and not decision.conflict_free
        assert decision.moves == greedy.moves
    else:
        assert not decision.fallback and decision.conflict_free
        assert tuple(decision.ranks[k] for k in air) == best
        assert decision.moves == tuple(
            opts[k][decision.ranks[k]][0] if k in air else None for k in range(scenario.n)
        )


@settings(max_examples=200, deadline=None)
@given(states(HEX2, (1, 6), any_priorities=True))
def test_greedy_is_serial_allocation(drawn):
    """Without backtracking, each aircraft in priority order takes its first option free of
    the claims above it, or keeps its first option."""
    scenario, state = drawn
    decision = collaborative_decision(scenario, state, backtracking=False)
    order = sorted(range(scenario.n), key=lambda k: scenario.priorities[k])
    claimed = []
    for k in order:
        p = state.positions[k]
        opts = decision.options[k]
        free = [r for r, (_, u) in enumerate(opts) if not any(_collide(p, u, q, w) for q, w in claimed)]
        assert decision.ranks[k] == (free[0] if free else 0)
        claimed.append((p, opts[decision.ranks[k]][1]))
    assert not decision.fallback


def test_nominal_move_is_ranked_first():
    for p in range(HEX2.size):
        for dest in range(HEX2.size):
            if p != dest:
                for h in range(6):
                    a = nav_table(HEX2)[(p * 6 + h) * HEX2.size + dest]
                    assert ranked_options(HEX2, p, a, dest)[0][0] == a


# Configuration 5466 of N = 4 on hex:2: at t = 3 aircraft 3 sits on the corner (2, 0),
# whose three neighbours are all taken by higher priorities' first claims (aircraft 0
# comes the other way along its best edge, 1 lands on (1, 1), 2 has claimed (1, 0)).
CORNERED = 5466


def test_greedy_round_loses_separation_when_cornered():
    conf = ConfigurationSpace(HEX2, 4).unrank(CORNERED)
    assert [(HEX2.coords[p.origin], HEX2.coords[p.destination]) for p in conf.plans] == [
        ((0, -2), (2, 0)), ((-1, -1), (1, 1)), ((-2, 0), (1, 1)), ((-1, 2), (2, -2)),
    ]
    scenario = Scenario.of(HEX2, conf)
    greedy = simulate(scenario, CollaborativeGreedyResolver().policy(scenario), fuel=20)
    assert greedy.outcome == LOSS_OF_SEPARATION
    assert (greedy.los.t, greedy.los.aircraft, greedy.los.kind) == (4, (0, 3), "edge")
    state = greedy.states[3]
    assert HEX2.coords[state.positions[3]] == (2, 0)
    stuck = collaborative_decision(scenario, state, backtracking=False)
    assert stuck.ranks == (0, 0, 1, 0) and not stuck.conflict_free

    full = simulate(scenario, CollaborativeResolver().policy(scenario), fuel=20)
    assert full.outcome == SAFE and full.flown == (4, 4, 5, 6)
    assert full.states[3] == state  # the same state; backtracking: 2 concedes, 3 takes (1, 0)
    solved = collaborative_decision(scenario, state)
    assert solved.ranks == (0, 0, 2, 1) and solved.conflict_free and not solved.fallback
    assert HEX2.coords[solved.options[3][1][1]] == (1, 0)


def test_registered_and_exhaustive_n3():
    for name in ("collaborative", "collaborative-greedy"):
        outcomes = every_outcome(ConfigurationSpace(HEX2, 3), make_resolver(name))
        assert outcomes[SAFE] == 13_840 and outcomes[LOSS_OF_SEPARATION] == outcomes[FUEL_EMERGENCY] == 0


@pytest.mark.slow
# regression pin: 210 is the count this program measured (README), not derived independently
@pytest.mark.parametrize("name, los", [("collaborative", 0), ("collaborative-greedy", 210)])
def test_exhaustive_n4(name, los):
    resolver = make_resolver(name)
    counts = {}
    for conf in ConfigurationSpace(HEX2, 4):
        r = run_configuration(HEX2, conf, resolver, fuel=20)
        counts[r.outcome] = counts.get(r.outcome, 0) + 1
    assert counts.get(LOSS_OF_SEPARATION, 0) == los
    assert counts.get(SAFE, 0) == 122_415 - los


@pytest.mark.parametrize("name", ["collaborative", "collaborative-greedy"])
def test_explorer_agrees_with_the_simulator(name):
    """The explicit-state explorer shares states across configurations (canonical keys)."""
    from checkers.explore.chunks import simulate_engine
    from checkers.explore.scenarios import explicit_engine

    space = ConfigurationSpace(HEX2, 4)
    confs = [space.unrank(i) for i in sorted(set(space.sample_indices(800, 2)) | {CORNERED})]
    resolver = make_resolver(name)
    fast = [(r.index, r.outcome, r.flown, r.los) for r in explicit_engine(lattice=HEX2, configurations=confs, resolver=resolver, fuel=20)]
    plain = [(r.index, r.outcome, r.flown, r.los) for r in simulate_engine(lattice=HEX2, configurations=confs, resolver=resolver, fuel=20)]
    assert fast == plain
    assert any(o == LOSS_OF_SEPARATION for _, o, _, _ in plain) == (name == "collaborative-greedy")


def test_greedy_counterexample_trace_replays():
    from checkers.traces.format import parse_trace, replay, run_to_trace

    conf = ConfigurationSpace(HEX2, 4).unrank(CORNERED)
    result = run_configuration(HEX2, conf, make_resolver("collaborative-greedy"), fuel=20)
    doc = run_to_trace(result.run, resolver="collaborative-greedy", rules=None, min_len=4)
    assert doc["violation"]["kind"] == "loss_of_separation"
    assert replay(parse_trace(doc, source="test")) == []
