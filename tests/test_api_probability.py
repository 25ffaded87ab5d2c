"""``check_probability``: check-probability as a function (issue 32, "one door").

The report's ``to_dict()`` is the command's ``--json`` for the same options (timings aside),
its ``text()`` the command's table, and an option the function refuses names the parameter
(``max_p``) where the command names the flag (``--max-p``), exit 2.
"""

from __future__ import annotations

import dataclasses
import json
from fractions import Fraction

import pytest

from models.errors import OptionError

from checkers.cli.check_probability import main

#: The keys that differ between two runs of the same options: wall-clock times.
TIMES = ("elapsed_seconds", "engine_seconds")


def _steady(doc):
    """``doc`` (a summary or a list of them) without its timings."""
    if isinstance(doc, list):
        return [_steady(d) for d in doc]
    return {k: v for k, v in doc.items() if k not in TIMES}


def _cli(capsys, *argv):
    code = main(["--no-progress", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def _same_as_the_command(capsys, report, *argv):
    """``report.to_dict()`` equals ``--json`` and ``report.text()`` the table, but for the times."""
    code, out, err = _cli(capsys, "--json", *argv)
    assert code == 0, err
    cli = json.loads(out)
    assert _steady(report.to_dict()) == _steady(cli)
    code, text, _ = _cli(capsys, *argv)
    assert code == 0

    def steady(t):
        return [line for line in t.splitlines() if not line.lstrip().startswith("elapsed")]

    assert steady(report.text()) == steady(text) and len(steady(text)) >= 3
    return cli


def test_default_exact_engine_to_dict_is_the_json(capsys):
    from checkers import check_probability

    report = check_probability(n=2, p_delay="1/10", sample=4, seed=1)
    cli = _same_as_the_command(capsys, report, "--n", "2", "--p-delay", "1/10", "--sample", "4", "--seed", "1")
    assert report.verdict == "holds" and report.complete and report.configurations == report.total == 4
    assert cli["engine"] == "exact" and cli["configurations"] == 4 and cli["space"] == 1050
    assert cli["p_delay_exact"] == "1/10" and cli["sample"] == {"k": 4, "seed": 1}
    assert 0 < cli["p_loss_of_separation"] < 1


def test_several_probabilities_are_a_list_as_in_the_json(capsys):
    from checkers import check_probability

    report = check_probability(n=2, p_delay=[0, Fraction(1, 10)], sample=3, seed=2, max_p="1/2", exact=True)
    docs = _same_as_the_command(capsys, report, "--n", "2", "--p-delay", "0,1/10", "--sample", "3", "--seed", "2",
                                "--max-p", "1/2", "--exact")
    assert [d["p_delay_exact"] for d in docs] == ["0/1", "1/10"] and [d["verdict"] for d in docs] == ["within"] * 2
    assert len(report.summaries) == 2 and report.verdict == "holds"


def test_lost_rounds_with_an_equipped_set_to_dict_is_the_json(capsys):
    from checkers import check_probability

    report = check_probability(n=2, p_lost="1/10", equipped=[0], sample=5, seed=3)
    cli = _same_as_the_command(capsys, report, "--n", "2", "--p-lost", "1/10", "--equipped", "0", "--sample", "5",
                               "--seed", "3")
    assert cli["p_lost_exact"] == "1/10" and "p_delay" not in cli
    assert cli["disturbance"] == {"kind": "lost"} and cli["equipage"] == {"equipped": [0]}
    assert "  p_lost " in report.text()


def test_monte_carlo_with_a_seed_to_dict_is_the_json_and_repeats(capsys):
    from checkers import check_probability

    options = {"n": 2, "p_delay": "0.1", "engine": "simulate", "runs": 40, "sample": 3, "seed": 7}
    report = check_probability(**options)
    cli = _same_as_the_command(capsys, report, "--n", "2", "--p-delay", "0.1", "--engine", "simulate", "--runs", "40",
                               "--sample", "3", "--seed", "7")
    assert cli["runs"] == 120 and cli["confidence"] == 0.95
    lo, hi = cli["interval_loss_of_separation"]
    assert 0 <= lo <= cli["p_loss_of_separation"] <= hi <= 1
    assert _steady(check_probability(**options).to_dict()) == _steady(report.to_dict())  # seeded: the same runs


def test_parametric_with_target_and_at_to_dict_is_the_json(capsys, tmp_path):
    from checkers import check_probability

    ours, theirs = tmp_path / "api.jsonl", tmp_path / "cli.jsonl"
    report = check_probability(n=2, target="1/1000", at="1/10", sample=6, seed=2, results=ours)
    cli = _same_as_the_command(capsys, report, "--n", "2", "--target", "1/1000", "--at", "1/10", "--sample", "6",
                               "--seed", "2", "--results", str(theirs))
    assert report.parametric and cli["parametric"] == "delay" and cli["target"] == "1/1000"
    assert cli["at"]["p"] == "1/10" and cli["p_star"] is not None
    lines = ours.read_text().splitlines()
    assert len(lines) == 6 and lines == theirs.read_text().splitlines()  # the API writes the command's records


def test_results_file_is_the_commands(capsys, tmp_path):
    from checkers import check_probability

    ours, theirs = tmp_path / "api.jsonl", tmp_path / "cli.jsonl"
    check_probability(n=2, p_delay="0.1", sample=3, seed=5, results=ours)
    assert _cli(capsys, "--n", "2", "--p-delay", "0.1", "--sample", "3", "--seed", "5", "--results", str(theirs))[0] == 0
    lines = ours.read_text().splitlines()
    assert len(lines) == 3 and lines == theirs.read_text().splitlines()


def test_a_float_reads_as_its_decimal():
    from checkers import check_probability

    by_text = check_probability(n=2, p_delay="1/10", sample=2, seed=1).to_dict()
    by_float = check_probability(n=2, p_delay=0.1, sample=2, seed=1).to_dict()
    assert by_float["p_delay_exact"] == "1/10" and _steady(by_float) == _steady(by_text)


@pytest.mark.parametrize("options, argv, api_words, cli_words", [
    ({"p_delay": "0.1", "max_p": "2"}, ["--p-delay", "0.1", "--max-p", "2"],
     "max_p '2' is outside [0, 1]", "--max-p '2' is outside [0, 1]"),
    ({"parametric": True, "p_delay": "0.1"}, ["--parametric", "--p-delay", "0.1"],
     "it takes no p_delay", "it takes no --p-delay"),
    ({"p_delay": "0.1", "engine": "simulate", "exact": True}, ["--p-delay", "0.1", "--engine", "simulate", "--exact"],
     "engine simulate: exact: a simulation estimates", "--engine simulate: --exact: a simulation estimates"),
    ({"p_delay": "0.1", "seed": 3}, ["--p-delay", "0.1", "--seed", "3"],
     "seed is the seed of sample", "--seed is the seed of --sample"),
    ({"p_lost": "0.1"}, ["--p-lost", "0.1"],
     "give resolver collaborative or equipped LIST", "give --resolver collaborative or --equipped LIST"),
    ({"target": "0"}, ["--target", "0"], "target '0': the risk budget", "--target '0': the risk budget"),
])
def test_a_refusal_names_the_parameter_and_the_command_the_flag(capsys, tmp_path, options, argv, api_words, cli_words):
    from checkers import check_probability

    results = tmp_path / "r.jsonl"
    with pytest.raises(OptionError) as caught:
        check_probability(n=2, results=results, **options)
    assert api_words in str(caught.value) and "--" not in str(caught.value)
    code, out, err = _cli(capsys, "--n", "2", "--results", str(results), *argv)
    assert code == 2 and out == "" and cli_words in err and err.count("\n") == 1
    assert not results.exists()  # refused before any file is opened


def test_an_unknown_or_mistyped_option_is_an_option_error():
    from checkers import check_probability

    with pytest.raises(OptionError, match="p_dealy"):
        check_probability(n=2, p_dealy="0.1")
    with pytest.raises(OptionError, match="fuel"):
        check_probability(n=2, p_delay="0.1", fuel="20")
    with pytest.raises(OptionError, match="exact"):
        check_probability(n=2, p_delay="0.1", exact="yes")
    with pytest.raises(OptionError, match="p_delay"):
        check_probability(n=2, p_delay=[0.1, "1/10"])  # the same probability twice


def test_the_package_exports_it_and_the_report_is_frozen():
    import checkers
    from checkers import ProbabilityReport, check_probability
    from checkers.api import CommandReport

    assert checkers.check_probability is check_probability and "check_probability" in checkers.__all__
    report = check_probability(n=2, p_delay="0", sample=2, seed=1)
    assert isinstance(report, ProbabilityReport) and isinstance(report, CommandReport)
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.verdict = "violation"  # type: ignore[misc]
    report.to_dict()["n"] = 99  # a copy: the report keeps its figures
    assert report.to_dict()["n"] == 2
    assert "check_probability" in report._repr_html_() and "holds" in report._repr_html_()


def test_rules_take_a_file_or_a_rules_object(tmp_path):
    from resolvers.rules import DEFAULT_RULES

    from checkers import check_probability

    rules = tmp_path / "rules.json"
    rules.write_text(json.dumps(DEFAULT_RULES.to_dict()))
    by_object = check_probability(n=2, p_delay="1/10", sample=2, seed=1, rules=DEFAULT_RULES).to_dict()
    by_file = check_probability(n=2, p_delay="1/10", sample=2, seed=1, rules=rules).to_dict()
    default = check_probability(n=2, p_delay="1/10", sample=2, seed=1).to_dict()
    assert _steady(by_object) == _steady(by_file) == _steady(default) and default["configurations"] == 2
    with pytest.raises(OptionError, match="rules must be a rules file or a RightOfWay"):
        check_probability(n=2, p_delay="1/10", rules=3)


def test_an_interrupted_run_is_a_partial_report_with_its_records(monkeypatch, tmp_path):
    from checkers import check_probability

    from .helpers import interrupt_exact_engine_after

    interrupt_exact_engine_after(monkeypatch, 2)
    results = tmp_path / "r.jsonl"
    report = check_probability(n=2, p_delay="0.1", sample=5, seed=1, results=results)
    assert report.verdict == "interrupted" and not report.complete
    assert report.configurations == 2 and report.total == 5 and report.to_dict()["complete"] is False
    assert len(results.read_text().splitlines()) == 2  # what was computed is kept
    assert "INTERRUPTED" in report.text()


def test_an_undecided_configuration_is_unknown(monkeypatch):
    from checkers import check_probability
    from checkers.probability import exact
    from checkers.probability.base import ConfigProbability

    original = exact.ExactEngine.results

    def one_undecided(self, request):
        for k, r in enumerate(original(self, request)):
            yield ConfigProbability(index=r.index, p_los=(), p_fe=(), decided=False, reason="test") if k == 1 else r

    monkeypatch.setattr(exact.ExactEngine, "results", one_undecided)
    report = check_probability(n=2, parametric=True, sample=3, seed=1)
    assert report.verdict == "unknown" and len(report.undecided) == 1 and report.to_dict()["undecided"] == 1


def test_the_command_imports_nothing_below_the_api():
    """check-probability is parse -> one checkers.api call -> print: no engine, model or resolver import."""
    import ast
    from pathlib import Path

    import checkers.cli.check_probability as command

    tree = ast.parse(Path(command.__file__).read_text())
    imported = {a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names}
    imported |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module}
    allowed = ("checkers.api", "checkers.cli", "checkers.vocabulary", "checkers.limits", "models.errors")
    toolkit = {m for m in imported if m.split(".")[0] in ("checkers", "models", "resolvers", "proofs")}
    below = sorted(m for m in toolkit if not any(m == a or m.startswith(a + ".") for a in allowed))
    assert "checkers.api" in toolkit and not below, below
