"""Rule variants of the implicit resolver: two-step look-ahead, head-on judged by heading."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings

from models.dynamics import LOSS_OF_SEPARATION, simulate
from models.errors import RulesError
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver, implicit_decision
from resolvers.rules import DEFAULT_RULES, RightOfWay, load_rules

from checkers.campaigns.executors import run_campaign
from checkers.campaigns.jobs import Job
from checkers.results import Tally
from checkers.testing.strategies import states
from checkers.traces.format import parse_trace, replay, run_to_trace

from .helpers import D, Hits, scenario_at

HEX2 = parse_lattice("hex:2")
AHEAD = DEFAULT_RULES.with_(lookahead=2, name="lookahead-2")
BY_HEADING = DEFAULT_RULES.with_(head_on_reference="heading", name="head-on-by-heading")

# A free at t=0 -> 1 but both reach (0,0) at t=2: A east-bound from (-2,0), B north-east
# bound from (0,-2).  Seen from A the intruder comes at 60°: A gives way; B sees 300°.
CROSSING = [((-2, 0), "E", (2, 0)), ((0, -2), "NE", (0, 2))]


def test_two_step_conflict_makes_the_give_way_aircraft_turn_now():
    sc, st = scenario_at(HEX2, CROSSING)
    plain = implicit_decision(sc, st, DEFAULT_RULES)
    assert plain.conflicts == () and plain.give_way == frozenset()
    assert plain.moves == (D["E"], D["NE"])
    ahead = implicit_decision(sc, st, AHEAD)
    assert ahead.conflicts == () and ahead.lookahead_conflicts == ((0, 1),)
    assert ahead.give_way == {0}
    assert ahead.moves == (D["SE"], D["NE"])  # right 60° of East, now


def test_a_pair_in_conflict_now_is_not_judged_again_two_steps_ahead():
    # Head-on at distance 2: the coming moves conflict; the look-ahead adds nothing.
    sc, st = scenario_at(HEX2, [((-1, 0), "E", (2, 0)), ((1, 0), "W", (-2, 0))])
    a, b = implicit_decision(sc, st, DEFAULT_RULES), implicit_decision(sc, st, AHEAD)
    assert b.conflicts == a.conflicts == ((0, 1),)
    assert b.lookahead_conflicts == ()
    assert b.moves == a.moves == (D["E"], D["NW"])


def test_an_aircraft_landing_next_step_has_no_second_move():
    # B lands at (0,0) at t=1; A would be there at t=2 but B has left the airspace.
    sc, st = scenario_at(HEX2, [((-2, 0), "E", (2, 0)), ((0, -1), "NE", (0, 0))])
    assert implicit_decision(sc, st, AHEAD).lookahead_conflicts == ()


#: The look-ahead must actually add a conflict in enough examples, or the test is the plain table's.
LOOKAHEAD_SEEN = Hits(3, "a look-ahead conflict")


@LOOKAHEAD_SEEN.require
@settings(max_examples=150, deadline=None)
@given(states(HEX2, n=3))
def test_look_ahead_only_adds_give_way_aircraft(drawn):
    sc, st = drawn
    a, b = implicit_decision(sc, st, DEFAULT_RULES), implicit_decision(sc, st, AHEAD)
    assert a.nominal == b.nominal and a.conflicts == b.conflicts
    assert a.give_way <= b.give_way
    if not b.lookahead_conflicts:
        assert b.moves == a.moves and b.give_way == a.give_way
    else:
        LOOKAHEAD_SEEN()
    assert set(b.lookahead_conflicts).isdisjoint(b.conflicts)


def test_rules_file_lookahead_key(tmp_path):
    f = tmp_path / "ahead.toml"
    f.write_text('name = "ahead"\nlookahead = 2\n')
    rules = load_rules(f)
    assert rules.lookahead == 2 and rules.to_dict()["lookahead"] == 2
    assert RightOfWay.from_dict(rules.to_dict()) == rules
    assert "lookahead" not in DEFAULT_RULES.to_dict()  # default documents are unchanged
    for bad in ("3", "true", '"2"'):
        f.write_text(f"lookahead = {bad}\n")
        with pytest.raises(RulesError, match="lookahead must be 1 or 2"):
            load_rules(f)


def test_a_look_ahead_trace_replays_with_its_rules():
    sc, _ = scenario_at(HEX2, CROSSING)
    sc = Scenario.of(HEX2, sc.configuration)
    resolver = ImplicitResolver(rules=AHEAD)
    run = simulate(sc, resolver.policy(sc), fuel=20)
    doc = json.loads(json.dumps(run_to_trace(run, resolver="implicit", rules=resolver.describe())))
    assert doc["rules"]["lookahead"] == 2
    assert replay(parse_trace(doc)) == []
    # Replayed under the default rules the first step differs, so the key is really read.
    doc["rules"].pop("lookahead")
    assert replay(parse_trace(doc)) != []


def _tally(rules: RightOfWay, n: int) -> Tally:
    job = Job.of(lattice=HEX2, n=n, min_len=4, fuel=20, resolver_name="implicit", resolver=ImplicitResolver(rules=rules))
    tally = Tally(HEX2)
    for r in run_campaign(job, range(len(ConfigurationSpace(HEX2, n)))):
        tally.add(r)
    return tally


def test_look_ahead_n3_exhaustive_is_safe_and_a_little_less_efficient():
    t = _tally(AHEAD, 3)
    assert t.outcomes["safe"] == 13840
    # regression pin: measured by this program, not derived independently
    assert t.inefficiency == pytest.approx(1.0793, abs=1e-4)  # default rules: 1.0777


def test_head_on_by_last_heading_loses_separation_with_three_aircraft():
    t = _tally(BY_HEADING, 3)
    # regression pin: 117 of 13,840, as measured (README)
    assert t.outcomes[LOSS_OF_SEPARATION] == 117 and t.outcomes["fuel_emergency"] == 0


@pytest.mark.slow
# regression pin: the N = 4 counts as measured (README)
@pytest.mark.parametrize("rules, los", [(AHEAD, 49), (BY_HEADING, 3185), (DEFAULT_RULES, 130)])
def test_variant_counts_n4(rules, los):
    t = _tally(rules, 4)
    assert t.outcomes[LOSS_OF_SEPARATION] == los and t.outcomes["fuel_emergency"] == 0
