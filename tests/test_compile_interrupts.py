"""An interrupt during numba's first compile leaves nothing broken (issue 27).

A SIGALRM of the fuzz test once landed inside llvmlite's object-cache callback while the
probability kernel compiled for the first time: the function's code library was left
half-built and every later call in the process failed ("no compiled object yet for
<Library 'explore_graph'>").  A user's Ctrl-C there took the same path.  Compiles now run
with the signals held (:func:`checkers.interrupts.deferred_interrupts`), so the compile
finishes, is cached, and the interrupt is then honoured.

The test runs in a child process with an empty numba cache (``NUMBA_CACHE_DIR``), as on a
new machine; the signal goes to the child, never to the test process.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ARGV = ["--n", "2", "--lattice", "para:2x2", "--min-len", "1", "--fuel", "3", "--p-delay", "0.1"]

#: The command twice in one process: the first is interrupted during its first compile.
TWICE = f"""
import sys
from checkers.cli.check_probability import main
first = main({ARGV!r})
print("first", first, flush=True)
second = main({ARGV!r})
print("second", second, flush=True)
"""


def _env(cache: Path) -> dict:
    return {**os.environ, "NUMBA_CACHE_DIR": str(cache)}  # PYTHONPATH: conftest puts this checkout first


@pytest.mark.slow  # two cold compiles of the kernels: about a minute on 2 cores
def test_ctrl_c_in_a_first_compile_is_130_and_the_next_call_works(tmp_path):
    pytest.importorskip("numba")
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", TWICE], env=_env(cache), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    err: list[str] = []
    sent = 0
    try:
        for line in proc.stderr:  # the announcements come before each compile starts
            err.append(line)
            if "compiling the probability kernel" in line:
                proc.send_signal(signal.SIGINT)
                sent += 1
        out = proc.stdout.read()
        proc.wait(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    err_text = "".join(err)
    assert sent == 1, err_text  # the cache was empty: the probability kernel compiled in this process
    assert "Traceback" not in err_text and "internal error" not in err_text, err_text
    assert "check-probability: interrupted" in err_text, err_text
    # interrupted (130), then the same command in the same process answers
    lines = out.splitlines()
    assert "first 130" in lines and lines[-1] == "second 0", (out, err_text)
    answer = lines[lines.index("first 130") + 1:-1]
    assert any(line.split()[:2] == ["1/10", "(0.1)"] for line in answer), out  # the table's row for p
    assert err_text.count("compiling the probability kernel") == 1, err_text  # the second call loaded the cache
    # the held compile finished and was cached: a new process loads it without compiling
    again = subprocess.run([sys.executable, "-c", "import sys; from checkers.cli.check_probability import main; "
                            f"sys.exit(main({ARGV!r}))"], env=_env(cache), capture_output=True, text=True,
                           timeout=600)
    assert again.returncode == 0, again.stderr
    assert "compiling" not in again.stderr and "Traceback" not in again.stderr, again.stderr
    row = [line for line in answer if line.split()[:2] == ["1/10", "(0.1)"]]
    assert [line for line in again.stdout.splitlines() if line.split()[:2] == ["1/10", "(0.1)"]] == row


#: Calls that deliver a signal to the calling process (or cut into its main thread).
SELF_SIGNALS = {"alarm", "setitimer", "raise_signal", "pthread_kill", "interrupt_main"}


def test_no_test_sends_a_signal_to_its_own_process():
    """Signals go to child processes only: one sent to the test process lands wherever its
    main thread is, a compile, a C callback or a third-party hook (issue 27).  Read from the
    tests' syntax trees, so a script handed to a child (a string) may do as it likes."""
    import ast

    found, calls = [], 0
    for path in sorted((ROOT / "tests").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if not isinstance(node, ast.Call):
                continue
            calls += 1
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            own_pid = any(isinstance(a, ast.Call) and getattr(a.func, "attr", getattr(a.func, "id", "")) == "getpid"
                          for a in node.args)
            if name in SELF_SIGNALS or (name in {"kill", "killpg"} and own_pid):
                found.append(f"{path.name}:{node.lineno}: {name}")
    assert calls > 1000  # the walk saw the suite
    assert found == []
