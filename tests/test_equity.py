"""Equity metrics and the dynamic-priority collaborative resolver."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.dynamics import LossOfSeparation
from models.lattice import parse_lattice
from models.state import Scenario, State, initial_state
from models.traffic import Configuration, ConfigurationSpace, FlightPlan
from resolvers.collaborative import collaborative_decision
from resolvers.dynamic_priority import DynamicPriorityResolver, dynamic_priorities
from resolvers.registry import make_resolver

from checkers.campaigns.executors import run_campaign
from checkers.campaigns.jobs import Job
from checkers.explore import kernel
from checkers.report.equity import EquityTally, gini, gini_of_histogram
from checkers.results import ConfigResult, Tally
from checkers.testing.strategies import states

from .helpers import Hits, scenario_at

HEX2 = parse_lattice("hex:2")


def test_gini_hand_values():
    assert gini([0, 0, 1]) == pytest.approx(2 / 3)  # one of three takes everything: (n-1)/n
    assert gini([2, 2, 2, 2]) == 0.0
    assert gini([1, 3]) == pytest.approx(0.25)  # |1-3|·2 / (2·4·2)
    assert gini([0, 0]) is None and gini_of_histogram({}) is None


@given(st.lists(st.integers(0, 20), min_size=1, max_size=30))
def test_gini_matches_the_sorted_rank_formula(xs):
    g = gini(xs)
    if sum(xs) == 0:
        assert g is None
        return
    n, ys = len(xs), sorted(xs)
    # G = Σ (2i − n − 1) y_i / (n Σ y), i = 1..n, the textbook form.
    expected = sum((2 * i - n - 1) * y for i, y in enumerate(ys, 1)) / (n * sum(ys))
    assert g == pytest.approx(expected)
    assert 0 <= g <= (n - 1) / n + 1e-12


def test_equity_tally_per_rank_and_leaves_out_losses_of_separation():
    space = ConfigurationSpace(HEX2, 2)
    c0, c1 = space.unrank(0), space.unrank(1)
    d = [HEX2.dist(p.origin, p.destination) for p in c0.plans]
    e = [HEX2.dist(p.origin, p.destination) for p in c1.plans]
    tally = EquityTally(HEX2)
    tally.add(ConfigResult(c0, "safe", None, (d[0], d[1] + 2), None, 0.0))
    tally.add(ConfigResult(c1, "safe", None, (e[0] + 1, e[1] + 1), None, 0.0))
    tally.add(ConfigResult(c1, "loss_of_separation", None, (1, 1), LossOfSeparation(1, (0, 1), "vertex", 3), 0.0))
    m = tally.metrics()
    assert m["configurations"] == 2
    assert [(r["rank"], r["mean_extra"], r["std_extra"]) for r in m["by_rank"]] == [(0, 0.5, 0.5), (1, 1.5, 0.5)]
    assert m["gini_pooled"] == pytest.approx(gini([0, 2, 1, 1]))
    assert m["gini_within_mean"] == pytest.approx((gini([0, 2]) + 0.0) / 2)


def test_dynamic_priority_puts_the_most_delayed_aircraft_first():
    # After one step aircraft 0 (fixed priority 0) is one edge closer; aircraft 1 turned
    # and is no closer, so it has accumulated one edge of deviation and now goes first.
    sc, _ = scenario_at(HEX2, [((-2, 0), "E", (2, 0)), ((0, -2), "NE", (0, 2))])
    st_ = State((HEX2.vertex(-1, 0), HEX2.vertex(1, -2)), (0, 5))
    assert HEX2.dist(HEX2.vertex(1, -2), HEX2.vertex(0, 2)) == 4
    assert dynamic_priorities(sc, st_) == (1, 0)
    # Equal deviation: the fixed order; landed aircraft rank last.
    assert dynamic_priorities(sc, initial_state(sc)) == (0, 1)
    assert dynamic_priorities(sc, State((None, HEX2.vertex(0, -2)), (None, 1))) == (1, 0)


#: Both cases must occur: a dynamic order that differs from the fixed one (else the test
#: compares collaborative with itself) and one that equals it.
REORDERED = Hits(25, "dynamic order differs from the fixed one")
SAME_ORDER = Hits(5, "dynamic order is the fixed one")


@REORDERED.require
@SAME_ORDER.require
@settings(max_examples=100, deadline=None)
@given(states(HEX2, n=3), st.data())
def test_dynamic_round_is_the_collaborative_round_under_its_order(drawn, data):
    drawn_sc, st_ = drawn
    # states() starts every plan at the aircraft's position, so nobody is behind and the
    # dynamic order would always be the fixed one: give each aircraft an origin of its own.
    origins = data.draw(st.lists(st.integers(0, HEX2.size - 1), min_size=drawn_sc.n, max_size=drawn_sc.n, unique=True))
    conf = Configuration(tuple(FlightPlan(o, p.destination) for o, p in zip(origins, drawn_sc.configuration.plans)))
    sc = Scenario.of(HEX2, conf, drawn_sc.priorities)
    prio = dynamic_priorities(sc, st_)
    assert sorted(prio) == list(range(sc.n))
    moves = DynamicPriorityResolver().decide(sc, st_)
    agreed = type(sc).of(sc.lattice, sc.configuration, prio)
    assert moves == collaborative_decision(agreed, st_).moves
    if prio == sc.priorities:
        SAME_ORDER()
        assert moves == make_resolver("collaborative").decide(sc, st_)
    else:
        REORDERED()


def test_dynamic_priority_n3_exhaustive_safe_and_registered():
    job = Job.of(lattice=HEX2, n=3, min_len=4, fuel=20, resolver_name="collaborative-dynamic",
                 resolver=make_resolver("collaborative-dynamic"))
    tally, equity = Tally(HEX2), EquityTally(HEX2)
    for r in run_campaign(job, range(13840)):
        tally.add(r)
        equity.add(r)
    assert tally.outcomes["safe"] == 13840
    # regression pin: 1.0637 and the equity figures below are this program's own measurements
    assert tally.inefficiency == pytest.approx(1.0637, abs=1e-4)  # fixed priorities: 1.0548
    # Fixed priorities: the compiled explorer (it equals the simulator, flown distances
    # included: tests/test_kernel.py), whose 13,840 runs took the simulator 3 to 5 s of CPU.
    fixed, space = EquityTally(HEX2), ConfigurationSpace(HEX2, 3, min_len=4)
    for r in kernel.results(space, make_resolver("collaborative"), fuel=20):
        fixed.add(r)
    assert fixed.configurations == len(space) == 13840
    dyn, fix = equity.metrics(), fixed.metrics()
    # With fixed priorities the top aircraft never deviates; dynamic ones make it share.
    assert fix["by_rank"][0]["mean_extra"] == 0.0
    assert dyn["by_rank"][0]["mean_extra"] == pytest.approx(0.0801, abs=1e-4)
    assert dyn["gini_within_mean"] == pytest.approx(0.5438, abs=1e-4)
    assert fix["gini_within_mean"] == pytest.approx(0.6142, abs=1e-4)


def test_the_explorer_checks_the_dynamic_resolver_like_the_simulator():
    space = ConfigurationSpace(HEX2, 3)
    indices = space.sample_indices(1500, 4)
    resolver = make_resolver("collaborative-dynamic")

    def outcomes(engine: str):
        job = Job.of(lattice=HEX2, n=3, min_len=4, fuel=20, resolver_name="collaborative-dynamic",
                     resolver=resolver, engine=engine)
        return [(r.index, r.outcome, r.subkind, r.flown, r.los) for r in run_campaign(job, indices)]

    assert outcomes("explicit") == outcomes("simulate")
