"""The explicit-state explorer agrees with the reference simulator, configuration by configuration."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.dynamics import simulate
from models.lattice import hex_lattice
from models.state import Scenario
from models.system import CanonicalSystem, Collision, ScenarioSystem, system_for
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver, implicit_decision
from resolvers.implicit_batch import ImplicitBatch
from resolvers.registry import make_resolver
from resolvers.rules import DEFAULT_RULES, GIVE_WAY

from checkers.explore.explorer import Explorer, Stats, shortest_counterexample
from checkers.explore.scenarios import check_all_priorities, explicit_engine, fast_batch
from checkers.explore.vector_explorer import key_layout
from checkers.results import run_configuration
from checkers.testing.strategies import rule_tables, states

from .helpers import Hits

LAT = hex_lattice(2)
IMPLICIT = ImplicitResolver()
#: A documented rule variant with real livelocks on hex:2, N = 3: every angle gives way.
ALL_GIVE_WAY = DEFAULT_RULES.with_(actions=tuple((a, GIVE_WAY) for a in (60, 120, 180, 240, 300)), name="all-give-way")


def _reference(confs, resolver, fuel=20):
    return [(r.outcome, r.subkind, r.flown, r.los) for r in (run_configuration(LAT, c, resolver, fuel=fuel) for c in confs)]


def _explicit(confs, resolver, fuel=20, stats=None):
    return [(r.outcome, r.subkind, r.flown, r.los) for r in
            explicit_engine(lattice=LAT, configurations=confs, resolver=resolver, fuel=fuel, stats=stats)]


@pytest.fixture(scope="module")
def n3():
    return list(ConfigurationSpace(LAT, 3))


def test_fast_path_equals_simulator_on_every_n3_configuration(n3):
    stats = Stats()
    got = _explicit(n3, IMPLICIT, stats=stats)
    assert stats.extra["path"] == "vectorised"
    assert got == _reference(n3, IMPLICIT)
    assert stats.distinct < stats.generated  # states shared between configurations


def test_generic_canonical_path_equals_fast_path_on_n3(n3):
    explorer = Explorer(CanonicalSystem(LAT, IMPLICIT.policy))
    generic = [(o.outcome, o.subkind, o.flown, o.los) for o in explorer.explore((Scenario.of(LAT, c) for c in n3), fuel=20)]
    stats = Stats()
    assert generic == _explicit(n3, IMPLICIT, stats=stats)
    assert (explorer.stats.generated, explorer.stats.distinct) == (stats.generated, stats.distinct)


def test_n4_exact_counts_and_sample_agrees_with_simulator():
    space = ConfigurationSpace(LAT, 4)
    confs = list(space)
    got = _explicit(confs, IMPLICIT)
    outcomes = [g[0] for g in got]
    # regression pin: the N = 4 counts as measured; the simulator check below re-derives every loss
    assert (outcomes.count("safe"), outcomes.count("loss_of_separation"), outcomes.count("fuel_emergency")) == (122_285, 130, 0)
    sample = space.sample_indices(1500, 7)
    los = [i for i, o in enumerate(outcomes) if o == "loss_of_separation"]
    idx = sorted(set(sample) | set(los))
    assert [got[i] for i in idx] == _reference([confs[i] for i in idx], IMPLICIT)


def test_n6_two_word_keys_agree_with_simulator():
    assert key_layout(LAT.size, 5)[1] == 5 and key_layout(LAT.size, 6)[1] == 3  # one word, then two
    space = ConfigurationSpace(LAT, 6)
    confs = [space.unrank(i) for i in space.sample_indices(400, 2)]
    assert _explicit(confs, IMPLICIT) == _reference(confs, IMPLICIT)


def test_livelock_lasso_outcomes_and_fuel_applied_at_the_end(n3):
    resolver = ImplicitResolver(rules=ALL_GIVE_WAY)
    for fuel in (20, 6):
        got = _explicit(n3[:2000], resolver, fuel=fuel)
        assert got == _reference(n3[:2000], resolver, fuel=fuel)
    kinds = [g[1] for g in _explicit(n3, resolver)]
    # regression pin: 30 livelocks, the first at 533, as measured
    assert kinds.count("livelock") == 30 and kinds[533] == "livelock"


def test_collaborative_goes_through_the_generic_shared_state_path(n3):
    # collaborative declares canonical_states (its round reads only positions, headings,
    # destinations and priorities), so it shares states but has no vectorised decision;
    # a planner that keeps per-scenario state (strategic) gets private states.
    resolver = make_resolver("collaborative-greedy")
    assert isinstance(system_for(LAT, resolver), CanonicalSystem) and fast_batch(LAT, resolver, 3) is None
    assert isinstance(system_for(LAT, make_resolver("strategic")), ScenarioSystem)
    confs = n3[::40]
    stats = Stats()
    assert _explicit(confs, resolver, stats=stats) == _reference(confs, resolver)
    assert stats.extra["path"] == "generic"


def test_all_priorities_equal_simulation_of_each_order(n3):
    confs = n3[::97]
    got = list(check_all_priorities(LAT, confs, IMPLICIT, fuel=20))
    assert [c for c, _ in got] == confs and all(not f for _, f in got)  # N = 3: every order safe
    n4 = ConfigurationSpace(LAT, 4)
    conf = n4.unrank(7961)  # loses separation under the canonical order
    ((_, failures),) = check_all_priorities(LAT, [conf], IMPLICIT, fuel=20)
    orders = {p for p, _ in failures}
    assert (0, 1, 2, 3) in orders
    from itertools import permutations

    for p in permutations(range(4)):
        run = simulate(Scenario.of(LAT, conf, p), IMPLICIT.policy(Scenario.of(LAT, conf, p)), fuel=20)
        assert (run.outcome != "safe") == (p in orders)
    # The BFS over all orders at once finds the shortest one, as the per-order walks do.
    system = CanonicalSystem(LAT, IMPLICIT.policy)
    perms = list(permutations(range(4)))
    cex = shortest_counterexample(system, [system.initial(Scenario.of(LAT, conf, p)) for p in perms], depth=20)
    assert isinstance(cex.keys[-1], Collision)
    assert cex.t == failures[0][1].los.t
    assert perms[cex.initial] in orders


def test_bfs_finds_nothing_when_safe(n3):
    system = CanonicalSystem(LAT, IMPLICIT.policy)
    assert shortest_counterexample(system, [system.initial(Scenario.of(LAT, c)) for c in n3[:500]], depth=20) is None


#: Without a conflict both decisions are the nominal moves: count the examples that had one.
DECIDED_CONFLICTS = Hits(10, "a state with a conflict to resolve")


@DECIDED_CONFLICTS.require
@settings(max_examples=150, deadline=None)
@given(states(LAT, n=st.integers(1, 6), any_priorities=True), rule_tables())
def test_batch_decision_equals_implicit_decision(drawn, rules):
    # Drawn tables have lookahead 1 or 2; the batch decision covers both.
    scenario, state = drawn
    order = sorted(range(scenario.n), key=lambda k: scenario.priorities[k])
    P = np.array([[state.positions[k] for k in order]])
    H = np.array([[state.headings[k] for k in order]])
    D = np.array([[scenario.destinations[k] for k in order]])
    moves = ImplicitBatch(LAT, rules).moves(P, H, D)[0]
    decision = implicit_decision(scenario, state, rules)
    ref = decision.moves
    if decision.conflicts or decision.lookahead_conflicts:
        DECIDED_CONFLICTS()
    assert tuple(int(moves[s]) for s in range(len(order))) == tuple(ref[k] for k in order)
