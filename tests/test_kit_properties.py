"""The ready-made properties: hold where they should, fail with readable, replayable traces."""

import json
from pathlib import Path

import pytest
from hypothesis import example, find, given, settings

from models.lattice import hex_lattice
from models.state import Scenario, State, initial_state
from models.traffic import Configuration
from resolvers.base import Resolver
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES, GIVE_WAY, STAND_ON, RightOfWay, load_rules

from checkers.cli.check_trace import check_trace_main
from checkers.cli.show_trace import show_trace_main
from checkers.testing.properties import (
    Conflict,
    PropertyFailure,
    assert_exactly_one_gives_way,
    assert_keeps_separation,
    assert_moves_are_edges,
    assert_no_livelock_within,
    assert_not_worse_than_optimal,
    assert_safe,
)
from checkers.testing.strategies import configurations, rule_tables, states
from checkers.traces.format import load_trace, parse_trace, replay

from .helpers import Hits

H2 = hex_lattice(2)
DEFAULT = ImplicitResolver()
NO_HEAD_ON_RULES = DEFAULT_RULES.with_(actions=((60, GIVE_WAY), (120, GIVE_WAY), (180, STAND_ON)), name="no-head-on")
NO_HEAD_ON = ImplicitResolver(rules=NO_HEAD_ON_RULES)
WEAK_RULES = load_rules(Path(__file__).resolve().parents[1] / "examples" / "weak-rules.toml")
#: Head-on along the E-W axis through the centre: they meet at (0, 0) at t = 2.
HEAD_ON = Scenario.of(H2, Configuration.from_coords(H2, [((-2, 0), (2, 0)), ((2, 0), (-2, 0))]))


class AlwaysEast(Resolver):
    """A broken resolver: everyone flies East, even off the lattice."""

    name = "always-east"

    def decide(self, scenario, state):
        return tuple(None if p is None else 0 for p in state.positions)


class Circler(Resolver):
    """Turns left every step: an aircraft at the centre flies a hexagon for ever."""

    name = "circler"

    def decide(self, scenario, state):
        return tuple(None if p is None else (h + 1) % 6 for p, h in zip(state.positions, state.headings))


# -- keeps separation ---------------------------------------------------------------------
def test_head_on_without_a_head_on_rule_collides_at_the_centre(tmp_path):
    with pytest.raises(PropertyFailure) as info:
        assert_keeps_separation(NO_HEAD_ON, HEAD_ON, trace_dir=tmp_path)
    failure = info.value
    assert "aircraft 0 and 1 lose separation (vertex (0, 0)) at t=2" in str(failure)
    assert "with rules 'no-head-on'" in str(failure)
    assert "aircraft 0: at (-2, 0) heading 0° E, destination (2, 0), priority 0" in str(failure)
    assert failure.trace_path.parent == tmp_path and failure.trace_path.is_file()
    assert failure.trace["violation"]["vertex"] == [0, 0]
    assert "start" not in failure.trace  # it starts at t = 0: a plain check-safety trace
    assert replay(load_trace(failure.trace_path)) == []
    assert json.loads(str(failure).splitlines()[-1]) == failure.trace


def test_separation_horizon_and_the_default_head_on_rule(tmp_path):
    assert_keeps_separation(NO_HEAD_ON, HEAD_ON, steps=1, trace_dir=tmp_path)  # the loss is at t = 2
    assert_keeps_separation(DEFAULT, HEAD_ON, trace_dir=tmp_path)
    assert_safe(DEFAULT, HEAD_ON, trace_dir=tmp_path)
    with pytest.raises(PropertyFailure, match="assert_safe: outcome loss_of_separation"):
        assert_safe(NO_HEAD_ON, HEAD_ON, trace_dir=tmp_path)


#: The checks run only when the property fails: count the failures.
#: About one drawn state in fifteen fails within 3 steps: 150 examples make ~10.
FAILURES_CHECKED = Hits(3, "a failure whose trace was replayed")


# Three head-on encounters the table cannot resolve make the replay check run at least three
# times whatever the draws (random states fail in 13 to 42 of 150 draws, but once in a
# default suite only one did).
_HEAD_ONS = (HEAD_ON, Scenario.of(H2, HEAD_ON.configuration, (1, 0)),
             Scenario.of(H2, Configuration.from_coords(H2, [((0, -2), (0, 2)), ((0, 2), (0, -2))])))


