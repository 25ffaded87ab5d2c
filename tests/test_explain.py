"""Decision records in traces, their replay, and ``show-trace --explain``.

The 7961 explanation is checked line by line against the hand-worked docs/findings.md paragraph
(aircraft 3 gives way to aircraft 0 at θ = 120°, its give-way move meets aircraft 1, its
re-choices aircraft 2 and the lattice edge); the records are checked against the
resolvers' moves over many runs; a tampered decision must fail replay.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from models.dynamics import simulate
from models.errors import TraceError
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.collaborative import (
    CollaborativeGreedyResolver,
    CollaborativeResolver,
    collaborative_decision,
)
from resolvers.implicit import ImplicitResolver, implicit_decision, implicit_records
from resolvers.rules import DEFAULT_RULES, load_rules

from checkers.cli.check_trace import main as check_trace
from checkers.cli.show_trace import main as show_trace
from checkers.traces.explain import explain, run_decisions, with_decisions
from checkers.traces.format import load_trace, parse_trace, replay, run_to_trace

ROOT = Path(__file__).resolve().parent.parent
T7961 = ROOT / "docs/traces/loss_of_separation-n4-00007961.json"
LIVELOCK = ROOT / "docs/traces/livelock-all-give-way-n3-00000533.json"
HEX2 = parse_lattice("hex:2")


def _trace_with_decisions(path: Path) -> dict:
    trace = load_trace(path)
    return json.loads(json.dumps(with_decisions(trace)))


# -- the 7961 explanation -----------------------------------------------------------
EXPECTED_7961_T3 = """\
t = 3: aircraft 0 at (2,-1) and aircraft 3 at (1,1) both head for (2,0) (vertex conflict)
  aircraft 0 (nominal NE) sees θ = 240°: stand on
  aircraft 3 (nominal SE) sees θ = 120°: give way
  aircraft 3 gives way: right 60° SW to (1,0): blocked, it would swap with aircraft 1, flying (1,0) → (1,1) (to land there)
    re-choice right 120° W to (0,1): blocked, it meets aircraft 2 at (0,1)
    re-choice left 60° E: leaves the lattice
    re-choice left 120° NE: leaves the lattice
    every re-choice is blocked: aircraft 3 keeps the give-way move SW
t = 4: LOSS OF SEPARATION: aircraft 1 and 3 swap along (1,0)–(1,1)
why: aircraft 1 flew its nominal direction NE; aircraft 3 gave way to aircraft 0 (θ = 120°); its moves were blocked by \
aircraft 1, 2 and the edge of the lattice (left 60°, left 120°), so it kept its blocked give-way move SW into aircraft 1's path"""


def test_explain_7961_reproduces_the_hand_worked_paragraph():
    text = explain(load_trace(T7961))
    assert text.endswith(EXPECTED_7961_T3), text
    lines = text.splitlines()
    assert lines[0] == "configuration 7961 on hex:2, resolver implicit (rules 'paper-default'), fuel 20: loss_of_separation"
    assert "t = 0: no conflict; everyone flies its nominal direction" in lines
    # t = 1: the head-on between 1 and 2, read from the nominal directions
    assert ("  aircraft 2 (nominal W) sees θ = 180°: head-on: its nominal direction W is a give-way heading "
            "(W, SW, SE): give way") in lines
    assert "    re-choice right 120° NE to (1,1): free, taken" in lines


def _without_decisions(path: Path) -> dict:
    doc = json.loads(path.read_text())
    del doc["decisions"]
    return doc


def test_explain_is_the_same_from_recorded_and_recomputed_decisions():
    for path in (T7961, LIVELOCK):
        recorded = load_trace(path)
        assert recorded.document["decisions"] is not None  # the committed traces carry them
        assert explain(recorded) == explain(parse_trace(_without_decisions(path)))


