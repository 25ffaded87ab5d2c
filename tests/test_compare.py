"""compare-resolvers: the claims logic on known numbers, and a small report end to end."""

from __future__ import annotations

import json
import re
from types import SimpleNamespace

import pytest

from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE, LossOfSeparation
from models.lattice import parse_lattice
from models.traffic import Configuration, ConfigurationSpace
from resolvers.registry import make_resolver
from resolvers.strategic import StrategicResolver

from checkers.campaigns.store import ResultStore
from checkers.cli.check_safety import main as check_safety
from checkers.cli.compare_resolvers import main as compare
from checkers.report.claims import VERDICTS, RunSummary, evaluate_claims, load_summary, render_report
from checkers.report.fuel import FuelCurve, fuel_loads, outcome_at_fuel, strategic_fuel_curve
from checkers.results import run_configuration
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
    assert claim.holds is None and claim.verdict == "not tested"


TWO_N_CLAIMS = ("The implicit fuel-emergency probability changes little", "Implicit loses separation only with")


@pytest.mark.parametrize("ns", [[3], [3, 3], [4]])
def test_one_number_of_aircraft_leaves_the_two_n_claims_not_tested(ns):
    # Numbers that would make every claim hold with two N (as in the test above).
    runs = [summary("implicit", 3, ineff=1.20, fe=0.010, los=0.002, secs=2e-3),
            summary("collaborative", 3, ineff=1.10, secs=0.8e-3), summary("strategic", 3, ineff=1.05, secs=0.5)]
    runs = [RunSummary(**{**r.__dict__, "n": ns[0]}) for r in runs]
    claims = evaluate_claims(runs, ns, {str(ns[0]): {"k": 5, "seconds_mean": 1.0}})
    two_n = [c for c in claims if c.text.startswith(TWO_N_CLAIMS)]
    assert len(two_n) == 2 and all(c.holds is None and "needs two numbers of aircraft" in c.evidence for c in two_n)
    assert "between 3 and 3" not in " ".join(c.text for c in claims)
    assert all(c.holds is True for c in claims if c not in two_n)  # the rest is judged, and holds
    assert {c.verdict for c in claims} == {VERDICTS[True], VERDICTS[None]}


def test_nobody_losing_separation_below_the_papers_n_is_not_tested_but_at_it_does_not_hold():
    def runs(n):
        return [summary("implicit", n, ineff=1.2), summary("collaborative", n, ineff=1.1),
                summary("strategic", n, ineff=1.05)]

    def only_implicit(ns, rs):
        return next(c for c in evaluate_claims(rs, ns) if c.text.startswith("Only implicit resolution loses"))

    assert only_implicit([3], runs(3)).holds is None
    assert only_implicit([3, 4], runs(3) + runs(4)).holds is False
    lossy = runs(3) + [summary("implicit", 4, ineff=1.2, los=0.001)] + runs(4)[1:]
    assert only_implicit([3, 4], lossy).holds is True


def test_plain_mip_claim_is_not_tested_without_its_timings():
    runs = [summary(r, n, ineff=1.1) for n in (3, 4) for r in ("implicit", "collaborative", "strategic")]
    [mip] = [c for c in evaluate_claims(runs, [3, 4]) if "plain MIP" in c.text]
    assert mip.holds is None


# -- fuel curve ---------------------------------------------------------------------------
HEX2 = parse_lattice("hex:2")


def test_outcome_at_fuel_by_hand():
    conf = ConfigurationSpace(HEX2, 2).unrank(0)
    safe = lambda flown: summary_result(conf, SAFE, flown)  # noqa: E731
    assert [outcome_at_fuel(safe((4, 6)), f) for f in (4, 5, 6, 20)] == [FUEL_EMERGENCY, FUEL_EMERGENCY, SAFE, SAFE]
    los = summary_result(conf, LOSS_OF_SEPARATION, (3, 3), LossOfSeparation(3, (0, 1), "vertex", 0))
    assert [outcome_at_fuel(los, f) for f in (2, 3, 4)] == [FUEL_EMERGENCY, LOSS_OF_SEPARATION, LOSS_OF_SEPARATION]
    assert outcome_at_fuel(summary_result(conf, FUEL_EMERGENCY, (20, 20)), 4) == FUEL_EMERGENCY


def summary_result(conf, outcome, flown, los=None):
    from checkers.results import ConfigResult

    return ConfigResult(conf, outcome, "late" if outcome == FUEL_EMERGENCY else None, flown, los, 0.0)


