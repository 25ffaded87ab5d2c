"""Every public function of the API has a NumPy docstring (Parameters, Returns, Raises,
Examples), the reference page renders them, and their examples run (issue 32)."""

from __future__ import annotations

import doctest
import importlib
import inspect
import os
from pathlib import Path

import pytest

import checkers.api as api

ROOT = Path(__file__).resolve().parent.parent
SECTIONS = ("Parameters", "Returns", "Raises", "Examples")
FUNCTIONS = sorted(n for n in api.__all__ if inspect.isfunction(getattr(api, n)))


def test_the_api_has_the_commands_as_functions():
    commands = {"check_safety", "check_trace", "check_probability", "compare_resolvers", "design_rules", "diff_rules",
                "export_model", "export_scenario", "replay_bluesky", "show_trace", "prove_step", "prove_safety",
                "prove_pairwise", "prove_live", "prove_margin"}
    assert commands <= set(FUNCTIONS), sorted(commands - set(FUNCTIONS))
    assert len(FUNCTIONS) >= 25


@pytest.mark.parametrize("name", FUNCTIONS)
def test_every_public_function_has_a_numpy_docstring(name):
    doc = inspect.getdoc(getattr(api, name)) or ""
    missing = [s for s in SECTIONS if f"\n{s}\n{'-' * len(s)}\n" not in doc]
    assert missing == [], f"checkers.api.{name}: no {', '.join(missing)} section"


def test_the_examples_run(monkeypatch):
    monkeypatch.chdir(ROOT)  # examples name files of the repository (docs/traces/...)
    tried = 0
    for name in FUNCTIONS:
        func = getattr(api, name)
        globs = dict(vars(importlib.import_module(func.__module__)))
        for test in doctest.DocTestFinder().find(func, name, globs=globs):
            runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
            runner.run(test, out=lambda text: None)
            assert runner.failures == 0, f"checkers.api.{name}: its example fails ({runner.failures} of {runner.tries})"
            tried += runner.tries
    assert tried >= 40 and os.getcwd() == str(ROOT)  # 48 examples today
