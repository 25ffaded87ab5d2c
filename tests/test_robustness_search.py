"""The branching explorer (checkers.robustness.search) against the reference of SPEC §10.

models.disturbance.canonical_witnesses enumerates every schedule and re-flies each from
t = 0; the search branches and memoises.  They must give the same witnesses, exactly.
"""

from __future__ import annotations

import pytest

from models.disturbance import Delays, NonCompliance, canonical_witnesses, fly
from models.dynamics import LOSS_OF_SEPARATION
from models.errors import OptionError
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.robustness.search import RobustSearch, SearchStats, refuses_resolver, robust_results

from .helpers import reference_witnesses

LATTICE = parse_lattice("hex:2")


def _agree(n: int, budget: int, indices, resolver_name: str = "implicit") -> dict:
    space = ConfigurationSpace(LATTICE, n, min_len=4)
    resolver = make_resolver(resolver_name)
    search = RobustSearch(LATTICE, resolver, fuel=20)
    counts = {"checked": 0, "los": 0, "fe": 0, "two_delays": 0}
    for index in indices:
        sc = Scenario.of(LATTICE, space.unrank(index))
        ref = reference_witnesses(sc, resolver.policy(sc), fuel=20, budget=budget)
        assert search.witnesses(sc, budget) == ref, index
        counts["checked"] += 1
        counts["los"] += ref.loss_of_separation is not None
        counts["fe"] += ref.fuel_emergency is not None
        counts["two_delays"] += any(w is not None and len(w) == 2 for w in (ref.loss_of_separation, ref.fuel_emergency))
    return counts


def test_every_two_aircraft_configuration_has_the_reference_witnesses():
    counts = _agree(2, 1, range(1050))
    assert counts == {"checked": 1050, "los": 525, "fe": 0, "two_delays": 0}


def test_a_sample_of_three_aircraft_configurations_has_the_reference_witnesses():
    counts = _agree(3, 1, range(0, 13840, 97))
    assert counts["checked"] == 143 and counts["los"] == 132


def test_two_delays_agree_with_the_reference_and_some_witnesses_need_both():
    counts = _agree(2, 2, range(0, 1050, 7))
    assert counts["checked"] == 150 and counts["two_delays"] > 0
    assert _agree(3, 2, range(0, 13840, 1999))["checked"] == 7


def test_collaborative_resolver_agrees_with_the_reference():
    counts = _agree(2, 1, range(0, 1050, 5), "collaborative")
    assert counts["checked"] == 210 and counts["los"] > 0


def test_configuration_0_witness_is_aircraft_1_late_at_t0():
    space = ConfigurationSpace(LATTICE, 2, min_len=4)
    [result] = robust_results(LATTICE, make_resolver("implicit"), [space.unrank(0)], Delays(1), fuel=20)
    assert result.index == 0 and result.witnesses.loss_of_separation == ((0, 1),)
    assert result.witnesses.fuel_emergency is None and not result.robust


def test_noncompliance_outcomes_equal_the_reference_and_the_spec_figures():
    space = ConfigurationSpace(LATTICE, 2, min_len=4)
    resolver = make_resolver("implicit")
    stats = SearchStats()
    results = list(robust_results(LATTICE, resolver, space, NonCompliance(None), fuel=20, stats=stats))
    by_aircraft = [sum(r.noncompliant[i] == LOSS_OF_SEPARATION for r in results) for i in range(2)]
    assert by_aircraft == [187, 246]
    assert sum(r.loss_of_separation for r in results) == 432
    assert sum(r.fuel_emergency for r in results) == 0 and stats.configurations == 1050
    for r in results[::37]:
        sc = Scenario.of(LATTICE, space.unrank(r.index))
        assert r.noncompliant == tuple(fly(sc, resolver.policy(sc), fuel=20, noncompliant=i).outcome for i in range(2))


def test_one_named_noncompliant_aircraft_leaves_the_others_untried():
    space = ConfigurationSpace(LATTICE, 3, min_len=4)
    results = list(robust_results(LATTICE, make_resolver("implicit"), (space.unrank(i) for i in range(40)),
                                  NonCompliance(2), fuel=20))
    assert len(results) == 40 and all(r.noncompliant[:2] == (None, None) and r.noncompliant[2] for r in results)


def test_short_fuel_gives_fuel_emergency_witnesses():
    # fuel 4 on plans of length >= 4: the undisturbed run lands just in time or not at all,
    # and one delay makes the aircraft late.
    space = ConfigurationSpace(LATTICE, 2, min_len=4)
    resolver = make_resolver("implicit")
    search = RobustSearch(LATTICE, resolver, fuel=4)
    fe = 0
    for index in range(0, 1050, 11):
        sc = Scenario.of(LATTICE, space.unrank(index))
        ref = reference_witnesses(sc, resolver.policy(sc), fuel=4, budget=1)
        assert search.witnesses(sc, 1) == ref
        fe += ref.fuel_emergency is not None
    assert fe > 0


def test_a_bounded_memo_is_flushed_and_gives_the_same_answers():
    space = ConfigurationSpace(LATTICE, 2, min_len=4)
    resolver = make_resolver("implicit")
    confs = [space.unrank(i) for i in range(60)]
    stats = SearchStats()
    small = list(robust_results(LATTICE, resolver, confs, Delays(1), fuel=20, stats=stats, max_entries=50))
    assert small == list(robust_results(LATTICE, resolver, confs, Delays(1), fuel=20))
    assert stats.flushes > 10


def test_refusals():
    assert refuses_resolver(make_resolver("strategic", fuel=20), "strategic") is None  # searched per configuration
    assert refuses_resolver(make_resolver("implicit"), "implicit") is None
    sc = Scenario.of(LATTICE, ConfigurationSpace(LATTICE, 2, min_len=4).unrank(0), (1, 0))
    with pytest.raises(OptionError, match="canonical priorities"):
        RobustSearch(LATTICE, make_resolver("implicit"), fuel=20).witnesses(sc, 1)


@pytest.mark.parametrize("name", ["strategic", "collaborative-dynamic"])
def test_resolvers_without_canonical_states_are_searched_per_configuration(name):
    # the strategic planner flies its plan by progress under delays (plan-following, SPEC §10)
    resolver = make_resolver(name, **({"fuel": 20} if name == "strategic" else {}))
    search = RobustSearch(LATTICE, resolver, fuel=20)
    assert not search.shared
    space = ConfigurationSpace(LATTICE, 2, min_len=4)
    counts = {"checked": 0, "los": 0}
    for index in range(0, 1050, 61):
        sc = Scenario.of(LATTICE, space.unrank(index))
        policy = resolver.disturbed_policy(sc)
        for budget in (1, 2):
            # the plain definition: these policies need not be functions of the state alone
            ref = canonical_witnesses(sc, policy, fuel=20, budget=budget)
            assert search.witnesses(sc, budget) == ref, (index, budget)
            counts["checked"] += 1
            counts["los"] += ref.loss_of_separation is not None
        assert search.noncompliant(sc, range(2)) == tuple(
            fly(sc, policy, fuel=20, noncompliant=i).outcome for i in range(2))
    assert counts["checked"] == 36 and counts["los"] > 0