def test_explain_livelock_names_the_cycle_and_the_decisions_that_close_it():
    text = explain(load_trace(LIVELOCK))
    assert "--- the cycle starts: the state at t = 5 comes back at t = 8 ---" in text
    assert text.splitlines()[-6:] == [
        "t = 8: LIVELOCK: the collective state is that of t = 5, so the same decisions repeat forever; aircraft 0, 1, 2 never land",
        "the repeated state (t = 5 and t = 8): aircraft 0 at (1,0) NE, aircraft 1 at (1,-1) W, aircraft 2 at (2,-1) SE",
        "why: every lap, these deviations from the nominal directions close the cycle:",
        "  t = 5: aircraft 0 gives way SE (yielding to 2), aircraft 2 re-chooses W (yielding to 0)",
        "  t = 6: aircraft 0 re-chooses W (yielding to 1), aircraft 1 gives way SE (yielding to 0)",
        "  t = 7: aircraft 1 re-chooses W (yielding to 2), aircraft 2 gives way SE (yielding to 1)",
    ]


def test_explain_collaborative_greedy_names_the_cornered_aircraft():
    path = ROOT / "docs/report/traces/collaborative-greedy-no-backtracking-n4/loss_of_separation-00005466.json"
    text = explain(load_trace(path))
    assert "  aircraft 3 has no free option and keeps its first, SW to (2,-1)" in text
    assert text.splitlines()[-1] == "why: aircraft 3 had no free option and kept its first, SW to (2,-1)"


# -- records agree with the resolvers -------------------------------------------------
def test_implicit_records_agree_with_the_resolver_on_every_state_of_many_runs():
    """Every 37th N = 4 configuration (3,309 runs), and two rule variants: no record disagrees."""
    space = ConfigurationSpace(HEX2, 4)
    variants = [DEFAULT_RULES, load_rules(ROOT / "docs/traces/rules-all-give-way.toml"),
                DEFAULT_RULES.with_(lookahead=2, name="la2"), DEFAULT_RULES.with_(head_on_reference="heading")]
    states = outcomes = 0
    for rules in variants:
        for index in range(0, len(space), 37 * len(variants)):
            sc = Scenario.of(HEX2, space.unrank(index))
            run = simulate(sc, ImplicitResolver(rules=rules).policy(sc), fuel=20)
            for state in run.states[: run.end_t]:
                recs = implicit_records(sc, state, rules)
                dec = implicit_decision(sc, state, rules)
                assert tuple(None if r is None else r.move for r in recs) == dec.moves
                for r in recs:
                    if r is not None:
                        assert r.gives_way == (r.aircraft in dec.give_way)
                        assert r.outcome in ("nominal", "stand_on", "give_way", "rechoice", "kept", "fallback")
                        outcomes += r.outcome not in ("nominal",)
                states += 1
    assert states > 10_000 and outcomes > 1_000


def test_collaborative_round_records_a_concession():
    """Configuration 29876 at t = 3: aircraft 3 is cornered, aircraft 2 concedes (hand-checked)."""
    sc = Scenario.of(HEX2, ConfigurationSpace(HEX2, 4).unrank(29876))
    resolver = CollaborativeResolver()
    run = simulate(sc, resolver.policy(sc), fuel=20)
    rec = resolver.decision_recorder(sc)(run.states[3])
    events = [(e["event"], e.get("aircraft"), e.get("rank")) for e in rec["round"]["events"]]
    assert events == [("claim", 0, 0), ("claim", 1, 0), ("claim", 2, 0), ("claim", 3, 0), ("claim", 3, 1),
                      ("claim", 3, 2), ("no_free_option", 3, None), ("concede", 2, 0), ("claim", 2, 1),
                      ("claim", 3, 0), ("claim", 3, 1)]
    assert [e.get("blocked_by") for e in rec["round"]["events"] if e["event"] == "claim"][3:6] == [[1], [2], [0]]
    dec = collaborative_decision(sc, run.states[3])
    assert tuple(None if a is None else a["move"] for a in rec["aircraft"]) == dec.moves
    assert rec["round"]["claims"] == dec.claims == 9 and rec["round"]["conflict_free"] and not rec["round"]["fallback"]


def test_collaborative_records_agree_with_the_round_on_many_runs():
    space = ConfigurationSpace(HEX2, 4)
    checked = 0
    for resolver in (CollaborativeResolver(), CollaborativeGreedyResolver()):
        for index in range(0, len(space), 401):
            sc = Scenario.of(HEX2, space.unrank(index))
            run = simulate(sc, resolver.policy(sc), fuel=20)
            checked += len(run_decisions(run, resolver))  # raises if a record's move differs from the run
    assert checked > 1_000


