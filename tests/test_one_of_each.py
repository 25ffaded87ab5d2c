"""One of each (issue 21): one atomic writer, one set of proof verdicts, one name for exit 3,
one interrupt module, one version printed by every command.

The "only here" checks parse every module with :mod:`ast` (as tests/test_layout.py does)
and count what they saw, so that a walk over nothing cannot pass.
"""

from __future__ import annotations

import ast
import functools
import importlib
import os
import tomllib
from pathlib import Path

import pytest

from models.errors import OptionError

import checkers
from checkers import atomic
from checkers._version import __version__

from .helpers import ROOT, package_trees

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SCRIPTS = PYPROJECT["project"]["scripts"]


@functools.cache
def trees() -> dict[str, ast.Module]:
    """Every source file of the four packages by path from the root (``checkers/atomic.py``)."""
    return {str(path.relative_to(ROOT)): tree for path, tree in package_trees().items()}


# -- the version ------------------------------------------------------------------------------
def test_the_version_is_defined_once_and_read_by_pyproject():
    assert __version__ == "0.2.0" and checkers.__version__ == __version__
    assert "version" not in PYPROJECT["project"] and PYPROJECT["project"]["dynamic"] == ["version"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "checkers._version.__version__"}
    # no other module spells a version
    spelled = [name for name, tree in trees().items() for node in ast.walk(tree)
               if isinstance(node, ast.Constant) and node.value in ("0.1.0", "0.2.0")]
    assert spelled == ["checkers/_version.py"]


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_every_command_prints_its_version_and_exits_0(script, capsys):
    module, _, function = SCRIPTS[script].partition(":")
    main = getattr(importlib.import_module(module), function)
    assert main(["--version"]) == 0
    out, err = capsys.readouterr()
    assert (out, err) == (f"{script} 0.2.0\n", "")


def test_there_are_as_many_commands_as_cli_modules_with_a_main():
    # the parametrisation above is not vacuous: every command module is a console script
    commands = {p.stem for p in (ROOT / "checkers" / "cli").glob("*.py")
                if p.stem != "common" and "entry_point(" in p.read_text()}
    assert len(SCRIPTS) >= 11
    # every script goes through the launcher (checkers/_launch.py), named by its module
    assert {target.partition(":")[0] for target in SCRIPTS.values()} == {"checkers._launch"}
    assert {target.partition(":")[2] for target in SCRIPTS.values()} == commands


