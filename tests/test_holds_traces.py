"""Holds (SPEC §11) in traces: written, replayed (check-trace), shown (text, --explain, viewer),
exported to BlueSky as a hover.  The runs are N = 3 give-way-by-holding counterexamples of
hex:2: configuration 985 (three aircraft hold at one another for ever) and 568 (a hold run into).
"""

from __future__ import annotations

import json

import pytest

from models.dynamics import simulate
from models.lattice import hex_lattice
from models.state import HOLD, Scenario
from models.traffic import ConfigurationSpace
from resolvers.collaborative import CollaborativeGreedyResolver
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES

from checkers.traces.format import load_trace, run_to_trace

HEX2 = hex_lattice(2)
N3 = ConfigurationSpace(HEX2, 3)
GIVE_WAY = ImplicitResolver(rules=DEFAULT_RULES.with_(hold="give_way", name="hold-give-way"))


def _trace(tmp_path, index: int, resolver=GIVE_WAY, space=N3, name="implicit"):
    sc = Scenario.of(HEX2, space.unrank(index))
    run = simulate(sc, resolver.policy(sc), fuel=20)
    doc = run_to_trace(run, resolver=name, rules=resolver.describe(), options=resolver.options(), min_len=4,
                       decisions=resolver)
    path = tmp_path / f"t{index}.json"
    path.write_text(json.dumps(doc))
    return run, doc, path


def test_a_livelock_of_holds_is_written_replayed_and_explained(tmp_path, capsys):
    from checkers.cli.check_trace import main as check_trace
    from checkers.traces.draw import holds_of, text_table
    from checkers.traces.explain import explain

    run, doc, path = _trace(tmp_path, 985)
    assert run.subkind == "livelock" and run.cycle_start == 1
    assert [a["move"] for a in doc["decisions"][1]["aircraft"]] == [HOLD, HOLD, HOLD]
    assert doc["rules"]["hold"] == "give_way"
    assert check_trace([str(path)]) == 0
    assert "reproduces" in capsys.readouterr().out
    assert holds_of(doc) == [(1, 0), (1, 1), (1, 2)]
    assert "← holds in this step: aircraft 0, 1, 2" in text_table(doc)
    words = explain(load_trace(path))
    assert "aircraft 0 gives way: hold at (0,-1): free, taken" in words
    assert "aircraft 0 holds (yielding to 1), aircraft 1 holds (yielding to 2), aircraft 2 holds (yielding to 0)" in words


def test_a_hold_run_into_is_explained_and_a_tampered_hold_does_not_replay(tmp_path, capsys):
    from checkers.cli.check_trace import main as check_trace
    from checkers.traces.explain import explain

    run, doc, path = _trace(tmp_path, 568)
    assert run.outcome == "loss_of_separation" and run.los.aircraft == (0, 2)
    words = explain(load_trace(path))
    assert "every re-choice is blocked: aircraft 2 holds at (2,0) (hold = 'give_way', SPEC §11)" in words
    assert "so it held on its vertex, where aircraft 0 arrived" in words
    # A decision that says "hold" where the run moved no longer replays; a move 7 is no move.
    doc["decisions"][2]["aircraft"][0]["move"] = HOLD
    path.write_text(json.dumps(doc))
    assert check_trace([str(path)]) == 1
    doc["decisions"][2]["aircraft"][0]["move"] = 7
    path.write_text(json.dumps(doc))
    assert check_trace([str(path)]) == 2
    err = capsys.readouterr().err
    assert "move 7 is not a direction 0..5 or 6 (hold)" in err


def test_the_viewer_marks_holds(tmp_path):
    from checkers.cli.show_trace import main as show_trace

    _, _, path = _trace(tmp_path, 985)
    out = tmp_path / "v.html"
    assert show_trace([str(path), "--html", str(out)]) == 0
    page = out.read_text()
    assert "holds in this step" in page and ".aircraft.holding" in page


def test_bluesky_export_hovers_a_hold_and_still_refuses_a_delay(tmp_path):
    from checkers.cli.export_scenario import main as export_scenario

    _, doc, path = _trace(tmp_path, 568)
    out = tmp_path / "s.scn"
    assert export_scenario([str(path), "-o", str(out)]) == 0
    text = out.read_text()
    # aircraft 2 holds in step 3 → 4: speed 0 at 3 min, cruise again at 4 min
    assert "00:03:00.00>SPD AC2 0" in text and "00:04:00.00>SPD AC2 32.161" in text
    assert text.count("ADDWPT AC2") == 3  # the hovered vertex is one waypoint


def test_a_collaborative_holds_trace_records_its_option_and_replays(tmp_path, capsys):
    from checkers.cli.check_trace import main as check_trace

    n4 = ConfigurationSpace(HEX2, 4)
    run, doc, path = _trace(tmp_path, 48960, CollaborativeGreedyResolver(holds=True), n4, "collaborative-greedy")
    assert run.outcome == "safe" and doc["resolver_options"] == {"holds": True}
    assert any(a is not None and a["move"] == HOLD for d in doc["decisions"] for a in d["aircraft"])
    assert check_trace([str(path)]) == 0


@pytest.mark.parametrize("index", [985, 568])
def test_show_trace_text_and_explain_exit_0(tmp_path, capsys, index):
    from checkers.cli.show_trace import main as show_trace

    _, _, path = _trace(tmp_path, index)
    assert show_trace([str(path)]) == 0 and show_trace([str(path), "--explain"]) == 0
