"""design-rules: the space file, pruning by the pairwise proof, the N stages, outputs, resume."""

from __future__ import annotations

import json

import pytest

from models.errors import RulesError
from models.lattice import hex_lattice
from resolvers.rules import DEFAULT_RULES, load_rules

from checkers.cli.check_safety import main as check_safety
from checkers.cli.design_rules import main
from checkers.design.evaluate import evaluate_rules
from checkers.design.search import DesignStore, run_search
from checkers.design.space import default_space, parse_space, rules_key

HEX2 = hex_lattice(2)

SMALL = """\
name = "small"
description = "two re-choice orders and one refuted angle"

[[block]]
name = "orders"
[block.manoeuvre]
rechoice = [[-120, 60, 120], [60, -120, 120]]

[[block]]
name = "angles"
[block.angles]
60 = ["stand_on"]
"""


def test_the_default_space_sizes():
    space = default_space()
    assert space.size_by_block() == {"angle actions": 48, "head-on rule": 40, "manoeuvre": 328,
                                     "mirrored table": 96, "look-ahead": 10}
    cands = space.candidates()
    # The paper's table is in the first three blocks; it is kept once, under its own name.
    assert len(cands) == 519 == len({c.key for c in cands})
    assert [c.name for c in cands].count("paper-default") == 1
    assert sum(c.rules.lookahead == 2 for c in cands) == 10
    # The manoeuvre block: every ordered choice of 0-3 turns of the four left after the give-way turn.
    one_turn = [c for c in cands if c.block == "manoeuvre" and c.rules.give_way_turn == -1
                and c.rules.fallback == DEFAULT_RULES.fallback]
    assert len(one_turn) == 1 + 4 + 12 + 24 - 1  # minus the paper's table (first named in "angle actions")


def test_an_unnamed_angle_keeps_the_paper_action():
    space = parse_space({"block": [{"angles": {"60": ["stand_on"]}}]})
    (cand,) = space.candidates()
    assert dict(cand.rules.actions) == {**dict(DEFAULT_RULES.actions), 60: "stand_on"}


def test_rechoice_pool_leaves_out_the_give_way_turn():
    space = parse_space({"block": [{"manoeuvre": {"give_way_turn": [-60], "rechoice_pool": [-120, -60, 60],
                                                   "rechoice_lengths": [0, 2]}}]})
    assert sorted(c.rules.rechoice for c in space.candidates()) == [(), (-2, 1), (1, -2)]


@pytest.mark.parametrize(
    "doc, needle",
    [
        ({}, "at least one [[block]]"),
        ({"block": [{"manoeuvre": {"turn": [60]}}]}, "unknown axis manoeuvre.turn"),
        ({"block": [{"angles": {"90": ["give_way"]}}]}, "unknown axis angles.90"),
        ({"block": [{"angles": {"60": ["yield"]}}]}, "action 'yield' for angle 60"),
        ({"block": [{"manoeuvre": {"fallback": [[60]]}}]}, "fallback must include 0"),
        ({"block": [{"manoeuvre": {"rechoice_pool": [60]}}]}, "go together"),
        ({"block": [{"lookahead": 2}]}, "non-empty list"),
        ({"block": [{"name": "x", "speed": [1]}]}, "unknown key 'speed'"),
    ],
)
def test_bad_space_names_the_problem(doc, needle):
    with pytest.raises(RulesError, match=None) as err:
        parse_space(doc, source="s.toml")
    assert needle in str(err.value) and str(err.value).startswith("s.toml")


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """One design-rules run of the SMALL space at N = 3 (the proofs dominate its time)."""
    tmp = tmp_path_factory.mktemp("design")
    spec = tmp / "small.toml"
    spec.write_text(SMALL)
    out, store = tmp / "out", tmp / "s.sqlite"
    code = main(["--n", "3", "-o", str(out), "--space", str(spec), "--store", str(store), "--quiet"])
    records = [json.loads(line) for line in (out / "candidates.jsonl").read_text().splitlines()]
    return code, tmp, spec, out, store, records


