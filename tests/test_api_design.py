"""compare_resolvers, design_rules, diff_rules: the commands as functions (issue 32, "one door").

Each report's ``to_dict()`` is the command's ``--json``, a refused option names the API's
parameter (and the command its flag, exit 2, nothing written), and each command module
imports nothing below :mod:`checkers.api`.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path
from typing import Any

import pytest

from models.errors import OptionError

import checkers
from checkers.api import compare_resolvers, design_rules, diff_rules
from checkers.cli import compare_resolvers as compare_cli
from checkers.cli import design_rules as design_cli
from checkers.cli import diff_rules as diff_cli

ROOT = Path(__file__).resolve().parents[1]
WEAK = ROOT / "examples" / "weak-rules.toml"


def _captured(monkeypatch: pytest.MonkeyPatch, module: Any, name: str) -> list[Any]:
    """The reports the command module's one API call returns, kept as the command runs."""
    reports: list[Any] = []
    real = getattr(module, name)

    def keep(*args: Any, **kwargs: Any) -> Any:
        reports.append(real(*args, **kwargs))
        return reports[-1]

    monkeypatch.setattr(module, name, keep)
    return reports


def _timeless(doc: Any) -> Any:
    """``doc`` without its wall-clock figures (``seconds``), which differ between two runs."""
    if isinstance(doc, dict):
        return {k: _timeless(v) for k, v in doc.items() if k != "seconds"}
    if isinstance(doc, list):
        return [_timeless(v) for v in doc]
    return doc


# -- the names -------------------------------------------------------------------------------------
def test_from_checkers_import_the_three():
    from checkers import ComparisonReport, DesignReport, DiffReport
    from checkers import compare_resolvers as c
    from checkers import design_rules as d
    from checkers import diff_rules as f

    assert (c, d, f) == (compare_resolvers, design_rules, diff_rules)
    assert {"compare_resolvers", "design_rules", "diff_rules", "ComparisonReport", "DesignReport",
            "DiffReport"} <= set(checkers.__all__)
    for report in (ComparisonReport, DesignReport, DiffReport):
        assert issubclass(report, checkers.api.CommandReport) and report.__dataclass_params__.frozen  # type: ignore[attr-defined]


ALLOWED = ("checkers.api", "checkers.cli", "checkers.vocabulary", "checkers.limits", "models.errors")


@pytest.mark.parametrize("module", [compare_cli, design_cli, diff_cli, checkers.cli])
def test_the_command_imports_nothing_below_the_api(module):
    tree = ast.parse(Path(module.__file__).read_text())
    imported = [node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module]
    imported += [alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names]
    ours = [name for name in imported if name.split(".")[0] in ("checkers", "models", "resolvers", "proofs")]
    assert ours and all(name == "checkers.api" or name.startswith(ALLOWED) for name in ours), ours