def test_strategic_records_the_plan_and_replays(tmp_path):
    pytest.importorskip("pulp")
    from resolvers.strategic import StrategicResolver

    sc = Scenario.of(HEX2, ConfigurationSpace(HEX2, 3).unrank(574))
    resolver = StrategicResolver(fuel=20)
    run = simulate(sc, resolver.policy(sc), fuel=20)
    doc = json.loads(json.dumps(run_to_trace(run, resolver="strategic", rules=None, options=resolver.options(),
                                             decisions=True)))
    plan = doc["decisions"][0]["round"]["plan"]
    assert plan["status"] == "optimal" and plan["which"] == "optimal" and plan["flown"] == plan["optimum"]
    first = doc["decisions"][0]["aircraft"]
    assert [a["path"][0] for a in first] == [a["origin"] for a in doc["aircraft"]]
    assert [a["path"][-1] for a in first] == [a["destination"] for a in doc["aircraft"]]
    assert replay(parse_trace(doc)) == []
    text = explain(parse_trace(doc))
    assert "t = 0: the strategic plan (optimal; optimum status optimal, proved by shortest-paths): total 12" in text
    assert "t = 1–3: everyone follows the plan" in text


def test_a_resolver_without_records_is_explained_as_moves_only():
    from resolvers.registry import make_resolver

    sc = Scenario.of(HEX2, ConfigurationSpace(HEX2, 3).unrank(574))
    resolver = make_resolver("collaborative-dynamic")
    run = simulate(sc, resolver.policy(sc), fuel=20)
    doc = json.loads(json.dumps(run_to_trace(run, resolver="collaborative-dynamic", rules=None, decisions=True)))
    assert [sorted(a) for a in doc["decisions"][0]["aircraft"]] == [["at", "heading", "move"]] * 3
    assert replay(parse_trace(doc)) == []
    assert "t = 0–3: moves only (resolver collaborative-dynamic records no reasons)" in explain(parse_trace(doc))