@pytest.mark.parametrize("resolver", ["implicit", "collaborative", "collaborative-greedy"])
def test_curve_read_off_one_run_is_the_run_at_each_fuel(resolver):
    """Derived a second way: every configuration simulated again at every fuel load."""
    space = ConfigurationSpace(HEX2, 3)
    fuels = fuel_loads(space, fuel=20)
    assert fuels == tuple(range(4, 21))  # hex:2: every plan of length >= 4 is 4 long
    res = make_resolver(resolver)
    curve, direct = FuelCurve(fuels), [0] * len(fuels)
    for conf in space.sample(300, 5):
        curve.add(run_configuration(HEX2, conf, res, fuel=20))
        for k, f in enumerate(fuels[:4]):  # above 7 nobody is late (checked below)
            direct[k] += run_configuration(HEX2, conf, res, fuel=f).outcome == FUEL_EMERGENCY
    assert curve.configurations == 300
    assert curve.emergencies[:4] == direct[:4]
    assert curve.emergencies[0] > curve.emergencies[1] > 0  # the check saw fuel emergencies
    assert curve.emergencies[4:] == [0] * (len(fuels) - 4)


def test_strategic_curve_is_the_resolver_run_at_each_fuel():
    space = ConfigurationSpace(HEX2, 3)
    indices = space.sample_indices(25, 3)
    fuels = (4, 5, 6)
    doc = strategic_fuel_curve(space, indices, fuels=fuels, set_text="sample")
    direct = [sum(run_configuration(HEX2, space.unrank(i), StrategicResolver(fuel=f), fuel=f).outcome == FUEL_EMERGENCY
                  for i in indices) for f in fuels]
    assert doc["fuel_emergency"] == direct and doc["configurations"] == 25
    assert direct[0] > 0  # some need a detour, so fuel 4 is short


def test_head_on_pair_runs_out_of_fuel_only_at_the_plan_length():
    # Along the row r = 0 both shortest paths meet: one aircraft must detour one edge.
    conf = Configuration.from_coords(HEX2, [((-2, 0), (2, 0)), ((2, 0), (-2, 0))])
    space = ConfigurationSpace(HEX2, 2)
    index = next(i for i in range(len(space)) if space.unrank(i).plans == conf.plans)
    doc = strategic_fuel_curve(space, [index], fuels=(4, 5, 6), set_text="one")
    assert doc["fuel_emergency"] == [1, 0, 0]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    store = out / "store.sqlite"
    args = ["--n", "2", "--slow-sample", "30", "--mip-sample", "1", "--fuel-sample", "40", "--workers", "1",
            "--no-progress", "--store", str(store), "-o", str(out)]
    # Nothing in the main runs loses separation with 2 aircraft and the oracle decides
    # every sampled configuration: exit 0, although one N leaves claims not tested.
    assert compare(args) == 0
    return out, args, store


def test_report_files_links_and_figures(report):
    out, _, _ = report
    index = (out / "index.md").read_text()
    figures = ("fig4_inefficiency", "fig5_fuel_emergency", "fig5_fuel_curve", "fig6_loss_of_separation",
               "fig7_compute_seconds", "equity_n2")
    for fig in figures:
        assert (out / f"{fig}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    links = re.findall(r"\]\(([^)]+)\)", index)
    assert len(links) >= len(figures) and all((out / link).is_file() for link in links)
    assert "| Only implicit resolution has fuel emergencies (Fig. 5) | **does not hold** |" in index
    verdicts = dict(re.findall(r"^\| ([^|]+?) \| (\*\*holds\*\*|\*\*does not hold\*\*|not tested) \|", index, re.M))
    assert len(verdicts) == 11
    two_n = {text: v for text, v in verdicts.items() if text.startswith(TWO_N_CLAIMS)}
    assert len(two_n) == 2 and set(two_n.values()) == {"not tested"}