# -- diff-rules --------------------------------------------------------------------------------------
def test_diff_rules_to_dict_is_the_json(tmp_path, capsys, monkeypatch):
    reports = _captured(monkeypatch, diff_cli, "diff_rules")
    assert diff_cli.main(["default", str(WEAK), "--n", "2", "--json", "--no-progress", "--max-traces", "3",
                          "--traces", str(tmp_path / "cli")]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert len(reports) == 1 and reports[0].to_dict() == doc
    # The same call from Python, traces elsewhere: the same figures (tests/test_diff_rules.py: 21 broken).
    report = diff_rules("default", WEAK, n=2, traces=tmp_path / "api", max_traces=3, progress=False)
    assert report.verdict == "violation" and (doc["broken"], doc["both_safe"]) == (21, 1_029)
    assert [Path(t).name for t in report.to_dict()["traces"]] == [Path(t).name for t in doc["traces"]]
    assert len(doc["traces"]) == 3 and all(Path(t).is_file() for t in report.traces)
    assert {**report.to_dict(), "traces": []} == {**doc, "traces": []}
    # The text is what the command prints without --json.
    assert diff_cli.main(["default", str(WEAK), "--n", "2", "--no-progress"]) == 1
    text = capsys.readouterr().out
    assert text == diff_rules("default", WEAK, n=2, progress=False).text() + "\n"
    assert "  broken           21  (A safe, B violates)" in text


def test_diff_rules_refuses_a_traces_file_naming_the_parameter(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("keep")
    with pytest.raises(OptionError) as err:
        diff_rules("default", "default", n=2, traces=f)
    assert str(err.value).startswith("cannot write into traces ") and "--traces" not in str(err.value)
    assert diff_cli.main(["default", "default", "--n", "2", "--traces", str(f)]) == 2
    assert "diff-rules: error: cannot write into --traces " in capsys.readouterr().err
    assert f.read_text() == "keep"
    with pytest.raises(OptionError, match=r"^examples must be a whole number of at least 0"):
        diff_rules("default", "default", n=2, examples=-1)
    with pytest.raises(OptionError, match=r"diff_rules\(\).*'sample'"):
        diff_rules("default", "default", n=2, sample=5)  # type: ignore[call-arg]


# -- design-rules ------------------------------------------------------------------------------------
def test_design_rules_to_dict_is_the_json(tmp_path, capsys, monkeypatch):
    reports = _captured(monkeypatch, design_cli, "design_rules")
    out = tmp_path / "cli"
    assert design_cli.main(["--n", "2", "--limit", "2", "-o", str(out), "--quiet", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(reports) == 1 and reports[0].to_dict() == doc
    assert doc["out"] == str(out) and sorted(Path(f).name for f in doc["files"]) == sorted(p.name for p in out.iterdir())
    # The first two tables of the default space: the paper's, and one the pairwise proof refutes.
    assert (doc["candidates"], doc["pruned"], doc["evaluated"], doc["verdict"]) == (2, 1, {"2": 1}, "holds")
    records = [json.loads(line) for line in (out / "candidates.jsonl").read_text().splitlines()]
    assert [r["proof"]["status"] for r in records] == ["proved", "counterexample"]
    assert doc["best"]["name"] == "paper-default" and doc["best"]["evaluations"]["2"]["configurations"] == 1_050
    # From Python into another directory: the same ranking and figures, but for the times.
    report = design_rules(n=2, limit=2, out=tmp_path / "api", progress=False)
    mine = {**report.to_dict(), "out": None, "files": [Path(f).name for f in report.files]}
    assert _timeless(mine) == _timeless({**doc, "out": None, "files": [Path(f).name for f in doc["files"]]})
    again = [json.loads(line) for line in (tmp_path / "api" / "candidates.jsonl").read_text().splitlines()]
    assert [(r["name"], r["rank"]) for r in again] == [(r["name"], r["rank"]) for r in records]


def test_design_rules_show_space(capsys):
    assert design_cli.main(["--show-space", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    report = design_rules(show_space=True)
    assert report.to_dict() == doc and doc["distinct"] == 519  # tests/test_design_rules.py: the default space
    assert doc["blocks"] == {"angle actions": 48, "head-on rule": 40, "manoeuvre": 328, "mirrored table": 96,
                             "look-ahead": 10}
    assert design_cli.main(["--show-space"]) == 0
    assert capsys.readouterr().out == report.text() + "\n"


def test_design_rules_refusals_name_the_parameter(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("keep")
    with pytest.raises(OptionError, match=r"^out=DIR is required"):
        design_rules(n=[2])
    with pytest.raises(OptionError, match=r"^cannot write into out .*is not a directory"):
        design_rules(n=[2], out=f)
    with pytest.raises(OptionError, match=r"^n must be a whole number of at least 2, not 1"):
        design_rules(n=[1], out=tmp_path / "o")
    with pytest.raises(OptionError, match=r"^keep must be a whole number of at least 1"):
        design_rules(n=[2, 3], keep=[0], out=tmp_path / "o")
    assert design_cli.main(["--n", "2", "-o", str(f), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("design-rules: error: cannot write into -o/--out ") and err.count("\n") == 1
    assert f.read_text() == "keep" and not (tmp_path / "o").exists()


# -- compare-resolvers -------------------------------------------------------------------------------
SMALL = ["--n", "2", "--slow-sample", "5", "--no-oracle", "--mip-sample", "0", "--no-variants", "--no-fuel-curve",
         "--workers", "1", "--no-progress"]


def test_compare_resolvers_to_dict_is_the_json(tmp_path, capsys, monkeypatch):
    reports = _captured(monkeypatch, compare_cli, "compare_resolvers")
    out = tmp_path / "report"
    assert compare_cli.main([*SMALL, "--json", "-o", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(reports) == 1 and reports[0].to_dict() == doc
    assert doc["verdict"] == "holds" and doc["reasons"] == [] and doc["n"] == [2]
    # tests/test_compare.py: with one N and these options, 4 of the 10 claims are not tested.
    assert (doc["not_tested"], len(doc["claims"])) == (4, 10)
    assert doc["hold"] + doc["do_not_hold"] == 6
    assert {(r["label"], r["configurations"]) for r in doc["runs"]} == {
        ("implicit", 1_050), ("collaborative", 1_050), ("strategic", 5)}
    assert all(r["outcomes"]["loss_of_separation"] == 0 for r in doc["runs"])
    assert doc["index"] == str(out.resolve() / "index.md") and str(out.resolve() / "summary.json") in doc["files"]
    assert all(Path(f).is_file() for f in doc["files"])
    # The command line the report records is what was typed.
    summary = json.loads((out / "summary.json").read_text())
    assert summary["context"]["command"].startswith("compare-resolvers --n 2 --slow-sample 5")


def test_compare_resolvers_refusals_name_the_parameter(tmp_path, capsys):
    out = tmp_path / "report"
    with pytest.raises(OptionError, match=r"^mip_sample must be ≥ 0, got -1$"):
        compare_resolvers(n=2, output=out, mip_sample=-1)
    with pytest.raises(OptionError, match=r"^p_delay"):
        compare_resolvers(n=2, output=out, p_delay="2")
    with pytest.raises(OptionError, match=r"^output=DIR is required"):
        compare_resolvers(n=2)
    assert compare_cli.main([*SMALL, "--mip-sample", "-1", "-o", str(out)]) == 2
    assert capsys.readouterr().err == "compare-resolvers: error: --mip-sample must be ≥ 0, got -1\n"
    assert compare_cli.main([*SMALL, "--p-delay", "2", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("compare-resolvers: error: --p-delay") and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("call", ["design_rules", "diff_rules", "compare_resolvers"])
def test_progress_must_be_a_bool_in_every_design_function(call, tmp_path):
    # One input rule for the three (api/_common._progress): "yes" is no flag, and nothing is written.
    import checkers

    func = getattr(checkers, call)
    args = {"design_rules": dict(n=2, limit=1, out=tmp_path / "o"), "diff_rules": dict(a="default", b=WEAK, n=2),
            "compare_resolvers": dict(n=2, output=tmp_path / "o")}[call]
    with pytest.raises(OptionError, match="progress"):
        func(**args, progress="yes")
    assert not (tmp_path / "o").exists()
