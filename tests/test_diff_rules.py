"""diff-rules on hand-checked pairs: counts, classes, examples, traces, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from models.dynamics import FUEL_EMERGENCY, LIVELOCK, LOSS_OF_SEPARATION, SAFE, LossOfSeparation
from models.lattice import hex_lattice
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES, load_rules

from checkers.cli.diff_rules import main
from checkers.design.diff import BOTH_SAFE, BROKEN, CHANGED, FIXED, SAME, classify_pair, diff_rules
from checkers.explore.vector_summary import summarise
from checkers.results import ConfigResult, run_configuration
from checkers.traces.format import load_trace, replay

WEAK = Path(__file__).resolve().parents[1] / "examples" / "weak-rules.toml"
HEX2 = hex_lattice(2)


def run_json(capsys, *argv):
    code = main(["--json", "--no-progress", *argv])
    return code, json.loads(capsys.readouterr().out)


def test_default_to_weak_at_n2_breaks_exactly_the_21_head_on_collisions(capsys, tmp_path):
    code, doc = run_json(capsys, "default", str(WEAK), "--n", "2", "--traces", str(tmp_path / "tr"))
    assert code == 1
    assert {k: doc[k] for k in ("configurations", "fixed", "broken", "changed", "same", "both_safe")} == {
        "configurations": 1_050, "fixed": 0, "broken": 21, "changed": 0, "same": 0, "both_safe": 1_029}
    # The weak table forgets heading 300 only, so where both are safe they fly the same paths.
    assert doc["inefficiency"]["difference"] == 0.0
    assert doc["inefficiency"]["b_longer"] == doc["inefficiency"]["b_shorter"] == 0
    assert len(doc["examples"]["broken"]) == 5 and doc["examples"]["fixed"] == doc["examples"]["changed"] == []
    weak = load_rules(WEAK)
    for ex in doc["examples"]["broken"]:
        assert ex["a"] == {"outcome": "safe"} and ex["b"]["outcome"] == LOSS_OF_SEPARATION
        conf = ConfigurationSpace(HEX2, 2).unrank(ex["index"])
        # Independently: the simulator, one configuration at a time.
        assert run_configuration(HEX2, conf, ImplicitResolver(rules=weak), fuel=20).outcome == LOSS_OF_SEPARATION
        assert run_configuration(HEX2, conf, ImplicitResolver(), fuel=20).outcome == SAFE
    traces = sorted((tmp_path / "tr").iterdir())
    assert len(traces) == len(doc["traces"]) == 20  # --max-traces default
    assert all(replay(load_trace(t)) == [] for t in traces[:3])
    assert load_trace(traces[0]).document["rules"]["name"] == "weak-forgot-300"


def test_weak_to_default_fixes_them_and_exits_0(capsys):
    code, doc = run_json(capsys, str(WEAK), "default", "--n", "2")
    assert code == 0
    assert (doc["fixed"], doc["broken"], doc["changed"]) == (21, 0, 0)
    assert doc["a"] == "weak-forgot-300" and doc["b"] == "paper-default"


def test_a_table_against_itself_changes_nothing(capsys):
    code, doc = run_json(capsys, "default", "default", "--n", "2")
    assert code == 0
    assert (doc["fixed"], doc["broken"], doc["changed"], doc["same"], doc["both_safe"]) == (0, 0, 0, 0, 1_050)
    assert doc["inefficiency"]["difference"] == 0.0


def test_classes_add_up_to_each_sides_violations_at_n3():
    """Two mutants that both lose separation at N = 3 (docs/proofs.md: 132 and 703)."""
    a = DEFAULT_RULES.with_(give_way_turn=1, name="left")
    b = DEFAULT_RULES.with_(rechoice=(), name="no-rechoice")
    diff = diff_rules(a, b, lattice=HEX2, n=3)
    space = ConfigurationSpace(HEX2, 3)
    va = summarise(space, ImplicitResolver(rules=a), fuel=20).tally.violations
    vb = summarise(space, ImplicitResolver(rules=b), fuel=20).tally.violations
    c = diff.counts
    assert (va, vb) == (132, 703)
    assert c[FIXED] + c[CHANGED] + c[SAME] == va
    assert c[BROKEN] + c[CHANGED] + c[SAME] == vb
    assert sum(c.values()) == diff.configurations == 13_840
    assert min(c[FIXED], c[BROKEN]) > 0
    for ra, rb in diff.examples[CHANGED]:
        assert ra.violation and rb.violation and (ra.los, ra.outcome) != (rb.los, rb.outcome)


@pytest.mark.slow
def test_classes_add_up_to_each_sides_violations_at_n4():
    """Reversed re-choice at N = 4: every class consistent with the two exhaustive summaries."""
    b = DEFAULT_RULES.with_(rechoice=(2, 1, -2), name="reversed")
    diff = diff_rules(DEFAULT_RULES, b, lattice=HEX2, n=4)
    space = ConfigurationSpace(HEX2, 4)
    va = summarise(space, ImplicitResolver(), fuel=20).tally.violations
    vb = summarise(space, ImplicitResolver(rules=b), fuel=20).tally.violations
    c = diff.counts
    assert va == 130 and vb == 224  # docs/proofs.md
    assert c[FIXED] + c[CHANGED] + c[SAME] == va
    assert c[BROKEN] + c[CHANGED] + c[SAME] == vb
    assert sum(c.values()) == diff.configurations == 122_415
    assert c[BROKEN] > 0  # 1820 loses under reversed, not under default (docs/proofs.md)
    assert any(rb.index == 1820 for _, rb in diff.examples[BROKEN])


def _result(outcome, subkind=None, los=None):
    conf = ConfigurationSpace(HEX2, 2).unrank(0)
    return ConfigResult(conf, outcome, subkind, (4, 4), los, 0.0)


def test_classify_pair_by_hand():
    safe = _result(SAFE)
    loss_a = _result(LOSS_OF_SEPARATION, los=LossOfSeparation(3, (0, 1), "vertex", vertex=5))
    loss_b = _result(LOSS_OF_SEPARATION, los=LossOfSeparation(4, (0, 1), "vertex", vertex=5))
    livelock = _result(FUEL_EMERGENCY, LIVELOCK)
    assert classify_pair(safe, safe) == BOTH_SAFE
    assert classify_pair(safe, loss_a) == BROKEN
    assert classify_pair(loss_a, safe) == FIXED
    assert classify_pair(loss_a, loss_a) == SAME
    assert classify_pair(loss_a, loss_b) == CHANGED  # same pair and vertex, another time
    assert classify_pair(loss_a, livelock) == CHANGED


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["default", "missing.toml", "--n", "2"], "cannot read rules file"),
        (["default", "default", "--n", "0"], "must be ≥ 1"),
        (["default", "default", "--n", "2", "--lattice", "tri:3"], "lattice"),
        (["default", "default", "--n", "30"], "N=30"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_broken_traces_dir_that_is_a_file_is_refused_before_work(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("keep")
    assert main(["default", str(WEAK), "--n", "2", "--traces", str(f)]) == 2
    assert f.read_text() == "keep"