def test_report_fuel_curves(report):
    out, _, _ = report
    runs = {r["label"]: r for r in json.loads((out / "summary.json").read_text())["runs"] if r["group"] == "main"}
    assert set(runs) == {"implicit", "collaborative", "strategic"}
    for label, run in runs.items():
        curve = run["fuel_curve"]
        assert curve["fuels"] == list(range(4, 21))
        assert curve["fuel_emergency"] == sorted(curve["fuel_emergency"], reverse=True)  # less fuel, more emergencies
        assert curve["fuel_emergency"][0] > 0
    # Implicit and collaborative: the curve is read off the fuel-20 run itself, so at fuel
    # 20 it is that run's P(fuel emergency), over the same 1,050 configurations.
    for label in ("implicit", "collaborative"):
        curve, metrics = runs[label]["fuel_curve"], runs[label]["metrics"]
        assert curve["configurations"] == runs[label]["configurations"] == 1050
        assert curve["fuel_emergency"][-1] == metrics["outcomes"]["fuel_emergency"]
        assert curve["p_fuel_emergency"][-1] == metrics["p_fuel_emergency"]
    # Strategic plans within its fuel, so its curve is its own sample of 40 (--fuel-sample),
    # not the 30 of its run (--slow-sample): at fuel 20 it is the resolver flown again on
    # those 40 configurations.
    curve = runs["strategic"]["fuel_curve"]
    assert curve["configurations"] == 40 and runs["strategic"]["configurations"] == 30
    space = ConfigurationSpace(HEX2, 2)
    flown = [run_configuration(HEX2, space.unrank(i), StrategicResolver(fuel=20), fuel=20).outcome
             for i in space.sample_indices(40, 0)]
    assert curve["fuel_emergency"][-1] == flown.count(FUEL_EMERGENCY)
    assert curve["p_fuel_emergency"][-1] == pytest.approx(flown.count(FUEL_EMERGENCY) / 40)


def test_summary_lines_and_exit_status_say_what_was_tested(tmp_path, capsys):
    base = ["--n", "2", "--slow-sample", "5", "--no-oracle", "--mip-sample", "0", "--no-variants", "--no-fuel-curve",
            "--workers", "1", "--no-progress"]
    # Fuel 4 is every plan's length: a detour is a fuel emergency, so exit 1 whatever was tested.
    assert compare([*base, "--fuel", "4", "-o", str(tmp_path / "short")]) == 1
    out = capsys.readouterr().out
    assert "exit 1: lost separation or ran out of fuel at fuel 4: N=2 implicit, N=2 collaborative" in out
    assert compare([*base, "-o", str(tmp_path / "one")]) == 0
    out = capsys.readouterr().out
    # Not tested: the two two-N claims, "only implicit loses separation" (nobody does with
    # 2 aircraft; the paper's losses are at 4) and the plain MIP (--mip-sample 0):
    # reported, one line each, and no exit status of their own.
    assert re.search(r"claims: \d+ hold, \d+ do not hold, 4 not tested \(of 10\)", out), out
    assert out.count("not tested  ") == 4 and "exit " not in out


def _run(label, n, *, los=0, fe=0, errors=(), group="main"):
    metrics = {"outcomes": {LOSS_OF_SEPARATION: los, "fuel_emergency": fe}}
    return SimpleNamespace(label=label, n=n, group=group, metrics=metrics,
                           oracle=None if errors is None else {"errors": list(errors)})


def test_exit_status_is_0_unless_a_resolver_fails_or_a_solver_could_not_decide():
    from checkers.cli.compare_resolvers import exit_status

    clean = [_run("implicit", 3), _run("strategic", 3, errors=[])]
    assert exit_status(clean, undecided={3: 0}, fuel=20) == (0, [])
    assert exit_status(clean, undecided={}, fuel=20) == (0, [])  # --no-oracle
    # a MIP the oracle stopped on its time limit: 3, with the count
    code, lines = exit_status(clean, undecided={3: 2, 4: 0}, fuel=20)
    assert (code, lines) == (3, ["  exit 3: the MIP oracle did not decide 2 configuration(s) of N=3 "
                                 "(time limit): their optimality gaps are unknown"])
    # a run beating a proven optimum: 3, naming the run
    code, lines = exit_status([_run("strategic", 3, errors=["configuration 5: beats 12"])], undecided={3: 0}, fuel=20)
    assert code == 3 and lines == ["  exit 3: N=3 strategic contradicts the oracle: configuration 5: beats 12"]
    # a violation wins: it is a finding of the simulation, whatever the oracle did
    code, lines = exit_status([*clean, _run("collaborative", 4, fe=1)], undecided={3: 2}, fuel=20)
    assert code == 1 and lines == ["  exit 1: lost separation or ran out of fuel at fuel 20: N=4 collaborative"]
    # a variant's loss is a finding of the report, not the command's
    assert exit_status([*clean, _run("implicit variant", 3, los=1, group="variant")], undecided={}, fuel=20) == (0, [])


