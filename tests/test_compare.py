"""compare-resolvers: the claims logic on known numbers, and a small report end to end."""

from __future__ import annotations

import json
import re

import pytest

from checkers.cli.check_safety import main as check_safety
from checkers.cli.compare_resolvers import main as compare
from checkers.report.claims import RunSummary, evaluate_claims, load_summary, render_report
from checkers.campaigns.store import ResultStore
from checkers.traces.format import load_trace, replay


def summary(resolver: str, n: int, *, ineff: float, fe: float = 0.0, los: float = 0.0, secs: float = 1e-4) -> RunSummary:
    total = 1000
    outcomes = {"safe": total - int(fe * total) - int(los * total), "loss_of_separation": int(los * total),
                "fuel_emergency": int(fe * total), "livelock": int(fe * total), "late": 0}
    metrics = {"configurations": total, "outcomes": outcomes, "p_loss_of_separation": los, "p_fuel_emergency": fe,
               "inefficiency": ineff, "compute_seconds_mean": secs}
    return RunSummary(resolver, resolver, n, "simulate", "exhaustive", total, metrics, {})


def verdicts(runs, plain_mip=None) -> dict[str, bool | None]:
    return {c.text.split(" (")[0]: c.holds for c in evaluate_claims(runs, [3, 4], plain_mip)}


def test_the_papers_own_numbers_make_every_claim_hold():
    runs = []
    for n in (3, 4):
        runs += [
            summary("implicit", n, ineff=1.20, fe=0.010, los=0.0 if n == 3 else 0.002, secs=2e-3),
            summary("collaborative", n, ineff=1.10, secs=0.8e-3),
            summary("strategic", n, ineff=1.05, secs=0.5),
        ]
    v = verdicts(runs, {"3": {"k": 5, "seconds_mean": 1.0}, "4": {"k": 5, "seconds_mean": 1.0}})
    assert all(v.values()), v
    assert len(v) == 10


def test_our_model_breaks_the_fuel_emergency_and_speed_claims():
    # The measured shape: implicit has no fuel emergency, collaborative is slower.
    runs = []
    for n in (3, 4):
        runs += [
            summary("implicit", n, ineff=1.08 if n == 3 else 1.11, los=0.0 if n == 3 else 0.001, secs=1e-4),
            summary("collaborative", n, ineff=1.05, secs=2e-4),
            summary("strategic", n, ineff=1.03, secs=5e-4),
        ]
    v = verdicts(runs)
    assert v["Strategic resolution is the most efficient"] and v["Implicit resolution is the least efficient"]
    assert v["Only implicit resolution has fuel emergencies"] is False
    assert v["The implicit fuel-emergency probability changes little between 3 and 4 aircraft"] is False
    assert v["Only implicit resolution loses separation"] and v["Implicit loses separation only with 4 aircraft, never with 3"]
    assert v["Collaborative computes faster than implicit — less than half the time"] is False
    assert v["Strategic is far slower"] is False


def test_missing_runs_are_not_judged():
    [claim] = evaluate_claims([summary("implicit", 3, ineff=1.1)], [3, 4])
    assert claim.holds is None


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    store = out / "store.sqlite"
    args = ["--n", "2", "--slow-sample", "30", "--mip-sample", "1", "--large-n", "--workers", "1",
            "--no-progress", "--store", str(store), "-o", str(out)]
    assert compare(args) == 0  # nothing in the main runs loses separation with 2 aircraft
    return out, args, store


def test_report_files_links_and_figures(report):
    out, _, _ = report
    index = (out / "index.md").read_text()
    for fig in ("fig4_inefficiency", "fig5_fuel_emergency", "fig6_loss_of_separation", "fig7_compute_seconds", "equity_n2"):
        assert (out / f"{fig}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    links = re.findall(r"\]\(([^)]+)\)", index)
    assert links and all((out / link).is_file() for link in links)
    assert "| Only implicit resolution has fuel emergencies (Fig. 5) | **does not hold** |" in index


def test_report_numbers_are_the_check_safety_numbers(report, capsys):
    out, _, _ = report
    runs = {(r["label"], r["n"]): r for r in json.loads((out / "summary.json").read_text())["runs"]}
    capsys.readouterr()
    assert check_safety(["--n", "2", "--json", "--workers", "1", "--no-progress"]) == 0
    direct = json.loads(capsys.readouterr().out)
    implicit = runs["implicit", 2]["metrics"]
    assert implicit["outcomes"] == direct["outcomes"] and implicit["inefficiency"] == direct["inefficiency"]
    assert runs["strategic", 2]["configurations"] == 30 and runs["implicit", 2]["configurations"] == 1050
    assert runs["strategic", 2]["oracle"]["gap_mean"] == 0 and runs["strategic", 2]["oracle"]["errors"] == []


def test_variant_counterexample_trace_replays(report):
    out, _, _ = report
    runs = {r["label"]: r for r in json.loads((out / "summary.json").read_text())["runs"]}
    heading = runs["implicit head-on by last heading"]
    assert heading["metrics"]["outcomes"]["loss_of_separation"] == 1  # one of 1,050 pairs on hex:2
    trace = heading["traces"]["loss_of_separation"]
    assert replay(load_trace(out / trace["json"])) == []
    assert (out / trace["png"]).is_file()


def test_rerun_with_the_store_recomputes_nothing(report):
    out, args, store = report
    assert compare(args) == 0
    with ResultStore(store) as s:
        computed = s._db.execute(
            "SELECT campaign, computed FROM sessions ORDER BY id").fetchall()
    half = len(computed) // 2
    assert half >= 7 and all(c == 0 for _, c in computed[half:])
    assert [k for k, _ in computed[:half]] == [k for k, _ in computed[half:]]


def test_the_report_renders_again_from_its_summary(report, tmp_path):
    out, _, _ = report
    runs, claims, context = load_summary(out / "summary.json")
    assert [c.holds for c in claims] == [c.holds for c in evaluate_claims(runs, context["n"], context["plain_mip"])]
    again = render_report(tmp_path, runs, ns=context["n"], context=context)
    assert again.read_text() == (out / "index.md").read_text()
