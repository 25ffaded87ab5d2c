"""The console scripts' launcher (checkers/_launch.py): a Ctrl-C while a command's module
is still importing is "interrupted", exit 130, no traceback (issue 32's leftover).

The children import the command exactly as the generated console script does
(``from MODULE import ATTR; sys.exit(ATTR())``, read from ``[project.scripts]``). A
``sitecustomize`` on their ``PYTHONPATH`` puts a finder first on ``sys.meta_path`` that,
when the command's module ``checkers.cli.NAME`` is looked up, touches a marker file and
sleeps: the test waits for the marker and sends SIGINT to the child (never to itself).
"""

from __future__ import annotations

import importlib
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from checkers import _launch

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS: dict[str, str] = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]

SLOW_IMPORT = '''\
import os, sys, time

class _SlowCommandImport:
    """Sleeps when the command's module is looked up: the window a Ctrl-C lands in."""

    def find_spec(self, name, path=None, target=None):
        if name == os.environ["AAM_SLOW_IMPORT"]:
            open(os.environ["AAM_SLOW_MARK"], "w").close()
            # Short sleeps, not one long one: numpy's BLAS threads exist by now, and a SIGINT
            # the kernel hands to one of them does not wake a main thread blocked in one
            # sleep(60); the handler runs at the next bytecode, as in a real import's work.
            for _ in range(6000):
                time.sleep(0.01)
        return None

sys.meta_path.insert(0, _SlowCommandImport())
'''


def _interrupt_while_importing(tmp_path: Path, entries: dict[str, tuple[str, str, str]]) -> dict[str, tuple[int, str, str]]:
    """Start one child per ``name: (module, attr, slow module)``, SIGINT each once its slow
    import has begun; ``name: (status, stdout, stderr)``."""
    (tmp_path / "sitecustomize.py").write_text(SLOW_IMPORT)
    path = os.pathsep.join([str(tmp_path), str(ROOT), os.environ.get("PYTHONPATH", "")])
    children = {}
    for name, (module, attr, slow) in entries.items():
        env = {**os.environ, "PYTHONPATH": path, "AAM_SLOW_IMPORT": slow, "AAM_SLOW_MARK": str(tmp_path / f"{name}.mark")}
        code = f"import sys; from {module} import {attr}; sys.exit({attr}())"
        # SIGINT back to its default in the child: a shell that started pytest in the
        # background leaves it ignored, and Python would then never raise KeyboardInterrupt.
        children[name] = subprocess.Popen([sys.executable, "-c", code, "--help"], env=env, stdout=subprocess.PIPE,
                                          stderr=subprocess.PIPE, text=True,
                                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    out = {}
    try:
        deadline = time.monotonic() + 60
        for name, child in children.items():
            mark = tmp_path / f"{name}.mark"
            while not mark.exists() and child.poll() is None and time.monotonic() < deadline:
                time.sleep(0.02)
            assert mark.exists(), f"{name}: the command's import never reached the slow finder"
            child.send_signal(signal.SIGINT)
        for name, child in children.items():
            stdout, stderr = child.communicate(timeout=30)
            out[name] = (child.returncode, stdout, stderr)
    finally:
        for child in children.values():
            if child.poll() is None:
                child.kill()
                child.wait()
    return out


def test_ctrl_c_while_any_command_imports_is_interrupted_130_without_a_traceback(tmp_path):
    entries = {}
    for script, target in sorted(SCRIPTS.items()):
        module, _, attr = target.partition(":")
        entries[script] = (module, attr, _launch.command_module(attr))
    assert len(entries) >= 15
    results = _interrupt_while_importing(tmp_path, entries)
    assert len(results) == len(entries)
    for script, (status, stdout, stderr) in results.items():
        assert (status, stdout, stderr) == (130, "", f"{script}: interrupted\n"), script


def test_the_old_entry_shows_the_window_is_real(tmp_path):
    # The same interrupt through `from checkers.cli.NAME import main` (the entry before the
    # launcher): Python's traceback, and death by SIGINT. So the test above is not vacuous.
    (status, stdout, stderr), = _interrupt_while_importing(
        tmp_path, {"check-safety": ("checkers.cli.check_safety", "main", "checkers.cli.check_safety")}).values()
    assert status == -signal.SIGINT and "Traceback" in stderr and "KeyboardInterrupt" in stderr


def test_the_launcher_runs_main_and_names_only_commands(capsys):
    from checkers.cli.common import EXIT_INTERRUPTED

    assert _launch.EXIT_INTERRUPTED == EXIT_INTERRUPTED == 130
    assert _launch.check_trace(["--version"]) == 0
    assert capsys.readouterr().out.startswith("check-trace ")
    assert _launch.command_module("prove_pairwise") == "checkers.cli.prove_pairwise"
    for name in ("common", "nope", "_launch", "__path__", "proofs_common.x"):
        with pytest.raises(AttributeError):
            getattr(_launch, name)
    # every command module with a main is reachable (what a new [project.scripts] line names)
    commands = [p.stem for p in (ROOT / "checkers" / "cli").glob("*.py")
                if p.stem != "common" and "entry_point(" in p.read_text()]
    assert len(commands) >= 15
    for stem in commands:
        assert hasattr(importlib.import_module(_launch.command_module(stem)), "main"), stem