def test_help_documents_the_exit_status_and_the_costs(capsys):
    assert compare(["--help"]) == 0
    text = capsys.readouterr().out
    for needle in ("exit status:", "  3  report written; no main resolver lost separation or ran out of fuel, but a solver",
                   "could not decide", 'reported as "not tested"', "--slow-sample all", "--large-n 5 6", "--fuel-sample all",
                   "--no-fuel-curve"):
        assert needle in text, needle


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
    before = json.loads((out / "summary.json").read_text())["runs"]
    assert compare(args) == 0
    after = json.loads((out / "summary.json").read_text())["runs"]
    # Results read back from the store give the same outcomes and fuel curves.
    assert [(r["label"], r["metrics"]["outcomes"], r["fuel_curve"]) for r in after] == \
        [(r["label"], r["metrics"]["outcomes"], r["fuel_curve"]) for r in before]
    with ResultStore(store) as s:
        computed = s._db.execute(
            "SELECT campaign, computed FROM sessions ORDER BY id").fetchall()
    half = len(computed) // 2
    assert half >= 7 and all(c == 0 for _, c in computed[half:])
    assert [k for k, _ in computed[:half]] == [k for k, _ in computed[half:]]


def test_the_report_renders_again_from_its_summary(report, tmp_path):
    out, _, _ = report
    doc = json.loads((out / "summary.json").read_text())
    runs, claims, context = load_summary(out / "summary.json")
    # The summary holds what the report says, checked against the summary's own numbers
    # rather than against a second rendering: one claims row per claim with its verdict,
    # one outcomes row per main run with its counts.
    index = (out / "index.md").read_text()
    assert len(doc["claims"]) == 11 and [c.text for c in claims] == [c["text"] for c in doc["claims"]]
    for c in doc["claims"]:
        verdict = "not tested" if c["holds"] is None else f"**{VERDICTS[c['holds']]}**"
        assert f"| {c['text']} | {verdict} | {c['evidence']} |" in index, c["text"]
    main_runs = [r for r in doc["runs"] if r["group"] == "main"]
    assert [r["label"] for r in main_runs] == ["implicit", "collaborative", "strategic"]
    for r in main_runs:
        o = r["metrics"]["outcomes"]
        assert (f"| {r['label']} | {r['n']} | {r['set']} | {r['configurations']:,} | {o['safe']:,} | "
                f"{o['loss_of_separation']:,} | {o['fuel_emergency']:,} ({o['livelock']:,} / {o['late']:,}) |") in index
    # The claims judged again from the loaded runs agree with those written, and a second
    # rendering from the summary alone is the same report, figures byte for byte (so
    # summary.json is the whole of the report's input).
    assert [c.holds for c in evaluate_claims(runs, context["n"], context["plain_mip"])] == [c["holds"] for c in doc["claims"]]
    again = render_report(tmp_path, runs, ns=context["n"], context=context)
    assert again.read_text() == index
    figures = sorted(p.name for p in out.glob("*.png"))
    assert len(figures) == 6 and sorted(p.name for p in tmp_path.glob("*.png")) == figures
    assert all((tmp_path / f).read_bytes() == (out / f).read_bytes() for f in figures)


def test_robustness_row_reproduces_the_spec_figures_for_implicit():
    from checkers.report.compare import robustness_row

    row = robustness_row(parse_lattice("hex:2"), "implicit", 2, fuel=20, min_len=4, sample=None, seed=0)
    # SPEC §10: 525 of 1,050 have a one-delay LoS witness, none a fuel-emergency one; 432 end
    # in a LoS with some aircraft non-compliant.
    assert (row.configurations, row.delay_loss, row.delay_fuel, row.delay_not_robust) == (1050, 525, 0, 525)
    assert (row.noncompliant_loss, row.noncompliant_fuel, row.noncompliant_not_robust) == (432, 0, 432)
    assert row.as_dict()["p_not_robust_delay"] == 0.5


def test_compare_resolvers_robustness_table(tmp_path, capsys):
    out = tmp_path / "rob"
    args = ["--n", "2", "--slow-sample", "5", "--no-oracle", "--mip-sample", "0", "--no-variants", "--no-fuel-curve",
            "--workers", "1", "--no-progress", "--robustness", "--robustness-sample", "40", "-o", str(out)]
    assert compare(args) == 0  # nobody loses separation undisturbed at N = 2
    rows = json.loads((out / "summary.json").read_text())["context"]["robustness"]
    assert [(r["resolver"], r["n"], r["configurations"]) for r in rows] == [
        ("implicit", 2, 40), ("collaborative", 2, 40), ("strategic", 2, 40)]
    for r in rows:
        assert 0 < r["delay_not_robust"] <= 40 and r["delay_loss"] <= r["delay_not_robust"]
    index = (out / "index.md").read_text()
    assert "## Robustness: one delay, one non-compliant aircraft (SPEC §10)" in index
    assert index.count("| sample of 40 (seed 0) |") == 3
    # Without --robustness there is no table.
    assert compare([a for a in args if a not in ("--robustness",)][:-2] + ["-o", str(tmp_path / "plain")]) == 0
    assert "## Robustness" not in (tmp_path / "plain" / "index.md").read_text()