def test_search_prunes_by_proof_and_ranks_by_violations(small_run):
    code, *_, records = small_run
    by_label = {r["label"]: r for r in records}
    assert set(by_label) == {"paper table", "rechoice [+60,-120,+120]", "angles 60:stand_on"}
    refuted = by_label["angles 60:stand_on"]
    assert refuted["proof"]["status"] == "counterexample" and refuted["evaluations"] == {}
    assert refuted["proof"]["obligations"]["give_way"] == "counterexample" and "counterexample" in refuted["proof"]
    assert refuted["stopped"] == "pairwise counterexample"
    paper, left = by_label["paper table"], by_label["rechoice [+60,-120,+120]"]
    assert paper["proof"]["status"] == left["proof"]["status"] == "proved"
    assert (paper["evaluations"]["3"]["loss_of_separation"], paper["evaluations"]["3"]["configurations"]) == (0, 13_840)
    assert left["evaluations"]["3"]["loss_of_separation"] == 12  # tests/test_kit_mutants.py: rechoice-left-first
    assert [r["name"] for r in records][:2] == ["paper-default", left["name"]]
    assert [r["rank"] for r in records] == [1, 2, None]


def test_a_refuted_table_part_prunes_its_siblings_without_the_solver():
    space = parse_space({"block": [{"angles": {"60": ["stand_on"]}, "manoeuvre": {"give_way_turn": [-60, 60]}}]})
    result = run_search(space, lattice=HEX2, ns=[3])
    first, second = result.ranked
    assert first.pruned and second.pruned
    shared = [r for r in result.ranked if "shared_with" in r.proof]
    assert len(shared) == 1 and shared[0].proof["seconds"] == 0.0


