"""The testing kit catches rare faults: every mutant `check-safety --n 3` flags fails the
example suite (examples/test_my_rules.py), called in-process with the mutant as AAM_RULES.

Mutants: tests/kit_mutants.py, one field of the paper's table changed at a time.  Measured
on hex:2 (N = 2 / N = 3 configurations violating; tests pin them): 16 of the 26 are flagged
at N = 3, eight of them by fewer than 1 % of the 13,840 configurations (12 to 132).
The default run checks a representative subset, the rare faults included; the full sweep,
and how much each of the suite's random-example tests catches on its own, is ``slow``.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from checkers.cli.check_safety import main as check_safety
from checkers.testing.properties import PropertyFailure
from checkers.traces.format import load_trace, replay
from tests.kit_mutants import MUTANTS

ROOT = Path(__file__).resolve().parents[1]
SUITE = ROOT / "examples" / "test_my_rules.py"
BY_NAME = {m.name: m for m in MUTANTS}

#: N = 3 losses of separation + fuel emergencies per mutant (0: check-safety --n 3 holds).
N3_VIOLATIONS = {
    "60-stands-on": 6828, "120-stands-on": 3701, "240-gives-way": 30, "300-gives-way": 117,
    "180-gives-way": 0, "180-stands-on": 1632, "120-head-on": 1852, "head-on-without-300": 561,
    "head-on-without-180": 561, "head-on-plus-0": 0, "head-on-rotated": 0, "head-on-alternate": 0,
    "head-on-by-heading": 117, "turn-left-60": 132, "turn-right-120": 60, "turn-left-120": 249,
    "turn-180": 115, "rechoice-empty": 703, "rechoice-reversed": 0, "rechoice-first-only": 0,
    "rechoice-left-first": 12, "rechoice-plus-straight": 0, "rechoice-left-only": 48,
    "fallback-straight-only": 0, "fallback-back-first": 0, "lookahead-2": 0,
}
#: N = 2 (1,050 configurations) the same way: a mutant flagged here fails the suite's
#: exhaustive check at N = 2, before N = 3 is reached.
N2_VIOLATIONS = {
    "60-stands-on": 234, "120-stands-on": 138, "180-stands-on": 60, "120-head-on": 69, "head-on-without-300": 21,
    "head-on-without-180": 21, "head-on-by-heading": 1, **{k: 0 for k in (
        "240-gives-way", "300-gives-way", "180-gives-way", "head-on-plus-0", "head-on-rotated", "head-on-alternate",
        "turn-left-60", "turn-right-120", "turn-left-120", "turn-180", "rechoice-empty", "rechoice-reversed",
        "rechoice-first-only", "rechoice-left-first", "rechoice-plus-straight", "rechoice-left-only",
        "fallback-straight-only", "fallback-back-first", "lookahead-2")},
}
FLAGGED = sorted(k for k, v in N3_VIOLATIONS.items() if v)
#: The default run: the rarest faults, one of each field kind, and two unflagged mutants.
SUBSET = ["rechoice-left-first", "240-gives-way", "rechoice-left-only", "turn-right-120", "head-on-by-heading",
          "head-on-without-300", "turn-180", "180-gives-way", "rechoice-reversed"]


def test_the_mutant_table_is_what_the_docstring_says():
    assert len(MUTANTS) == len(BY_NAME) == len(N3_VIOLATIONS) == len(N2_VIOLATIONS) == 26
    assert set(N3_VIOLATIONS) == set(BY_NAME) == set(N2_VIOLATIONS)
    # a fault two aircraft show is shown by three as well
    assert all(N3_VIOLATIONS[k] for k, v in N2_VIOLATIONS.items() if v)
    assert len(FLAGGED) == 16
    assert sum(0 < N3_VIOLATIONS[k] < 13_840 / 100 for k in FLAGGED) == 8
    assert set(SUBSET) <= set(BY_NAME)


def _rules_file(tmp_path: Path, name: str) -> Path:
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(BY_NAME[name].to_dict()))
    return path


def _check_safety_n3(tmp_path: Path, name: str, capsys) -> dict:
    code = check_safety(["--n", "3", "--rules", str(_rules_file(tmp_path, name)), "--json", "--no-progress"])
    doc = json.loads(capsys.readouterr().out)
    assert code == (1 if N3_VIOLATIONS[name] else 0)
    return doc


def load_suite(tmp_path: Path, name: str, monkeypatch):
    """examples/test_my_rules.py imported afresh with AAM_RULES = the mutant (its own module)."""
    monkeypatch.setenv("AAM_RULES", str(_rules_file(tmp_path, name)))
    monkeypatch.setenv("AAM_TRACE_DIR", str(tmp_path / "traces"))
    for var in ("AAM_LATTICE", "AAM_MAX_N", "AAM_EXHAUSTIVE_N", "AAM_EXAMPLES", "AAM_MAX_RATIO"):
        monkeypatch.delenv(var, raising=False)
    spec = importlib.util.spec_from_file_location(f"suite_{name.replace('-', '_')}", SUITE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.RULES.name == name
    return module


def suite_tests(module) -> list:
    tests = [getattr(module, k) for k in sorted(dir(module)) if k.startswith("test_")]
    assert len(tests) == 8
    return tests


@pytest.mark.parametrize("name", SUBSET)
def test_check_safety_n3_flags_exactly_the_measured_mutants(tmp_path, capsys, name):
    doc = _check_safety_n3(tmp_path, name, capsys)
    o = doc["outcomes"]
    assert o["loss_of_separation"] + o["fuel_emergency"] == N3_VIOLATIONS[name]


@pytest.mark.parametrize("name", [n for n in SUBSET if N3_VIOLATIONS[n]])
def test_a_flagged_mutant_fails_the_example_suite_with_a_replayable_shortest_trace(tmp_path, monkeypatch, name):
    suite = load_suite(tmp_path, name, monkeypatch)
    with pytest.raises(PropertyFailure) as err:
        suite.test_every_configuration_of_few_aircraft_is_safe()
    message = str(err.value)
    # reported at the fewest aircraft that show it, with that N's exact count
    n, count, total = (2, N2_VIOLATIONS[name], "1,050") if N2_VIOLATIONS[name] else (3, N3_VIOLATIONS[name], "13,840")
    assert f"{count:,} of {total} configurations of N={n}" in message, message
    trace = load_trace(err.value.trace_path)
    assert len(trace.document["aircraft"]) == n and replay(trace) == []
    assert trace.document["rules"]["name"] == name and trace.document["outcome"] != "safe"


@pytest.mark.parametrize("name", SUBSET)
def test_n2_counts_are_the_measured_ones(name):
    from models.lattice import hex_lattice
    from resolvers.implicit import ImplicitResolver

    from checkers.testing.exhaustive import violating_indices

    assert violating_indices(ImplicitResolver(rules=BY_NAME[name]), hex_lattice(2), 2).count == N2_VIOLATIONS[name]


def test_the_shortest_counterexample_has_the_fewest_aircraft_and_steps(tmp_path, monkeypatch):
    """turn-right-120: the fewest steps among its 60 at N = 3; head-on-by-heading: 1 configuration
    of N = 2 loses separation, so its failure is reported at N = 2, not N = 3."""
    from models.lattice import hex_lattice
    from resolvers.implicit import ImplicitResolver

    from checkers.testing.exhaustive import assert_exhaustively_safe, shortest_counterexample, violating_indices

    resolver = ImplicitResolver(rules=BY_NAME["turn-right-120"])
    lat = hex_lattice(2)
    report = violating_indices(resolver, lat, 3)
    assert report.count == 60 and report.engine == "summary"
    run = shortest_counterexample(resolver, lat, report)
    # Independently: no violating configuration loses separation earlier (every one simulated).
    from models.traffic import ConfigurationSpace

    from checkers.results import run_configuration

    space = ConfigurationSpace(lat, 3)
    times = sorted((run_configuration(lat, space.unrank(i), resolver, fuel=20).los.t, i)
                   for i in report.violations["loss_of_separation"])
    assert len(times) == 60 and (run.los.t, run.scenario.configuration.index) == times[0]
    with pytest.raises(PropertyFailure) as err:
        assert_exhaustively_safe(ImplicitResolver(rules=BY_NAME["head-on-by-heading"]), lat, trace_dir=tmp_path)
    assert "1 of 1,050 configurations of N=2" in str(err.value)
    assert len(load_trace(err.value.trace_path).document["aircraft"]) == 2


def test_the_suite_passes_an_unflagged_mutant_exhaustively(tmp_path, monkeypatch):
    suite = load_suite(tmp_path, "rechoice-reversed", monkeypatch)
    suite.test_every_configuration_of_few_aircraft_is_safe()  # N = 1, 2, 3 all safe (reversed fails at N = 4)


@pytest.mark.slow
def test_every_flagged_mutant_fails_the_whole_example_suite(tmp_path, monkeypatch, capsys):
    """The full sweep: check-safety --n 3 on all 26, and every test of the suite on the 16 flagged.

    Also records which tests catch each mutant, so the value of the exhaustive test (and of
    the conflict-biased strategy) over random examples shows: printed with ``-s``.
    """
    caught_by: dict[str, list[str]] = {}
    for name in BY_NAME:
        _check_safety_n3(tmp_path, name, capsys)
    for name in FLAGGED:
        (tmp_path / name).mkdir()
        suite = load_suite(tmp_path / name, name, monkeypatch)
        failed = []
        for test in suite_tests(suite):
            try:
                test()
            except (AssertionError, BaseExceptionGroup):
                failed.append(test.__name__)
        caught_by[name] = failed
        assert "test_every_configuration_of_few_aircraft_is_safe" in failed, name
    with capsys.disabled():
        for name, failed in caught_by.items():
            print(f"{name:24} ({N3_VIOLATIONS[name]:>5} at N=3) caught by {', '.join(failed)}", file=sys.stderr)
    assert len(caught_by) == 16