@FAILURES_CHECKED.require
@settings(max_examples=150, deadline=None)
@given(states(H2, (2, 4)))
@example((_HEAD_ONS[0], initial_state(_HEAD_ONS[0])))
@example((_HEAD_ONS[1], initial_state(_HEAD_ONS[1])))
@example((_HEAD_ONS[2], initial_state(_HEAD_ONS[2])))
def test_failures_from_arbitrary_states_replay_from_their_start(tmp_path_factory, pair):
    scenario, state = pair
    try:
        assert_keeps_separation(NO_HEAD_ON, scenario, state, steps=3, trace_dir=tmp_path_factory.getbasetemp())
    except PropertyFailure as failure:
        FAILURES_CHECKED()
        trace = parse_trace(failure.trace)
        assert trace.start == state or (trace.start is None and failure.trace["steps"][0]["t"] == 0)
        assert failure.trace["violation"]["t"] <= 3
        assert replay(trace) == []


def test_a_shrunk_unreachable_counterexample_replays_from_its_start(tmp_path):
    # What the kit guarantees of a counterexample hypothesis hands back, however far its
    # shrinker got (6.175 stops at 3 aircraft where older versions reached 2): the state is
    # one the strategy may draw, it fails the property, and its trace replays from that
    # state, not from t = 0.  How small it is belongs to hypothesis, not to us.
    def fails(pair):
        try:
            assert_keeps_separation(NO_HEAD_ON, *pair, steps=1, trace_dir=tmp_path)
        except PropertyFailure:
            return True
        return False

    scenario, state = find(states(H2, (2, 5)), fails, settings=settings(derandomize=True, database=None, max_examples=5000))
    assert 2 <= scenario.n <= 5 and len(state.positions) == scenario.n
    assert state.positions == scenario.origins and len(set(state.positions)) == scenario.n
    with pytest.raises(PropertyFailure) as info:
        assert_keeps_separation(NO_HEAD_ON, scenario, state, steps=1, trace_dir=tmp_path)
    assert info.value.trace["violation"]["kind"] == "loss_of_separation"
    assert info.value.trace["violation"]["t"] == 1  # within the one step asked for
    trace = load_trace(info.value.trace_path)
    # "start" is written unless the state is the scenario's own t = 0 state (which
    # hypothesis may well hand back); either way the trace's first step is that state.
    assert trace.start == (None if state == initial_state(scenario) else state)
    first = trace.document["steps"][0]
    assert first["positions"] == [list(H2.coords[v]) for v in state.positions]
    assert first["headings"] == list(state.headings) and len(trace.document["steps"]) == 2
    assert replay(trace) == []


def test_a_start_state_survives_the_trace_file(tmp_path):
    state = State(positions=(H2.vertex(-1, 0), H2.vertex(1, 0)), headings=(0, 3))
    with pytest.raises(PropertyFailure) as info:
        assert_keeps_separation(NO_HEAD_ON, HEAD_ON, state, steps=1, trace_dir=tmp_path)
    trace = load_trace(info.value.trace_path)
    assert trace.start == state
    assert info.value.trace["start"] == {"positions": [[-1, 0], [1, 0]], "headings": [0, 3]}
    assert replay(trace) == []
    assert check_trace_main([str(info.value.trace_path)]) == 0
    # Tampering with the start state is caught: the replay no longer matches.
    doc = dict(info.value.trace, start={"positions": [[-2, 0], [1, 0]], "headings": [0, 3]})
    assert replay(parse_trace(doc)) != []


# -- moves are edges ------------------------------------------------------------------------
def test_a_move_off_the_lattice_is_reported_with_the_state(tmp_path, capsys):
    scenario = Scenario.of(H2, Configuration.from_coords(H2, [((2, 0), (-2, 0))]))
    state = State(positions=(H2.vertex(2, 0),), headings=(0,))
    with pytest.raises(PropertyFailure, match=r"aircraft 0 at \(2, 0\) was given move 0, which is not a lattice edge") as info:
        assert_moves_are_edges(AlwaysEast(), scenario, state, trace_dir=tmp_path)
    trace = load_trace(info.value.trace_path)
    assert trace.start == state  # heading East: not the initial state (which heads West)
    assert trace.document["violation"]["kind"] == "invalid_move"
    assert show_trace_main([str(info.value.trace_path)]) == 0
    assert "INVALID MOVE at t=0: aircraft 0 at (2, 0)" in capsys.readouterr().out


