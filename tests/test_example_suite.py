"""The rule designer's example suite passes on the paper's table and fails, with a shrunk
replayable counterexample, on the weak table shipped next to it (issue 7's done-when)."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from checkers.cli.check_trace import check_trace_main
from checkers.traces.format import load_trace, replay

ROOT = Path(__file__).resolve().parents[1]
SUITE = ROOT / "examples" / "test_my_rules.py"
WEAK = ROOT / "examples" / "weak-rules.toml"


def suite_env(tmp_path: Path, rules: Path | None = None) -> dict[str, str]:
    """The environment of the suite's subprocess: this working tree first on the path,
    so it tests the code beside it, not whatever copy of the package is installed."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("AAM_", "PYTEST_"))}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    env["AAM_TRACE_DIR"] = str(tmp_path / "traces")
    if rules is not None:
        env["AAM_RULES"] = str(rules)
    return env


def run_suite(tmp_path: Path, rules: Path | None) -> subprocess.CompletedProcess:
    # cwd=tmp_path: hypothesis writes its .hypothesis/patches there, not into the repo.
    # -n 0: one process for its 8 tests; the project's addopts would start a worker per core
    # (three interpreters importing everything, beside the suite's own workers).
    return subprocess.run(
        [sys.executable, "-m", "pytest", str(SUITE), "-q", "-p", "no:cacheprovider", "--rootdir", str(ROOT), "-n", "0"],
        cwd=tmp_path, env=suite_env(tmp_path, rules), capture_output=True, text=True, timeout=600,
    )


def test_the_suite_imports_this_working_tree(tmp_path):
    # Whatever is installed (an older release, another worktree), the subprocess must
    # import the packages of this tree: else the tests below check some other code.
    probe = "import checkers, models, resolvers; print(checkers.__file__, models.__file__, resolvers.__file__)"
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=suite_env(tmp_path),
                         capture_output=True, text=True, timeout=60, check=True).stdout.split()
    assert len(out) == 3 and all(Path(f).resolve().is_relative_to(ROOT) for f in out), out


def test_the_example_suite_passes_on_the_paper_rules(tmp_path):
    result = run_suite(tmp_path, None)
    assert result.returncode == 0, result.stdout[-3000:]
    assert "8 passed" in result.stdout
    assert not (tmp_path / "traces").exists() or not any((tmp_path / "traces").iterdir())


@pytest.fixture(scope="module")
def weak_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("weak")
    return tmp, run_suite(tmp, WEAK)


def test_the_example_suite_fails_on_the_weak_rules(weak_run):
    _, result = weak_run
    assert result.returncode == 1
    out = result.stdout
    assert "6 failed, 2 passed" in out
    # The exhaustive small-N test and the conflict-biased strategy (issue 14) catch it too.
    assert ("assert_exhaustively_safe: 21 of 1,050 configurations of N=2 on hex:2 violate (21 loss_of_separation)"
            in out)
    assert re.search(r"(Falsifying example|Failing test case): test_conflicting_configurations_are_safe", out)
    assert "assert_exactly_one_gives_way: neither gives way in a vertex conflict under rules 'weak-forgot-300'" in out
    assert "assert_keeps_separation: aircraft 0 and 1 lose separation" in out
    # hypothesis < 6.16x says "Falsifying example", newer releases "Failing test case"
    assert re.search(r"(Falsifying example|Failing test case): test_no_loss_of_separation_from_take_off", out)
    assert "assert_not_worse_than_optimal: outcome loss_of_separation where a conflict-free plan lands everyone" in out


def test_the_weak_rules_counterexample_is_shrunk_and_replays(weak_run):
    tmp, _ = weak_run
    path = tmp / "traces" / "assert_keeps_separation-test_no_loss_of_separation_from_take_off.json"
    trace = load_trace(path)
    doc = trace.document
    # Shrunk: two aircraft, meeting head-on on the NW-SE line the weak table forgot.
    assert len(doc["aircraft"]) == 2
    assert sorted(doc["steps"][0]["headings"]) == [2, 5]
    assert doc["violation"]["kind"] == "loss_of_separation" and doc["violation"]["aircraft"] == [0, 1]
    assert doc["rules"]["name"] == "weak-forgot-300" and "start" not in doc
    assert replay(trace) == []
    assert json.loads(path.read_text()) == doc
    assert check_trace_main([str(path)]) == 0  # the command a user would run
