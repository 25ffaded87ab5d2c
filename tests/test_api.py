"""The Python API (:mod:`checkers.api`): the commands as functions, one path with the CLI.

Pins the issue's done-when checks: N = 3 holds with 13,840 safe configurations, N = 4
first violates at configuration 7961 with a trace that :func:`check_trace` replays,
options refused as the command refuses them (the toolkit's errors, never SystemExit),
``to_dict()`` equal to ``check-safety --json`` but for measured times, ``records()``
equal to the ``--results`` file line for line, and Ctrl-C during a kernel run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from models.errors import AAMError, ConfigurationError, OptionError, ResolverError, TraceError

import checkers
from checkers import SafetyReport, check_safety, check_trace, prove_safety, prove_step
from checkers.api import VARYING_KEYS, SafetyOptions
from checkers.cli.check_safety import main as check_safety_main

ROOT = Path(__file__).resolve().parent.parent
N3, N4 = 13_840, 122_415


def _cli_json(capsys, *argv) -> tuple[int, dict]:
    code = check_safety_main(["--json", "--no-progress", *argv])
    return code, json.loads(capsys.readouterr().out)


def _without_varying(value):
    """``value`` with every measured key (:data:`VARYING_KEYS`) dropped, at any depth."""
    if isinstance(value, dict):
        return {k: _without_varying(v) for k, v in value.items() if k not in VARYING_KEYS}
    if isinstance(value, list):
        return [_without_varying(v) for v in value]
    return value


@pytest.fixture(scope="module")
def n4() -> SafetyReport:
    return check_safety(n=4)


def test_the_package_exports_the_api():
    assert {"check_safety", "check_trace", "prove_step", "prove_safety", "SafetyReport"} <= set(checkers.__all__)
    assert all(callable(getattr(checkers, name)) for name in checkers.__all__ if name != "VERDICTS")
    with pytest.raises(AttributeError):
        checkers.no_such_thing  # noqa: B018


def test_n3_holds_with_every_configuration_safe():
    r = check_safety(n=3)
    assert r.verdict == "holds" and r.complete
    assert r.outcomes["safe"] == N3 == r.configurations
    assert r.outcomes["loss_of_separation"] == r.outcomes["fuel_emergency"] == 0 and r.first_violation is None
    assert r.engine == "summary" and r.engine_choice["auto"] is True
    assert r.traces() == []


def test_n4_first_violation_and_its_trace_replays(n4):
    assert (n4.verdict, n4.first_violation, n4.configurations) == ("violation", 7961, N4)
    assert n4.outcomes["loss_of_separation"] == 130 and n4.outcomes["safe"] == N4 - 130
    traces = n4.traces()
    assert 1 <= len(traces) <= 5 and traces[0]["index"] == 7961
    assert all(t["format"] == "aam-trace/1" for t in traces)
    for doc in traces:
        replayed = check_trace(doc)
        assert replayed.valid and replayed.verdict == "reproduces" and replayed.reason is None
        assert replayed.violation["kind"] == "loss_of_separation"
    assert [t["index"] for t in n4.traces(limit=2)] == [t["index"] for t in traces[:2]]
    assert n4.traces(kind="livelock") == []


def test_a_tampered_trace_does_not_replay_and_garbage_does_not_parse(n4, tmp_path):
    doc = n4.traces(limit=1)[0]
    doc["steps"][2]["positions"][0] = doc["steps"][1]["positions"][0]
    tampered = check_trace(doc)
    assert not tampered.valid and tampered.verdict == "does not replay" and "step t=2" in tampered.reason
    path = tmp_path / "t.json"
    path.write_text("{not json")
    with pytest.raises(TraceError):
        check_trace(path)


def test_to_dict_is_the_cli_json_summary(n4, capsys):
    code, cli = _cli_json(capsys, "--n", "4")
    assert code == 1
    api = n4.to_dict()
    assert list(api) == list(cli)  # the same keys, in the same order
    assert _without_varying(api) == _without_varying(cli)
    assert api["elapsed_seconds"] > 0 and "elapsed_seconds" in VARYING_KEYS


def test_records_equal_the_results_file(tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    assert check_safety_main(["--n", "2", "--results", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(lines) == 1_050
    recomputed = check_safety(n=2)  # no results file: records recomputed chunk by chunk
    assert list(recomputed.records()) == lines
    written = check_safety(n=2, results=tmp_path / "again.jsonl")  # read back from the file
    assert list(written.records()) == lines and (tmp_path / "again.jsonl").read_text() == out.read_text()
    sampled = check_safety(n=2, sample=40, seed=3)
    assert [r["index"] for r in sampled.records()] == sampled.space.sample_indices(40, 3)


def test_to_dataframe_has_one_row_per_configuration():
    pd = pytest.importorskip("pandas")
    frame = check_safety(n=2, sample=30, seed=1).to_dataframe()
    assert isinstance(frame, pd.DataFrame) and len(frame) == 30
    assert set(frame["outcome"]) <= {"safe", "loss_of_separation", "fuel_emergency"}


@pytest.mark.parametrize("options, error, words", [
    (dict(seed=3), OptionError, "seed is the seed of sample: give sample=K too"),
    (dict(resolver="warp"), ResolverError, "unknown resolver 'warp'"),
    (dict(engine="warp"), OptionError, "unknown engine 'warp'"),
    (dict(depth=3), OptionError, "depth is an option of engine smt"),
    (dict(engine="summary", results="{tmp}/r.jsonl"), OptionError, "engine summary: summary only: no "
                                                                     "per-configuration records (records)"),
    (dict(max_traces=2), OptionError, "max_traces limits traces"),
    (dict(fuel=0), OptionError, "fuel must be a whole number of at least 1"),
    (dict(sample=10**9), ConfigurationError, "sample size must be in 1..13840"),
    (dict(solver="highs"), OptionError, "solver is for the strategic resolver and oracle only"),
    (dict(warp=1), OptionError, "check_safety() takes no option 'warp'"),
    (dict(all_priorities=True, results="{tmp}/r.jsonl"), OptionError, "all_priorities runs the explicit-state"),
])
def test_options_are_refused_as_the_command_refuses_them(tmp_path, options, error, words):
    options = {k: v.format(tmp=tmp_path) if isinstance(v, str) else v for k, v in options.items()}
    with pytest.raises(error) as caught:
        check_safety(n=3, **options)
    assert words in str(caught.value) and isinstance(caught.value, AAMError)
    assert "--" not in str(caught.value)  # the API's spelling, not the command's flags
    assert list(tmp_path.iterdir()) == []  # refused before any file was created


def test_the_command_spells_the_same_refusals_as_flags(capsys):
    assert check_safety_main(["--n", "3", "--seed", "3"]) == 2
    assert capsys.readouterr().err == "check-safety: error: --seed is the seed of --sample: give --sample K too\n"


def test_an_input_error_is_exactly_one_stderr_line_even_after_auto_chose(tmp_path, capfd, monkeypatch):
    # The store is created by the run: a scheduler that cannot be reached fails after auto
    # chose an engine; the choice is reported with the result, so the error stands alone.
    # In-process (issue 32: three interpreters cost ~20 s); capfd reads file descriptors 1
    # and 2, so a library that writes to them directly (Dask's logging) is seen as well.
    cases = [
        ["--n", "3", "--seed", "1"],
        ["--n", "3", "--resolver", "warp"],
        ["--n", "2", "--scheduler", "tcp://127.0.0.1:9", "--store", str(tmp_path / "s.sqlite")],
    ]
    import checkers.campaigns.executors as executors

    monkeypatch.setattr(executors, "CONNECT_SECONDS", 1)  # nobody listens on port 9: not 10 s of retries
    seen = 0
    for argv in cases:
        code = check_safety_main(["--no-progress", *argv])
        err = capfd.readouterr().err
        lines = err.splitlines()
        assert code == 2 and len(lines) == 1 and lines[0].startswith("check-safety: error:"), err
        assert "auto: chose" not in err
        seen += 1
    assert seen == 3


def test_rules_take_a_path_or_a_rules_object(tmp_path):
    from resolvers.rules import load_rules

    path = tmp_path / "stand-on.toml"
    path.write_text('[angles]\n60 = "stand_on"\n120 = "stand_on"\n180 = "stand_on"\n')
    by_path = check_safety(n=2, rules=path)
    by_object = check_safety(n=2, rules=load_rules(str(path)))
    assert by_path.verdict == by_object.verdict == "violation"
    assert by_path.outcomes == by_object.outcomes and by_path.first_violation == by_object.first_violation
    with pytest.raises(OptionError, match="rules must be a rules file or a RightOfWay"):
        check_safety(n=2, rules=42)


def test_verdict_engines_and_all_priorities_through_the_api():
    smt = check_safety(n=2, engine="smt", depth=2)
    assert (smt.verdict, smt.engine, smt.outcomes, smt.configurations) == ("holds", "smt", {}, 1_050)
    assert smt.engine_report.depth == 2 and smt.to_dict()["events_within_depth"]["loss_of_separation"] == 0
    orders = check_safety(n=2, all_priorities=True)
    assert orders.engine == "explicit" and orders.configurations == 1_050
    assert orders.verdict == ("violation" if orders.to_dict()["failing_configurations"] else "holds")
    assert orders.to_dict()["all_priorities"] is True


def test_options_dataclass_matches_the_commands_long_options():
    from dataclasses import fields

    from checkers.cli.check_safety import build_parser

    flags = {a.dest for a in build_parser()._actions} - {"help", "version", "json"}
    assert {f.name for f in fields(SafetyOptions)} == flags


def test_prove_step_and_prove_safety_return_reports():
    step = prove_step(2, timeout=60)
    assert step.status == "proved" and step.proved and step.to_dict()["n"] == 2
    proof = prove_safety(2, timeout=60)
    assert proof.status == "proved" and proof.to_dict()["status"] == "proved"
    with pytest.raises(OptionError, match="history needs a finite lattice"):
        prove_step(2, unbounded=True, history=1)


@pytest.mark.skipif(not hasattr(os, "killpg"), reason="process groups")
def test_ctrl_c_during_a_kernel_run_exits_130_with_the_records_counted(tmp_path):
    pytest.importorskip("numba")
    out = tmp_path / "n6.jsonl"
    p = subprocess.Popen([sys.executable, "-m", "checkers.cli.check_safety", "--n", "6", "--results", str(out),
                          "--progress"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         start_new_session=True)
    started = time.monotonic()
    seen = b""
    try:
        while b"kernel" not in seen:  # the kernel's progress bar: the run is under way
            chunk = os.read(p.stderr.fileno(), 256)
            assert chunk and time.monotonic() - started < 120, seen
            seen += chunk
        time.sleep(0.3)
        os.killpg(p.pid, signal.SIGINT)
        signalled = time.monotonic()
        stdout, stderr = p.communicate(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, (stdout, stderr)
    assert time.monotonic() - signalled < 20  # not a speed target: ~90 s before the fix
    text = stdout.decode()
    assert text.startswith("check-safety: implicit resolver on hex:2 (19 vertices), N=6")
    checked = int(text.split("configurations", 1)[1].split()[0].replace(",", ""))
    assert 0 < checked < 3_468_844
    records = out.read_text().splitlines()
    assert len(records) == checked  # the records written are those the partial summary counts
    assert json.loads(records[-1])["index"] == checked - 1
    assert f"interrupted after {checked:,} of 3,468,844 configurations" in stderr.decode()


def test_the_notebook_example_checks_explains_and_plots(tmp_path):
    script = ROOT / "examples" / "notebook_n3_n4.py"
    assert script.read_text().count("# %%") >= 4  # notebook cells
    env = {**os.environ, "MPLBACKEND": "Agg"}  # PYTHONPATH: conftest puts this checkout first
    p = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    out = p.stdout
    assert "N = 3: holds, 13,840 configurations, 0 losses of separation" in out
    assert "N = 4: violation, 122,415 configurations, 130 losses of separation" in out
    assert "first violation: configuration 7961; the trace reproduces" in out
    assert "t = 4: LOSS OF SEPARATION: aircraft 1 and 3 swap along" in out  # the explanation, to the violation
    figure = tmp_path / "outcomes_n3_n4.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 10_000


def test_check_safety_signature_lists_every_option_keyword_only():
    import inspect
    from dataclasses import fields

    params = inspect.signature(check_safety).parameters
    assert list(params)[0] == "n" and params["n"].default == 3
    assert [p.name for p in params.values() if p.kind is inspect.Parameter.KEYWORD_ONLY] == \
        [f.name for f in fields(SafetyOptions) if f.name != "n"]
    assert params["lattice"].default == "hex:2" and params["fuel"].default == 20


def test_to_dataframe_without_pandas_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    report = check_safety(n=2, sample=5, seed=0)
    with pytest.raises(ImportError, match=r"pip install 'aam-verify\[notebook\]'"):
        report.to_dataframe()