@settings(max_examples=100)
@given(rule_tables(), states(H2, (1, 6)))
def test_every_rule_table_moves_along_edges_in_every_state(rules, pair):
    assert_moves_are_edges(ImplicitResolver(rules=rules), *pair)


# -- exactly one gives way ---------------------------------------------------------------------
ALL_CONFLICTS = [
    Conflict((a, b), (h, g), kind)
    for a in range(6)
    for b in range(6)
    if a != b
    for kind in (("vertex", "edge") if (b - a) % 6 == 3 else ("vertex",))
    for h in range(6)
    for g in range(6)
]


def test_the_paper_table_resolves_every_pairwise_conflict_one_way():
    assert len(ALL_CONFLICTS) == (30 + 6) * 36
    for conflict in ALL_CONFLICTS:
        assert_exactly_one_gives_way(DEFAULT_RULES, conflict)


def test_both_and_neither_giving_way_are_reported():
    both = DEFAULT_RULES.with_(actions=((60, GIVE_WAY), (120, GIVE_WAY), (180, GIVE_WAY)), name="both")
    with pytest.raises(PropertyFailure, match="both give way in a edge conflict under rules 'both'"):
        assert_exactly_one_gives_way(both, Conflict((0, 3), (0, 3), "edge"))
    with pytest.raises(PropertyFailure, match=r"neither gives way .*\n.*sees θ=180° -> stand_on"):
        assert_exactly_one_gives_way(NO_HEAD_ON_RULES, Conflict((2, 5), (2, 5)))
    # The heading reference reads the last-flown heading, not the nominal direction.
    by_heading = DEFAULT_RULES.with_(head_on_reference="heading")
    assert_exactly_one_gives_way(by_heading, Conflict((0, 3), (3, 0)))
    with pytest.raises(PropertyFailure, match="neither"):
        assert_exactly_one_gives_way(by_heading, Conflict((0, 3), (0, 0)))


# -- livelock -----------------------------------------------------------------------------------
def test_a_circling_resolver_livelocks_after_six_steps(tmp_path):
    scenario = Scenario.of(H2, Configuration.from_coords(H2, [((0, 0), (2, -2))]))
    state = State(positions=(H2.vertex(0, 0),), headings=(5,))  # first move: East
    with pytest.raises(PropertyFailure, match="the collective state of t=0 repeats at t=6") as info:
        assert_no_livelock_within(Circler(), scenario, state, steps=20, trace_dir=tmp_path)
    violation = info.value.trace["violation"]
    assert (violation["kind"], violation["cycle_start"], violation["t"]) == ("livelock", 0, 6)
    assert_no_livelock_within(Circler(), scenario, state, steps=5, trace_dir=tmp_path)


@settings(max_examples=100, deadline=None)
@given(configurations(H2, (1, 3)))
def test_the_paper_table_is_safe_for_up_to_three_aircraft_on_hex2(conf):
    # Exhaustively true (13,840 configurations of 3): the properties must agree.
    scenario = Scenario.of(H2, conf)
    assert_safe(DEFAULT, scenario)
    assert_no_livelock_within(DEFAULT, scenario, steps=20)


# -- not worse than optimal ------------------------------------------------------------------
#: Configuration 126 of N=2 on hex:2: the implicit rules land at (4, 6), the optimum at (4, 4).
DETOUR = Scenario.of(H2, Configuration.from_coords(H2, [((0, -2), (-2, 2)), ((0, 2), (2, -2))]))