def test_cli_writes_the_four_outputs_and_best_loads_in_check_safety(small_run, capsys):
    code, tmp, spec, out, store, records = small_run
    assert code == 0  # the best (the paper's table) has no violation at N = 3
    assert sorted(p.name for p in out.iterdir()) == ["best-1.toml", "best-2.toml", "candidates.jsonl", "index.md",
                                                      "pareto.png"]
    assert load_rules(out / "best-1.toml") == DEFAULT_RULES  # name included
    best2 = load_rules(out / "best-2.toml")
    assert best2.rechoice == (1, -2, 2) and rules_key(best2) == rules_key(DEFAULT_RULES.with_(rechoice=(1, -2, 2)))
    index = (out / "index.md").read_text()
    assert "| 2 | `" + best2.name + "` | rechoice [+60,-120,+120] | proved | 12 / 0 / " in index
    assert (out / "pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()
    assert check_safety(["--n", "3", "--rules", str(out / "best-2.toml"), "--json", "--no-progress"]) == 1
    assert json.loads(capsys.readouterr().out)["outcomes"]["loss_of_separation"] == 12


def test_a_rerun_resumes_from_the_store(small_run):
    code, tmp, spec, out, store, records = small_run
    out2 = tmp / "out2"
    assert main(["--n", "3", "-o", str(out2), "--space", str(spec), "--store", str(store), "--quiet"]) == 0
    assert "(5 results from the store)" in (out2 / "index.md").read_text()  # 3 proofs + 2 evaluations
    again = [json.loads(line) for line in (out2 / "candidates.jsonl").read_text().splitlines()]
    assert [r["name"] for r in again] == [r["name"] for r in records]
    assert [r["evaluations"] for r in again] == [r["evaluations"] for r in records]


def test_store_records_are_keyed_by_setting(tmp_path):
    store = DesignStore(tmp_path / "s.sqlite")
    store.put("a", "k", "n=3", {"x": 1})
    assert store.get("a", "k", "n=3") == {"x": 1} and store.get("b", "k", "n=3") is None
    store.close()


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--n", "3", "-o", "{tmp}/o", "--space", "{tmp}/missing.toml"], "cannot read space file"),
        (["--n", "3"], "-o/--out DIR is required"),
        (["--n", "1", "-o", "{tmp}/o"], "must be ≥ 2"),
        (["--n", "30", "-o", "{tmp}/o"], "N=30"),
        (["--n", "3", "-o", "{tmp}/file"], "is not a directory"),
        (["--n", "3", "-o", "{tmp}/o", "--store", "{tmp}/file"], "not a usable SQLite file"),
    ],
)
def test_bad_input_exit_2_one_line_nothing_written(tmp_path, capsys, argv, needle):
    (tmp_path / "file").write_text("not a database, not a directory")
    code = main([a.format(tmp=tmp_path) for a in argv] + ["--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists() and (tmp_path / "file").read_text().startswith("not a database")


def test_lookahead_2_is_not_encoded_and_evaluated_by_a_fast_engine():
    from checkers.design.evaluate import engine_for, is_fast

    rules = DEFAULT_RULES.with_(lookahead=2)
    assert engine_for(DEFAULT_RULES, HEX2, 3) == "summary" and is_fast(DEFAULT_RULES, HEX2, 3)
    # the vectorised explorer and the kernel run look-ahead 2 (tests/test_kernel_lookahead.py)
    fast = engine_for(rules, HEX2, 3)
    assert fast == "summary" and is_fast(rules, HEX2, 3)
    e = evaluate_rules(rules, lattice=HEX2, n=2)
    assert e.engine == fast and (e.configurations, e.safe) == (1_050, 1_050)
    space = parse_space({"block": [{"lookahead": [2]}]})
    result = run_search(space, lattice=HEX2, ns=[2])
    (r,) = result.ranked
    assert r.proof["status"] == "not encoded" and not r.pruned and r.evaluations[2].engine == fast


def test_generic_max_n_help_says_which_tables_it_limits(capsys):
    # issue 32: the help said look-ahead 2 tables had no vectorised step; they run on the
    # fast engines now, and the tables --generic-max-n limits are the no-following ones.
    from checkers.design.evaluate import engine_for, is_fast
    from checkers.design.space import builtin_space

    assert main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "following = give_way" in text and "Look-ahead 2 tables run on the fast engines" in text
    lookahead = [c.rules for c in default_space().candidates() if c.rules.lookahead == 2]
    no_following = [c.rules for c in builtin_space("robustness").candidates() if c.rules.following == "give_way"]
    assert len(lookahead) == 10 and len(no_following) == 55
    for n, fast in ((3, "summary"), (4, "kernel"), (5, "kernel")):
        assert {engine_for(r, HEX2, n) for r in lookahead} == {fast}
        assert {engine_for(r, HEX2, n) for r in no_following} == {"simulate"}
        assert not any(is_fast(r, HEX2, n) for r in no_following)


@pytest.mark.slow
def test_known_n4_figures():
    """The paper's table loses 130 of 122,415 at N = 4, the reversed re-choice 224 (docs/proofs.md)."""
    assert evaluate_rules(DEFAULT_RULES, lattice=HEX2, n=4).loss_of_separation == 130
    assert evaluate_rules(DEFAULT_RULES.with_(rechoice=(2, 1, -2)), lattice=HEX2, n=4).loss_of_separation == 224
    assert evaluate_rules(DEFAULT_RULES.with_(lookahead=2), lattice=HEX2, n=4).loss_of_separation == 49


def test_advancing_takes_the_k_best_and_ranking_puts_small_n_first():
    from checkers.design.evaluate import Evaluation
    from checkers.design.search import CandidateResult, _advancing, rank_key

    cands = parse_space({"block": [{"manoeuvre": {"rechoice": [[-120], [60], [120], [180]]}}]}).candidates()

    def ev(n, violations, ineff):
        return Evaluation(n=n, configurations=10, safe=10 - violations, loss_of_separation=violations, livelock=0,
                          late=0, inefficiency=ineff, engine="vectorised", seconds=0.0)

    a, b, c, d = (CandidateResult(x, {"status": "proved"}, {3: ev(3, v, i)})
                  for x, v, i in zip(cands, [0, 3, 0, 1], [1.2, 1.0, 1.1, 1.0]))
    assert _advancing([a, b, c, d], 3, 3) == [c, a, d]
    assert _advancing([a, b, c, d], 3, 1) == [c]
    # c clean at N = 3 and 4; a clean at 3, fewer at 5 but one loss at 4; d fails at 3.
    c.evaluations.update({4: ev(4, 0, 1.3), 5: ev(5, 9, 1.4)})
    a.evaluations.update({4: ev(4, 1, 1.2), 5: ev(5, 2, 1.3)})
    ranked = sorted([d, a, b, c], key=lambda r: rank_key(r, [3, 4, 5]))
    assert ranked == [c, a, d, b]
