"""The proofs through the one door (issue 32): prove_pairwise, prove_live, prove_margin (and
prove_step, prove_safety) return frozen reports whose to_dict() is the command's --json,
refuse bad options naming the parameter (the command prints the flag), and the commands
are parse -> one API call -> print."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import pytest

from models.errors import OptionError

import checkers
from checkers import api
from checkers.api import CommandReport, LivenessProof, MarginProof, PairwiseProof, SafetyProof, StepReport
from checkers.vocabulary import HOLDS, INTERRUPTED, UNKNOWN, VIOLATION

#: Solver times: they differ between two runs of the same proof.
TIMING_KEYS = {"seconds", "solver_seconds"}
#: The smallest lattice with a configuration of two aircraft (4 vertices, plans of length 1).
SMALL = ["--lattice", "para:2x2", "--min-len", "1"]


def _timeless(doc: Any) -> Any:
    """``doc`` without its solver times, at every depth."""
    if isinstance(doc, dict):
        return {k: _timeless(v) for k, v in doc.items() if k not in TIMING_KEYS}
    if isinstance(doc, list):
        return [_timeless(v) for v in doc]
    return doc


def _json_of(main, argv: list[str], capsys, code: int = 0) -> dict[str, Any]:
    """What the command prints with ``--json`` (one line), after checking its exit status."""
    assert main([*argv, "--json"]) == code
    out = capsys.readouterr().out
    assert len(out.splitlines()) == 1
    return json.loads(out)


# -- to_dict() is the command's --json ---------------------------------------------------------
def test_prove_pairwise_report_is_its_json(capsys):
    from checkers.cli.prove_pairwise import main

    doc = _json_of(main, ["--lattice", "para:2x2"], capsys)
    report = checkers.prove_pairwise(lattice="para:2x2")
    assert isinstance(report, PairwiseProof) and isinstance(report, CommandReport)
    assert _timeless(report.to_dict()) == _timeless(doc)
    assert [(o["name"], o["status"]) for o in doc["obligations"]] == [("separation", "proved"), ("give_way", "proved")]
    assert report.verdict == HOLDS and report.trace is None and doc["trace"] is None
    assert json.loads(report.to_json()) == report.to_dict()
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.status = "unknown"  # type: ignore[misc]
    assert "PairwiseProof: proved" in report._repr_html_()


def test_prove_live_report_is_its_json_on_a_lattice(capsys):
    from checkers.cli.prove_live import main

    argv = ["--n", "2", *SMALL, "--max-bound", "2"]
    doc = _json_of(main, argv, capsys)
    report = checkers.prove_live(2, lattice="para:2x2", min_len=1, max_bound=2)
    assert isinstance(report, LivenessProof)
    # The witness is the configuration of a solver's model (any that attains the bound): not compared.
    mine, theirs = _timeless(report.to_dict()), _timeless(doc)
    assert isinstance(mine.pop("witness"), int) and isinstance(theirs.pop("witness"), int)
    assert mine == theirs
    # Hand-checked: on para:2x2 with plans of one edge, a give-way costs one extra edge at most.
    assert doc["bound"] == 1 and [q["status"] for q in doc["bound_queries"]] == ["sat", "unsat"]
    assert [o["name"] for o in doc["obligations"]] == ["rank", "single"] and report.verdict == HOLDS
    assert "LivenessProof: proved" in report._repr_html_()


def test_prove_live_without_a_bound_is_not_holds(capsys):
    # On a lattice the bound is part of the claim: B = 0 is refuted, so proved without a bound (exit 3).
    from checkers.cli.prove_live import main

    doc = _json_of(main, ["--n", "2", *SMALL, "--max-bound", "0"], capsys, code=3)
    report = api.prove_live(2, lattice="para:2x2", min_len=1, max_bound=0)
    assert doc["status"] == report.status == "proved" and doc["bound"] is None is report.result.bound
    assert report.proved and report.verdict == UNKNOWN


def test_prove_live_fuel_emergency_report_is_its_json(tmp_path, capsys):
    # Three aircraft, fuel 3, plans of exactly 3 edges: the first configuration in canonical
    # order where someone gives way runs out of fuel (tests/test_proofs_methods.py).
    from checkers.cli.prove_live import main

    cli_trace, api_trace = tmp_path / "cli.json", tmp_path / "api.json"
    argv = ["--n", "3", "--lattice", "para:3x3", "--min-len", "3", "--fuel", "3"]
    doc = _json_of(main, [*argv, "--trace-out", str(cli_trace)], capsys, code=1)
    report = checkers.prove_live(3, lattice="para:3x3", min_len=3, fuel=3, trace_out=api_trace)
    assert _timeless(report.to_dict()) == {**_timeless(doc), "trace": str(api_trace)}
    assert doc["witness"] == 0 and doc["trace"] == str(cli_trace) and report.verdict == VIOLATION
    assert json.loads(api_trace.read_text()) == json.loads(cli_trace.read_text())
    assert api.check_trace(api_trace).valid


def test_prove_margin_report_is_its_json(capsys):
    from checkers.cli.prove_margin import main

    doc = _json_of(main, [], capsys)
    report = checkers.prove_margin()
    assert isinstance(report, MarginProof) and report.to_dict() == doc  # no timings: exact
    assert report.verdict == HOLDS and doc["margin"] == 0.5 and doc["cases_checked"] == 1716
    assert len(doc["tight_cases"]) == 24 and not report.z3
    assert "<caption" in report._repr_html_() and "MarginProof" in report._repr_html_()


def test_prove_step_and_prove_safety_reports_are_their_json(capsys):
    from checkers.cli.prove_safety import main as safety_main
    from checkers.cli.prove_step import main as step_main

    step = checkers.prove_step(2, lattice="para:2x2", min_len=1)
    assert isinstance(step, StepReport) and isinstance(step, CommandReport)
    assert _timeless(step.to_dict()) == _timeless(_json_of(step_main, ["--n", "2", *SMALL], capsys))
    safety = checkers.prove_safety(2, lattice="para:2x2", min_len=1)
    assert isinstance(safety, SafetyProof) and isinstance(safety, CommandReport)
    doc = _json_of(safety_main, ["--n", "2", *SMALL, "--no-progress"], capsys)
    assert _timeless(safety.to_dict()) == _timeless(doc)
    assert step.verdict == safety.verdict == HOLDS and doc["method_used"] == "kind"


def test_an_interrupted_pairwise_proof_is_a_report_and_exit_130(monkeypatch, capsys):
    import proofs.pairwise

    from checkers.cli.prove_pairwise import main

    def interrupted(**kwargs):
        raise KeyboardInterrupt  # as Ctrl-C inside a Z3 query surfaces (no signal sent)

    monkeypatch.setattr(proofs.pairwise, "prove_pairwise", interrupted)
    report = checkers.prove_pairwise()
    assert report.status == INTERRUPTED == report.verdict and report.result is None
    assert report.to_dict() == {"status": "interrupted", "rules": "paper-default", "trace": None}
    assert "PairwiseProof: interrupted" in report._repr_html_()
    assert main(["--json"]) == 130
    captured = capsys.readouterr()
    assert json.loads(captured.out) == report.to_dict() and captured.err == "prove-pairwise: interrupted\n"
    assert main([]) == 130
    assert capsys.readouterr().out.strip().endswith("interrupted before every obligation was decided: not proved")


# -- refused options: the parameter in str(error), the flag from the command --------------------
REFUSED = [
    # (function, kwargs, what str(error) says, command, argv, what the command prints)
    ("prove_live", {"n": 3, "unbounded": True}, "n=3 needs a finite lattice",
     "prove_live", ["--n", "3", "--unbounded"], "--n 3 needs a finite lattice"),
    ("prove_pairwise", {"lattice": "hex:0"}, "lattice hex:0 has 1 vertex",
     "prove_pairwise", ["--lattice", "hex:0"], "--lattice hex:0 has 1 vertex"),
    ("prove_pairwise", {"timeout": 0}, "timeout must be > 0",
     "prove_pairwise", ["--timeout", "0"], "--timeout must be > 0"),
    ("prove_live", {"smt2": "/proc/aam-smt2"}, "cannot write into smt2 /proc/aam-smt2",
     "prove_live", ["--smt2", "/proc/aam-smt2"], "cannot write into --smt2 /proc/aam-smt2"),
    ("prove_step", {"n": 2, "unbounded": True, "history": 1}, "history needs a finite lattice",
     "prove_step", ["--n", "2", "--unbounded", "--history", "1"], "--history needs a finite lattice"),
    ("prove_safety", {"n": 2, "method": "magic"}, "method: unknown method 'magic'",
     "prove_safety", ["--n", "2", "--method", "magic"], "--method: unknown method 'magic'"),
    ("prove_safety", {"n": 2, "pdr_timeout": float("nan")}, "pdr_timeout must be > 0",
     "prove_safety", ["--n", "2", "--pdr-timeout", "nan"], "--pdr-timeout must be > 0"),
]


@pytest.mark.parametrize("function, kwargs, said, command, argv, printed", REFUSED)
def test_a_refused_option_names_the_parameter_and_the_command_its_flag(function, kwargs, said, command, argv,
                                                                       printed, capsys):
    import importlib

    with pytest.raises(OptionError) as error:
        getattr(api, function)(**kwargs)
    assert said in str(error.value) and "--" not in str(error.value)
    main = importlib.import_module(f"checkers.cli.{command}").main
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert printed in err and len(err.splitlines()) == 1


def test_the_refusal_table_covers_every_new_function():
    assert {row[0] for row in REFUSED} >= {"prove_pairwise", "prove_live", "prove_step", "prove_safety"}


@pytest.mark.parametrize("function, kwargs, words", [
    ("prove_margin", {"z3": "yes"}, "z3 is a flag: True or False"),
    ("prove_margin", {"bogus": 1}, "prove_margin(): got an unexpected keyword argument 'bogus'"),
    ("prove_live", {"max_bound": -1}, "max_bound must be a whole number of at least 0"),
    ("prove_pairwise", {"fuel": True}, "fuel must be a whole number of at least 1"),
    # the spelling threading is gone: the commands spell options once, at their error handler
    ("prove_step", {"spelling": {}}, "prove_step(): got an unexpected keyword argument 'spelling'"),
    ("prove_safety", {"spelling": {}}, "prove_safety(): got an unexpected keyword argument 'spelling'"),
])
def test_bad_options_are_option_errors(function, kwargs, words):
    with pytest.raises(OptionError, match="^" + words.replace("(", r"\(").replace(")", r"\)")):
        getattr(api, function)(**kwargs)


def test_options_with_digits_are_spelled_too():
    # {smt2} and {z3} were left in braces: the pattern of an option name had no digits.
    from models.errors import name_options

    from checkers.cli import FLAGS

    assert name_options("{smt2} and {z3:x}") == "smt2 and z3=x"
    assert name_options("{smt2} and {z3:x}", FLAGS) == "--smt2 and --z3 x"


# -- the names ----------------------------------------------------------------------------------
def test_the_proofs_are_importable_from_checkers():
    from checkers import LivenessProof, MarginProof, PairwiseProof, prove_live, prove_margin, prove_pairwise

    assert (prove_pairwise, prove_live, prove_margin) == (api.prove_pairwise, api.prove_live, api.prove_margin)
    for report in (PairwiseProof, LivenessProof, MarginProof, StepReport, SafetyProof):
        assert issubclass(report, CommandReport) and report.__dataclass_params__.frozen  # type: ignore[attr-defined]
    names = {"prove_pairwise", "prove_live", "prove_margin", "PairwiseProof", "LivenessProof", "MarginProof"}
    assert names <= set(checkers.__all__) and names <= set(api.__all__)


@pytest.mark.parametrize("function", ["prove_pairwise", "prove_live", "prove_margin", "prove_step", "prove_safety"])
def test_every_proof_function_has_a_numpy_docstring(function):
    doc = getattr(api, function).__doc__
    for section in ("Parameters", "Returns", "Raises", "Examples"):
        assert f"\n    {section}\n    {'-' * len(section)}\n" in doc, section


PROOF_COMMANDS = ["prove_pairwise", "prove_live", "prove_margin", "prove_step", "prove_safety", "proofs_common",
                  "check_trace"]


@pytest.mark.parametrize("module", PROOF_COMMANDS)
def test_the_proof_commands_import_nothing_below_the_api(module):
    # parse -> one checkers.api call -> print: no proofs.*, resolvers.*, models.* (but its errors)
    # or checkers internals in the command modules (checkers.progress: the one rule for bars).
    import ast
    from pathlib import Path

    allowed = ("checkers.api", "checkers.cli", "checkers.vocabulary", "checkers.limits", "models.errors",
               "checkers.progress", "__future__", "argparse", "sys", "typing", "pathlib", "json")
    tree = ast.parse(Path(checkers.__file__).with_name("cli").joinpath(f"{module}.py").read_text())
    imported = [alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names]
    imported += [node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module]
    assert imported, module
    assert [name for name in imported if not name.startswith(allowed)] == []
