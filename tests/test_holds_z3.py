"""Holds (SPEC §11) in the Z3 encoding: the symbolic decision and step against the Python ones,
state by state, and BMC (check-safety --engine smt) against the kernel's verdicts at N = 3.

The methods whose facts assume that every step flies an edge (the airborne history of
prove-step --history, the pairwise obligations, the liveness proof) refuse holds.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.dynamics import simulate
from models.errors import RulesError
from models.lattice import parse_lattice
from models.state import HOLD, Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver, implicit_decision
from resolvers.rules import DEFAULT_RULES

from checkers.testing.strategies import rule_tables, states
from tests.test_proofs_conformance import _compare

HEX2 = parse_lattice("hex:2")
FALLBACK = DEFAULT_RULES.with_(hold="fallback", name="hold-fallback")
GIVE_WAY = DEFAULT_RULES.with_(hold="give_way", name="hold-give-way")


@pytest.mark.parametrize("rules", [FALLBACK, GIVE_WAY], ids=lambda r: r.hold)
def test_symbolic_step_equals_python_on_run_states(rules):
    space = ConfigurationSpace(HEX2, 3, min_len=4)
    checked = holding = 0
    resolver = ImplicitResolver(rules=rules)
    for index in (0, 6920, 568, 985):
        sc = Scenario.of(HEX2, space.unrank(index))
        run = simulate(sc, resolver.policy(sc), fuel=20)
        for state in run.states[:-1]:
            _compare(sc, state, rules)
            holding += HOLD in implicit_decision(sc, state, rules).moves
            checked += 1
    assert checked > 15 and (rules is FALLBACK or holding >= 3)


def test_symbolic_step_equals_python_on_the_cornered_fallback_state():
    from tests.test_holds import _cornered

    sc, state = _cornered()
    assert implicit_decision(sc, state, FALLBACK).moves[1] == HOLD
    _compare(sc, state, FALLBACK)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(drawn=states(HEX2, n=st.integers(2, 4)), rules=rule_tables(holds=True))
def test_symbolic_step_equals_python_on_drawn_states_and_hold_tables(drawn, rules):
    scenario, state = drawn
    _compare(scenario, state, rules)


def test_bmc_finds_the_kernels_hold_counterexamples_and_clears_their_fallback_runs():
    # give_way at N = 3: configuration 568 loses separation at t = 4 and 985 livelocks (cycle
    # 1 -> 2); fallback flies both safely.  BMC to depth 6 on these and on two safe ones.
    from proofs.bmc import bmc_configurations

    space = ConfigurationSpace(HEX2, 3, min_len=4)
    confs = [space.unrank(i) for i in (568, 985, 0, 7000)]
    found = {c.index: f for c, f, _ in bmc_configurations(lattice=HEX2, rules=GIVE_WAY, configurations=confs, depth=6)}
    assert (found[568].kind, found[568].t) == ("loss_of_separation", 4)
    assert found[985].kind == "livelock"
    assert found[0] is None and found[7000] is None
    clear = [f for _, f, _ in bmc_configurations(lattice=HEX2, rules=FALLBACK, configurations=confs, depth=6)]
    assert clear == [None] * 4


def test_methods_that_assume_edges_refuse_holds():
    from proofs.encoding import require_encodable
    from proofs.pairwise import prove_pairwise

    require_encodable(GIVE_WAY)  # the decision and the step encode holds
    with pytest.raises(RulesError, match="the pairwise proof covers hold = 'never' only, not 'give_way'"):
        prove_pairwise(lattice=HEX2, rules=GIVE_WAY)