# -- one atomic writer --------------------------------------------------------------------------
def _calls(tree: ast.Module, names: set[str]) -> list[int]:
    """Lines calling ``X.name`` or ``name`` for ``name`` in ``names``."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
            if name in names:
                found.append(node.lineno)
    return found


def test_only_checkers_atomic_stages_and_renames_files():
    # os.replace / os.rename / mkstemp / NamedTemporaryFile: the makings of an atomic write
    writers = {name: lines for name, tree in trees().items()
               if (lines := _calls(tree, {"replace", "rename", "mkstemp", "NamedTemporaryFile"}))
               and name != "checkers/atomic.py"}
    # str.replace is a call named "replace" too: keep only the os-module ones
    writers = {name: lines for name, lines in writers.items()
               if any(isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
                      and isinstance(n.func.value, ast.Name) and n.func.value.id in ("os", "tempfile")
                      and n.lineno in lines for n in ast.walk(trees()[name]))}
    assert writers == {}
    assert len(_calls(trees()["checkers/atomic.py"], {"mkstemp"})) >= 2  # the detector sees the one writer


def test_write_text_is_whole_or_not_at_all(tmp_path, monkeypatch):
    target = tmp_path / "out.txt"
    target.write_text("old")
    os.chmod(target, 0o600)
    assert atomic.write_text(target, "new", option="-o") == target
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o600  # mode kept
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.os, "replace", full)
    with pytest.raises(OptionError, match=rf"^cannot write -o {target}: No space left on device$"):
        atomic.write_text(target, "newer", option="-o")
    with pytest.raises(OSError):  # a library call: the operating system's error as it is
        atomic.write_text(target, "newer")
    assert target.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_atomic_files_are_renamed_together_or_not_at_all(tmp_path):
    out = tmp_path / "d"
    with atomic.AtomicFiles(out) as files:
        files.path("a.txt").write_text("A")
        png = files.path("b.png")
        assert png.suffix == ".png" and png.parent == out  # a library may pick the format by suffix
        png.write_text("B")
        assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == []
    assert files.written == [out / "a.txt", out / "b.png"]
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.png"]
    with pytest.raises(RuntimeError):
        with atomic.AtomicFiles(out) as files:
            files.path("a.txt").write_text("A2")
            raise RuntimeError("the search failed half way")
    assert (out / "a.txt").read_text() == "A" and sorted(p.name for p in out.iterdir()) == ["a.txt", "b.png"]


def test_the_cli_reexports_the_writer():
    from checkers.cli import common

    assert common.AtomicText is atomic.AtomicText and common.atomic_path is atomic.atomic_path
    assert common.check_output_file is atomic.check_output_file and common.write_text is atomic.write_text


# -- one set of proof verdicts ----------------------------------------------------------------
VERDICT_WORDS = {"proved", "counterexample", "refuted", "reachable", "unreachable", "undecided", "sat", "unsat"}


def _verdict_literals(tree: ast.Module) -> list[tuple[int, str]]:
    """String constants spelling a verdict, other than dict keys (JSON field names) and docstrings."""
    keys = {id(k) for node in ast.walk(tree) if isinstance(node, ast.Dict) for k in node.keys if k is not None}
    docs = {id(node.body[0].value) for node in ast.walk(tree)
            if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef)) and node.body
            and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)}
    return [(node.lineno, node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and node.value in VERDICT_WORDS
            and id(node) not in keys and id(node) not in docs]


def test_proof_verdicts_are_spelled_only_in_proofs_verdicts():
    scanned = {name: tree for name, tree in trees().items()
               if name.startswith("proofs/") or Path(name).name.startswith("prove_") or name.endswith("proofs_common.py")}
    assert len(scanned) >= 14
    spelled = {name: found for name, tree in scanned.items()
               if (found := _verdict_literals(tree)) and name != "proofs/verdicts.py"}
    assert spelled == {}
    assert len(_verdict_literals(trees()["proofs/verdicts.py"])) >= 8  # the detector sees the definitions


def test_every_proofs_module_reexports_the_same_objects():
    from proofs import liveness, pairwise, reach, safety, step, verdicts

    assert pairwise.COUNTEREXAMPLE is step.COUNTEREXAMPLE is verdicts.COUNTEREXAMPLE == "counterexample"
    assert pairwise.PROVED is step.PROVED is safety.PROVED is verdicts.PROVED == "proved"
    assert safety.REFUTED is verdicts.REFUTED == "refuted" and reach.UNREACHABLE is verdicts.UNREACHABLE
    assert liveness.overall is verdicts.overall
    assert verdicts.overall(["proved", "unknown"]) == "unknown"
    assert verdicts.overall(["unknown", "counterexample"]) == "counterexample" and verdicts.overall([]) == "proved"
    assert [verdicts.from_answer(a) for a in ("unsat", "sat", "unknown")] == ["proved", "counterexample", "unknown"]


# -- one name for exit 3 ------------------------------------------------------------------------
def test_exit_statuses_have_one_name_each_in_checkers_cli_common():
    cli = {name: tree for name, tree in trees().items() if name.startswith("checkers/cli/")}
    assert len(cli) >= 12
    named, literal = {}, {}
    for name, tree in cli.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id.startswith("EXIT_") for t in node.targets):
                named.setdefault(name, []).append(node.targets[0].id)
            if isinstance(node, ast.Return) and isinstance(node.value, ast.Constant) and type(node.value.value) is int:
                literal.setdefault(name, []).append(node.lineno)
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "exit"
                    and node.args and isinstance(node.args[0], ast.Constant) and type(node.args[0].value) is int):
                literal.setdefault(name, []).append(node.lineno)
    assert named == {"checkers/cli/common.py": ["EXIT_HOLDS", "EXIT_VIOLATION", "EXIT_USAGE", "EXIT_INCONCLUSIVE",
                                                "EXIT_INTERRUPTED"]}
    assert literal == {}


# -- the interrupt machinery ----------------------------------------------------------------------
def test_the_interrupt_machinery_lives_in_checkers_interrupts_and_says_why():
    from checkers import interrupts
    from checkers.cli import common

    doc = interrupts.__doc__
    for reason in ("Z3 swallowed Ctrl-C", "__del__", "ctypes.ArgumentError", "import hook", "SIGTERM"):
        assert reason in doc, reason
    assert common.guard_z3_interrupts is interrupts.guard_z3_interrupts
    signals = {name: lines for name, tree in trees().items()
               if (lines := _calls(tree, {"set_wakeup_fd", "getsignal"})) or
               any(isinstance(n, ast.Attribute) and n.attr == "meta_path" for n in ast.walk(tree))}
    assert sorted(signals) == ["checkers/interrupts.py"]
