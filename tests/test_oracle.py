"""The optimality oracle: per-record fields, summary gaps, ordering on a pool, and the
inconsistency check (a run beating the proven optimum is a bug, exit 3)."""

from __future__ import annotations

import json

import pytest

from models.lattice import hex_lattice
from models.traffic import ConfigurationSpace
from resolvers.collaborative import CollaborativeResolver
from resolvers.strategic import Optimum

import checkers.campaigns.oracle as oracle_module
from checkers.campaigns.oracle import OracleRecord, OracleTally, gap_fields, oracle_stream
from checkers.cli.check_safety import main
from checkers.cli.common import EXIT_INCONCLUSIVE
from checkers.results import run_configuration

HEX2 = hex_lattice(2)


def run_cli(capsys, *argv):
    code = main(["--json", "--no-progress", *argv])
    return code, json.loads(capsys.readouterr().out)


def test_records_and_summary_for_collaborative(tmp_path, capsys):
    results = tmp_path / "r.jsonl"
    code, s = run_cli(capsys, "--n", "3", "--resolver", "collaborative", "--oracle", "--sample", "300",
                      "--seed", "4", "--results", str(results), "--workers", "1")
    assert code == 0
    o = s["oracle"]
    assert o["configurations"] == 300 and o["statuses"] == {"optimal": 300, "infeasible": 0, "unknown": 0}
    assert sum(o["methods"].values()) == 300 and o["mip_solves"] == o["methods"].get("mip", 0)
    assert o["errors"] == [] and o["compared"] == 300
    records = [json.loads(line) for line in results.read_text().splitlines()]
    assert len(records) == 300
    for r in records:
        assert r["optimal_status"] == "optimal"
        assert r["flown_sum"] == sum(r["flown"])
        assert r["gap"] == r["flown_sum"] - r["optimal_sum"] >= 0
        assert r["ratio"] == pytest.approx(r["flown_sum"] / r["optimal_sum"])
    gaps = [r["gap"] for r in records]
    assert o["gap_mean"] == pytest.approx(sum(gaps) / 300) and o["gap_max"] == max(gaps)
    assert o["at_optimum"] == gaps.count(0)
    assert o["optimal_sum_total"] == sum(r["optimal_sum"] for r in records)


def test_strategic_resolver_is_at_the_optimum(capsys):
    code, s = run_cli(capsys, "--n", "4", "--resolver", "strategic", "--oracle", "--sample", "150", "--workers", "1")
    assert code == 0
    o = s["oracle"]
    assert o["compared"] == 150 and o["at_optimum"] == 150 and o["gap_max"] == 0


def test_pool_gives_the_same_records_in_order():
    space = ConfigurationSpace(HEX2, 3)
    indices = space.sample_indices(200, 9)
    strip = lambda r: (r.index, r.optimal_sum, r.optimal_status, r.method)  # noqa: E731 - times differ
    alone = [strip(r) for r in oracle_stream(space, indices, fuel=20, workers=1)]
    pooled = [strip(r) for r in oracle_stream(space, indices, fuel=20, workers=2, chunk_size=16)]
    assert pooled == alone and [r[0] for r in alone] == indices


def test_a_run_beating_the_optimum_is_an_error():
    conf = ConfigurationSpace(HEX2, 2).unrank(0)
    result = run_configuration(HEX2, conf, CollaborativeResolver(), fuel=20)
    flown = sum(result.flown)
    tally = OracleTally()
    honest = OracleRecord(0, flown, "optimal", "shortest-paths", flown, 0.0, 0.0)
    tally.add(result, honest)
    assert tally.errors == [] and tally.at_optimum == 1
    tally.add(result, OracleRecord(0, flown + 1, "optimal", "mip", flown + 1, 0.0, 0.0))
    tally.add(result, OracleRecord(0, None, "infeasible", "mip", None, 0.0, 0.0))
    assert len(tally.errors) == 2 and "beats the proven optimum" in tally.errors[0]
    assert gap_fields(result, honest) == {
        "optimal_sum": flown, "optimal_status": "optimal", "optimal_method": "shortest-paths",
        "flown_sum": flown, "gap": 0, "ratio": 1.0,
    }
    # An unproven incumbent gives no gap and no error.
    tally.add(result, OracleRecord(0, None, "unknown", "mip", flown + 3, 0.0, 0.0))
    assert len(tally.errors) == 2 and tally.compared == 1


def test_cli_exits_3_on_an_inconsistent_oracle(monkeypatch, capsys):
    real = oracle_module.strategic_optimum

    def inflated(*args, **kwargs):  # a deliberately wrong oracle: optimum + 1
        opt = real(*args, **kwargs)
        return Optimum(opt.status, opt.total + 1, opt.plan, opt.method, opt.lower_bound)

    monkeypatch.setattr(oracle_module, "strategic_optimum", inflated)
    code = main(["--no-progress", "--n", "2", "--resolver", "strategic", "--oracle", "--sample", "5", "--workers", "1"])
    err = capsys.readouterr().err
    assert code == EXIT_INCONCLUSIVE == 3
    assert err.count("oracle inconsistency") == 5 and "beats the proven optimum" in err
