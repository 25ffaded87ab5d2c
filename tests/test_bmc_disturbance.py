"""Z3 BMC under disturbances (SPEC §10) against the reference semantics (models.disturbance).

Delay Booleans with a cardinality bound, and a non-compliance Boolean per aircraft, in
one unrolling to t = F.  Which witness Z3 picks is its own business: without the
canonical search the tests only require a schedule within the budget that the
reference flies into the same failure; with it, the reference's canonical witness.
"""

from __future__ import annotations

import pytest

from models.disturbance import NonCompliance, fly
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from proofs.bmc import DisturbedBmc
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES

from .helpers import reference_witnesses

HEX2 = parse_lattice("hex:2")
SPACE2 = ConfigurationSpace(HEX2, 2, min_len=4)
#: Violating (0, 15, 45, 51) and robust (3, 9, 36) configurations under one delay.
INDICES = (0, 3, 9, 15, 36, 45, 51)


@pytest.fixture(scope="module")
def bmc():
    return DisturbedBmc(lattice=HEX2, rules=DEFAULT_RULES, n=2, fuel=20, budget=1)


def _reference(index: int, *, fuel: int = 20, budget: int = 1):
    sc = Scenario.of(HEX2, SPACE2.unrank(index))
    return sc, reference_witnesses(sc, ImplicitResolver().policy(sc), fuel=fuel, budget=budget)


def test_bmc_finds_a_one_delay_loss_exactly_where_the_reference_does(bmc):
    violating = robust = 0
    for index in INDICES:
        sc, ref = _reference(index)
        answer = bmc.delays(SPACE2.unrank(index))
        assert (answer.loss_of_separation is None) == (ref.loss_of_separation is None), index
        assert answer.fuel_emergency is None and ref.fuel_emergency is None
        if answer.loss_of_separation is not None:
            # Whatever schedule Z3 chose: within the budget, and the reference flies it into a loss.
            assert len(answer.loss_of_separation) <= 1
            run = fly(sc, ImplicitResolver().policy(sc), fuel=20, schedule=answer.loss_of_separation)
            assert run.outcome == LOSS_OF_SEPARATION
            violating += 1
        else:
            robust += 1
    assert (violating, robust) == (4, 3)


def test_bmc_canonical_witness_equals_the_reference(bmc):
    checked = 0
    for index in (0, 15, 45, 51, 3):
        _, ref = _reference(index)
        answer = bmc.delays(SPACE2.unrank(index), canonical=True)
        assert answer.canonical
        assert answer.result().witnesses == ref
        checked += 1
    assert checked == 5
    assert bmc.delays(SPACE2.unrank(0), canonical=True).loss_of_separation == ((0, 1),)  # SPEC §10


def test_bmc_noncompliance_equals_the_reference(bmc):
    differing = 0
    for index in (0, 3, 8, 43, 51):
        sc = Scenario.of(HEX2, SPACE2.unrank(index))
        ref = tuple(fly(sc, ImplicitResolver().policy(sc), fuel=20, noncompliant=i).outcome for i in range(2))
        answer = bmc.answer(SPACE2.unrank(index), NonCompliance(None))
        assert answer.noncompliant == ref, index
        differing += ref != ("safe", "safe")
    assert differing == 3  # 8 and 51: aircraft 1 non-compliant; 43: aircraft 0


def test_bmc_fuel_emergency_witness_with_short_fuel():
    # Fuel 5 for plans of 4 edges: one delay still lands at t = 5, so two are needed.
    bmc = DisturbedBmc(lattice=HEX2, rules=DEFAULT_RULES, n=2, fuel=5, budget=2)
    checked = 0
    for index in (3, 9):
        conf = SPACE2.unrank(index)
        assert max(HEX2.dist(p.origin, p.destination) for p in conf.plans) == 4
        _, ref = _reference(index, fuel=5, budget=2)
        answer = bmc.delays(conf, canonical=True)
        assert answer.result().witnesses == ref
        assert ref.fuel_emergency is not None and len(ref.fuel_emergency) == 2
        sc = Scenario.of(HEX2, conf)
        assert fly(sc, ImplicitResolver().policy(sc), fuel=5, schedule=answer.fuel_emergency).outcome == FUEL_EMERGENCY
        checked += 1
    assert checked == 2