def test_the_implicit_detour_is_a_quarter_worse_than_optimal(tmp_path):
    with pytest.raises(PropertyFailure) as info:
        assert_not_worse_than_optimal(DEFAULT, DETOUR, trace_dir=tmp_path)
    assert "Σ landing times 10 > 1.0 × optimum 8 + 0 (optimal landing times [4, 4], the resolver's [4, 6])" in str(info.value)
    assert replay(load_trace(info.value.trace_path)) == []
    assert_not_worse_than_optimal(DEFAULT, DETOUR, max_ratio=1.25)
    assert_not_worse_than_optimal(DEFAULT, DETOUR, slack=2)
    with pytest.raises(PropertyFailure, match=r"outcome loss_of_separation where a conflict-free plan lands everyone \(optimum Σ landing times 8\)"):
        assert_not_worse_than_optimal(ImplicitResolver(rules=WEAK_RULES), DETOUR, trace_dir=tmp_path)


def test_a_proven_fuel_emergency_is_no_failure_and_an_unproven_optimum_checks_nothing(monkeypatch, tmp_path):
    short = Scenario.of(H2, Configuration.from_coords(H2, [((-2, 0), (2, 0))]))
    assert_not_worse_than_optimal(DEFAULT, short, fuel=3)  # infeasible, and the run is a fuel emergency
    import resolvers.strategic as strategic

    def fake(status, total):
        return lambda *a, **k: strategic.Optimum(status, total, None, "mip", 0)

    monkeypatch.setattr(strategic, "strategic_optimum", fake(strategic.INFEASIBLE, None))
    with pytest.raises(PropertyFailure, match="the run is safe .* but the oracle proves no plan"):
        assert_not_worse_than_optimal(DEFAULT, short, trace_dir=tmp_path)
    monkeypatch.setattr(strategic, "strategic_optimum", fake(strategic.OPTIMAL, 5))
    with pytest.raises(PropertyFailure, match="Σ landing times 4 beats the proven optimum 5"):
        assert_not_worse_than_optimal(DEFAULT, short, trace_dir=tmp_path)
    monkeypatch.setattr(strategic, "strategic_optimum", fake(strategic.UNKNOWN, None))
    assert_not_worse_than_optimal(NO_HEAD_ON, HEAD_ON)


@pytest.mark.parametrize(
    "start, message",
    [
        ([1, 2], "'start' must be an object"),
        ({"positions": [[-1, 0]], "headings": [0]}, "lists of 2 entries"),
        ({"positions": [[-1, 0], None], "headings": [0, 3]}, "both be null or both set"),
        ({"positions": [[-1, 0], [1, 0]], "headings": [0, 7]}, "heading 7 is not a direction"),
        ({"positions": [[-1, 0], [5, 5]], "headings": [0, 3]}, r"vertex \(5, 5\) is not in lattice"),
    ],
)
def test_a_malformed_start_state_is_a_one_line_trace_error(tmp_path, start, message):
    from models.errors import TraceError

    with pytest.raises(PropertyFailure) as info:
        assert_keeps_separation(NO_HEAD_ON, HEAD_ON, State((H2.vertex(-1, 0), H2.vertex(1, 0)), (0, 3)), trace_dir=tmp_path)
    with pytest.raises(TraceError, match=message):
        parse_trace(dict(info.value.trace, start=start))


def test_a_fallback_without_straight_on_is_refused():
    # Found with states(): with fallback = [-120] four aircraft at (0,-2), (-1,-1), (-2,0),
    # (-2,1), all heading East, left the resolver with no move at all (StopIteration).
    from models.errors import RulesError

    with pytest.raises(RulesError, match="fallback must include 0"):
        RightOfWay.from_dict({"manoeuvre": {"fallback": [-120]}})
    four = Scenario.of(H2, Configuration.from_coords(
        H2, [((0, -2), (-1, -1)), ((-1, -1), (-1, 0)), ((-2, 0), (-1, -1)), ((-2, 1), (0, -2))]))
    state = State(tuple(H2.vertex(*c) for c in ((0, -2), (-1, -1), (-2, 0), (-2, 1))), (0, 0, 0, 0))
    # Every path that builds a table checks it (with_ too), so the table that once left an
    # aircraft with no move cannot be made at all.
    with pytest.raises(RulesError, match="fallback must include 0"):
        DEFAULT_RULES.with_(fallback=(-2,))
    with pytest.raises(RulesError, match="fallback must include 0"):
        RightOfWay(fallback=(-2,))
    assert_moves_are_edges(DEFAULT, four, state)
