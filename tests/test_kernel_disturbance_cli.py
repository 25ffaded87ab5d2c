"""check-safety --delays / --noncompliant on the kernel engine: auto's default, and the same
summary, records and witness traces as the branching explorer (--engine explicit)."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("numba")

from checkers.cli.check_safety import main  # noqa: E402

TIMING = {"elapsed_seconds", "compute_seconds_mean", "kernel", "explorer", "robust_search", "engine", "engine_choice",
          "traces", "traces_dir"}


def _run(capsys, *argv):
    code = main(["--json", "--no-progress", *argv])
    out = capsys.readouterr()
    return code, json.loads(out.out), out.err


def _core(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING}


def _same_as_explicit(capsys, *argv):
    code, s, err = _run(capsys, *argv)
    code_x, x, _ = _run(capsys, *argv, "--engine", "explicit")
    # (stderr may also say the kernel is being compiled, the first time after a change)
    assert s["engine"] == "kernel" and "check-safety: auto: chose kernel" in err.splitlines()
    assert x["engine"] == "explicit"
    assert code == code_x and _core(s) == _core(x)
    return code, s


def test_delays_run_on_the_kernel_by_default_with_the_explorers_figures(capsys):
    code, s = _same_as_explicit(capsys, "--n", "2", "--delays", "1")
    assert code == 1 and s["first_violation"] == 0
    assert s["robustness"] == {"configurations": 1050, "loss_of_separation": 525, "fuel_emergency": 0, "robust": 525}
    assert s["kernel"]["one_delay_schedules"] == 8733 and s["kernel"]["threads"] >= 1
    code, s = _same_as_explicit(capsys, "--n", "3", "--delays", "2", "--sample", "60", "--seed", "5",
                                "--resolver", "collaborative")
    assert code == 1 and s["robustness"]["configurations"] == 60


def test_noncompliance_on_the_kernel(capsys):
    code, s = _same_as_explicit(capsys, "--n", "2", "--noncompliant", "any")
    assert code == 1 and s["robustness"]["by_aircraft"] == [{"loss_of_separation": 187, "fuel_emergency": 0},
                                                            {"loss_of_separation": 246, "fuel_emergency": 0}]
    code, s = _same_as_explicit(capsys, "--n", "3", "--noncompliant", "2", "--sample", "80")
    assert s["robustness"]["by_aircraft"][:2] == [None, None]


def test_records_and_witness_traces_equal_the_explorers(tmp_path, capsys):
    out = {}
    for engine in ("kernel", "explicit"):
        results, traces = tmp_path / f"{engine}.jsonl", tmp_path / engine
        code, s, _ = _run(capsys, "--n", "3", "--delays", "1", "--sample", "50", "--seed", "7", "--engine", engine,
                          "--results", str(results), "--traces", str(traces), "--max-traces", "2")
        records = [json.loads(line) for line in results.read_text().splitlines()]
        for r in records:
            r.pop("seconds", None)
        files = {p.name: json.loads(p.read_text()) for p in sorted(traces.iterdir())}
        out[engine] = (code, _core(s), records, files)
    assert out["kernel"] == out["explicit"]
    code, _, records, files = out["kernel"]
    assert code == 1 and len(records) == 50 and any(r["witness"]["loss_of_separation"] for r in records)
    assert files and all(doc["disturbance"]["kind"] == "delay" for doc in files.values())


def test_a_store_with_records_is_refused_with_the_reason(capsys, tmp_path):
    # Robustness through the store keeps summaries (tests/test_store.py); records are refused.
    code = main(["--n", "2", "--delays", "1", "--engine", "kernel", "--store", str(tmp_path / "s.db"),
                 "--results", str(tmp_path / "r.jsonl")])
    err = capsys.readouterr().err
    assert code == 2 and "keep summaries" in err and "no --results, --oracle" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "s.db").exists() and not (tmp_path / "r.jsonl").exists()
