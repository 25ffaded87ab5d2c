"""design-rules --robustness: the no-following axis, the built-in robustness space, the
one-delay counts per table, their ranking and drawing (SPEC §5 option, SPEC §10)."""

from __future__ import annotations

import json

import pytest

from models.errors import RulesError
from models.lattice import hex_lattice
from resolvers.rules import DEFAULT_RULES

from checkers.cli.design_rules import main
from checkers.design.evaluate import evaluate_robustness
from checkers.design.output import rules_toml, write_outputs
from checkers.design.search import run_search
from checkers.design.space import builtin_space, parse_space

HEX2 = hex_lattice(2)

TWO = {"name": "two", "block": [{"name": "following", "following": ["legal", "give_way"]}]}


def test_the_following_axis_and_the_builtin_robustness_space():
    space = parse_space(TWO)
    paper, no_follow = space.candidates()
    assert paper.name == "paper-default" and no_follow.rules.following == "give_way"
    assert no_follow.label == "no following"
    robust = builtin_space("robustness")
    assert robust.size_by_block() == {"following x manoeuvre": 72, "no following x head-on": 16,
                                      "no following, mirrored": 4}
    cands = robust.candidates()
    assert len(cands) == 91 == len({c.key for c in cands})
    assert sum(c.rules.following == "give_way" for c in cands) == 36 + 16 + 4 - 1  # the head-on block repeats one
    with pytest.raises(RulesError, match="following must be one of"):
        parse_space({"block": [{"following": ["sometimes"]}]})
    with pytest.raises(RulesError, match="no built-in space 'nope'"):
        builtin_space("nope")


def test_a_no_following_table_file_round_trips(tmp_path):
    rules = DEFAULT_RULES.with_(following="give_way", name="nf")
    path = tmp_path / "nf.toml"
    path.write_text(rules_toml(rules))
    from resolvers.rules import load_rules

    assert load_rules(path) == rules


def test_robustness_counts_rank_and_draw_no_following_first(tmp_path):
    result = run_search(parse_space(TWO), lattice=HEX2, ns=[2], robustness=True, robustness_sample=None)
    by_name = {r.candidate.label: r for r in result.ranked}
    paper, no_follow = by_name["paper table"], by_name["no following"]
    # SPEC §10: 525 of 1,050; the option leaves 27 (both exhaustive, by the reference).
    assert (paper.robustness[2].not_robust, paper.robustness[2].configurations) == (525, 1050)
    assert (no_follow.robustness[2].not_robust, no_follow.robustness[2].loss_of_separation) == (27, 27)
    assert [r.candidate.label for r in result.most_robust()] == ["no following", "paper table"]
    written = {p.name for p in write_outputs(result, tmp_path)}
    assert {"index.md", "pareto.png", "candidates.jsonl", "most-robust.toml"} <= written
    from resolvers.rules import load_rules

    assert load_rules(tmp_path / "most-robust.toml").following == "give_way"
    index = (tmp_path / "index.md").read_text()
    assert "## Robustness to one delay (SPEC §10)" in index
    assert "Most delay-robust table: `" + no_follow.candidate.name + "` (no following)." in index
    assert "27 / 1,050 (2.6%)" in index and "525 / 1,050 (50.0%)" in index
    records = [json.loads(line) for line in (tmp_path / "candidates.jsonl").read_text().splitlines()]
    assert sorted(r["robustness"]["2"]["not_robust"] for r in records) == [27, 525]


def test_a_sample_is_seeded_and_said():
    d = evaluate_robustness(DEFAULT_RULES, lattice=HEX2, n=2, sample=50, seed=3)
    again = evaluate_robustness(DEFAULT_RULES, lattice=HEX2, n=2, sample=50, seed=3)
    assert d == again.__class__(**{**again.to_json(), "seconds": d.seconds})
    assert d.configurations == 50 and d.set == "sample of 50 (seed 3)" and 0 < d.not_robust < 50


def test_cli_prints_the_most_delay_robust_table(tmp_path, capsys):
    space = tmp_path / "two.json"
    space.write_text(json.dumps(TWO))
    code = main(["--n", "2", "--space", str(space), "--robustness", "--robustness-sample", "60", "-o",
                 str(tmp_path / "out"), "--quiet"])
    assert code == 0
    out = capsys.readouterr().out
    assert "most delay-robust: " in out and "(no following); not robust to one delay N = 2: " in out
    assert "/ 60 (" in out


def _result(name: str, *, violations: int, not_robust: dict[int, int], ns=(3,)):
    from checkers.design.evaluate import DelayRobustness, Evaluation
    from checkers.design.search import CandidateResult
    from checkers.design.space import Candidate

    cand = Candidate(DEFAULT_RULES.with_(name=name), key=name, block="b")
    r = CandidateResult(cand, {"status": "proved"})
    for n in ns:
        r.evaluations[n] = Evaluation(n, 100, 100 - violations, violations, 0, 0, 1.1, "x", 0.0)
    for n, k in not_robust.items():
        r.robustness[n] = DelayRobustness(n, 100, "exhaustive", k, 0, k, "reference", 0.0)
    return r


def test_a_robust_table_advances_and_is_compared_where_all_were_measured():
    from checkers.design.search import SearchResult, _advancing

    safe = [_result(f"safe{k}", violations=0, not_robust={3: 90}) for k in range(3)]
    robust = _result("robust", violations=5, not_robust={3: 9})
    # keep 2: the two safest by violations, and the most robust one besides.
    assert [r.candidate.name for r in _advancing([*safe, robust], 3, 2)] == ["safe0", "safe1", "robust"]
    # Only the safe tables reached N = 4; the comparison is at N = 3, where all were measured.
    far = _result("safe-far", violations=0, not_robust={3: 90, 4: 98}, ns=(3, 4))
    res = SearchResult(parse_space(TWO), HEX2, (3, 4), 20, 4, (), [far, robust], 0.0, {3: 100, 4: 100})
    assert [r.candidate.name for r in res.most_robust()] == ["robust", "safe-far"]
