"""Lint, types and packaging habits (issue 32): the configuration that .ci/run enforces.

``.ci/run`` runs ``ruff check .`` and ``mypy`` and fails on findings; here the pieces they
rely on are checked, and ruff itself is run (it takes a fraction of a second), so a
finding fails the suite too.  mypy is left to .ci/run (tens of seconds from a cold cache).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from .helpers import PACKAGES, ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_package_is_typed_and_ships_its_marker():
    assert PYPROJECT["tool"]["setuptools"]["package-data"] == {"*": ["py.typed"]}
    assert [p for p in PACKAGES if (ROOT / p / "py.typed").is_file()] == list(PACKAGES)


def test_mypy_names_its_files_and_is_strict_on_the_models_and_the_api():
    mypy = PYPROJECT["tool"]["mypy"]
    assert "models" in mypy["files"]
    strict = {m for o in mypy["overrides"] if o.get("strict") for m in o["module"]}
    assert {"models.*", "checkers.api", "checkers.api.*"} <= strict and "checkers/api" in mypy["files"]
    assert all((ROOT / f).exists() for f in mypy["files"])


def test_ci_and_pre_commit_run_both_tools():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "python3 -m ruff check .\n" in ci and "python3 -m mypy\n" in ci and "\nset -euo pipefail\n" in ci
    hooks = (ROOT / ".pre-commit-config.yaml").read_text()
    assert "entry: ruff check" in hooks and "entry: mypy" in hooks
    extra = " ".join(PYPROJECT["project"]["optional-dependencies"]["test"])
    assert "ruff" in extra and "mypy" in extra


@pytest.mark.skipif(shutil.which("ruff") is None and not (Path(sys.executable).parent / "ruff").exists(),
                    reason="ruff is in [test]; not installed here")
def test_ruff_check_from_the_root_is_clean():
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    done = subprocess.run([ruff, "check", ".", "--no-cache", "--output-format", "concise"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    # it saw the tests, benches and examples too (not only the packages)
    listed = subprocess.run([ruff, "check", ".", "--show-files"], cwd=ROOT, capture_output=True, text=True, timeout=120).stdout
    for folder in ("tests/", "bench/", "examples/", "models/", "checkers/"):
        assert f"/{folder}" in listed, folder


def _bench_breaches(source: str) -> list[str]:
    """What a bench script does that the habit forbids: ``sys.path`` edits, a private name
    imported from the project, an attribute ``x._name`` of anything but ``self``/``cls``."""
    import ast

    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in PACKAGES:
            found += [f"from {node.module} import {a.name}" for a in node.names if a.name.startswith("_")]
        elif isinstance(node, ast.Attribute):
            if node.attr == "path" and isinstance(node.value, ast.Name) and node.value.id == "sys":
                found.append("sys.path")
            elif (node.attr.startswith("_") and not node.attr.startswith("__")
                  and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
                found.append(ast.unparse(node))
    return found


def test_benches_import_the_installed_package_by_public_names():
    # The rule of issue 32: a bench measures what a user can call, so it must run against an
    # installed package without path tricks or private names.
    assert sorted(_bench_breaches("import sys\nsys.path.insert(0, '.')\nfrom checkers.api.design import _sample\n"
                                  "r = load()\nr._decide = f\nself._x = 1\n")) == [
        "from checkers.api.design import _sample", "r._decide", "sys.path"]
    scripts = sorted((ROOT / "bench").glob("*.py"))
    assert len(scripts) >= 10
    assert {p.name: b for p in scripts if (b := _bench_breaches(p.read_text()))} == {}