# -- the decisions key: written, replayed, tampered, malformed -----------------------
def test_decisions_replay_and_a_tampered_decision_is_the_first_difference(tmp_path, capsys):
    doc = _trace_with_decisions(T7961)
    assert len(doc["decisions"]) == len(doc["steps"]) - 1 == 4
    assert replay(parse_trace(doc)) == []
    bad = copy.deepcopy(doc)
    bad["decisions"][3]["aircraft"][3]["outcome"] = "rechoice"
    bad["decisions"][3]["aircraft"][3]["tried"][1]["chosen"] = True
    assert replay(parse_trace(bad)) == [
        "decisions[3].aircraft[3].tried[1].chosen differs: trace True, replay False"]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    assert check_trace([str(path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "decisions[3].aircraft[3].tried[1].chosen differs" in err
    short = copy.deepcopy(doc)
    short["decisions"].pop()
    assert replay(parse_trace(short)) == ["decisions: the trace has 3 entries, the replay 4"]
    good = tmp_path / "good.json"
    good.write_text(json.dumps(doc))
    assert check_trace([str(good)]) == 0


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.update(decisions="no"), "'decisions' must be a list"),
        (lambda d: d["decisions"][1].update(t="1"), "decisions[1] has t = '1', expected 1"),
        (lambda d: d["decisions"][2].update(round=[1]), "decisions[2].round must be an object or null"),
        (lambda d: d["decisions"][0].update(aircraft={}), "decisions[0].aircraft must be a list of 4"),
        (lambda d: d["decisions"][0]["aircraft"].__setitem__(1, 7), "decisions[0].aircraft[1] is not an object"),
        (lambda d: d["decisions"][3]["aircraft"][3].update(move=True), "decisions[3].aircraft[3].move True is not a direction"),
        (lambda d: d["decisions"][3]["aircraft"][3].update(move=7), "decisions[3].aircraft[3].move 7 is not a direction"),  # 6 is a hold (SPEC §11)
    ],
)
def test_malformed_decisions_are_one_line_errors(tmp_path, capsys, mutate, message):
    doc = _trace_with_decisions(T7961)
    mutate(doc)
    with pytest.raises(TraceError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_trace(doc)
    path = tmp_path / "t.json"
    path.write_text(json.dumps(doc))
    before = path.read_bytes()
    assert check_trace([str(path)]) == 2
    assert show_trace([str(path), "--explain"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and message in err
    assert path.read_bytes() == before


def test_old_traces_without_decisions_still_replay():
    for path in (T7961, LIVELOCK):
        trace = parse_trace(_without_decisions(path))
        assert replay(trace) == []
        assert with_decisions(trace)["decisions"] == load_trace(path).document["decisions"]


def test_prove_pairwise_counterexample_carries_decisions(tmp_path):
    from checkers.cli.prove_pairwise import main as prove

    out = tmp_path / "cex.json"
    assert prove(["--rules", str(ROOT / "examples/weak-rules.toml"), "--trace-out", str(out)]) == 1
    doc = json.loads(out.read_text())
    recs = [a for a in doc["decisions"][0]["aircraft"] if a is not None]
    assert len(recs) == 2 and all(a["outcome"] == "stand_on" for a in recs)
    assert [c["action"] for a in recs for c in a["conflicts"]] == ["head_on", "head_on"]
    assert check_trace([str(out)]) == 0
    assert explain(load_trace(out)).endswith("neither gives way")


def test_kit_property_trace_carries_decisions(tmp_path):
    from checkers.testing.properties import PropertyFailure, assert_keeps_separation

    sc = Scenario.of(HEX2, ConfigurationSpace(HEX2, 4).unrank(7961))
    with pytest.raises(PropertyFailure) as info:
        assert_keeps_separation(ImplicitResolver(), sc, trace_dir=tmp_path)
    doc = json.loads(Path(info.value.trace_path).read_text())
    assert doc["decisions"][3]["aircraft"][3]["outcome"] == "kept"
    assert replay(parse_trace(doc)) == []


def test_findings_quote_the_explanation_of_7961_as_printed():
    findings = (ROOT / "docs" / "findings.md").read_text()
    start = findings.index("\n$ show-trace docs/traces/loss_of_separation-n4-00007961.json --explain\n") + 1
    block = findings[start:findings.index("\n```", start)].splitlines()[1:]
    assert len(block) == 25  # the whole quote, header to why:, not an empty slice
    assert block == explain(load_trace(T7961)).splitlines()


def test_show_trace_explain_cli(capsys):
    assert show_trace([str(T7961), "--explain"]) == 0
    out = capsys.readouterr().out
    assert out.rstrip("\n").endswith(EXPECTED_7961_T3)


def test_explain_refuses_a_tampered_decision_with_one_line(tmp_path, capsys):
    doc = _trace_with_decisions(T7961)
    doc["decisions"][3]["aircraft"][3]["conflicts"][0]["theta"] = "a lot"  # well-formed JSON, wrong content
    path = tmp_path / "t.json"
    path.write_text(json.dumps(doc))
    assert show_trace([str(path), "--explain"]) == 2
    assert show_trace([str(path), "--html", str(tmp_path / "v.html")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [("show-trace: error: the trace's decisions do not replay: decisions[3].aircraft[3].conflicts[0].theta "
                    "differs: trace 'a lot', replay 120")] * 2
    assert not (tmp_path / "v.html").exists()


def test_explain_hex3_three_aircraft_loss_ends_in_a_fallback():
    """hex:3, N = 3 (found by check-safety --n 3 --lattice hex:3 --sample 200000 --seed 1)."""
    trace = load_trace(ROOT / "docs/traces/loss_of_separation-hex3-n3-01759145.json")
    assert replay(trace) == []
    lines = explain(trace).splitlines()
    assert "    the give-way move leaves the lattice and every re-choice is blocked: aircraft 2 flies the fallback SE" in lines
    assert "    fallback left 60° SE to (-2,1): flown, although it meets aircraft 0 at (-2,1)" in lines
    assert lines[-2] == "t = 5: LOSS OF SEPARATION: aircraft 0 and 2 both at (-2,1)"
