"""The Promela model of the implicit rules, SPIN's verdicts and trails, against the explorer.

Generator and trail tests run everywhere; the tests marked ``needs_spin`` run SPIN (the
Debian package ``spin``, which ``.ci/run`` installs) and skip cleanly where it is missing.
Every SPIN test compiles one or two verifiers (about 1-3 s each with ``gcc -O0``).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, simulate
from models.dynamics import LIVELOCK as LIVELOCK_KIND
from models.errors import OptionError
from models.lattice import parse_lattice
from models.navigation import nav_table
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES, RightOfWay, load_rules

from checkers.cli import check_safety, export_model
from checkers.explore.spin.promela import promela_model
from checkers.explore.spin.runner import (
    LIVELOCK,
    SAFETY,
    every_run,
    run_check,
    spin_unavailable,
)
from checkers.explore.spin.trail import (
    TrailMismatch,
    compare_runs,
    parse_runs,
    parse_trail,
    run_from_trail,
)
from checkers.traces.format import parse_trace, replay, run_to_trace

ROOT = Path(__file__).resolve().parent.parent
ALL_GIVE_WAY = ROOT / "docs" / "traces" / "rules-all-give-way.toml"
HEX2 = parse_lattice("hex:2")

needs_spin = pytest.mark.skipif(spin_unavailable() is not None, reason=f"{spin_unavailable()}")

#: A variant that exercises the other branches of the step: head-on judged by the
#: last-flown heading, a left give-way turn, a short re-choice and fallback.
HEADING_LEFT = RightOfWay.from_dict({
    "name": "heading-left",
    "angles": {"60": "stand_on", "120": "give_way", "180": "head_on", "240": "give_way", "300": "give_way"},
    "head_on": {"give_way_headings": [0, 60, 120], "reference": "heading"},
    "manoeuvre": {"give_way_turn": 60, "rechoice": [120, -60], "fallback": [180, 0]},
})


def explorer(args: list[str], capsys) -> dict:
    """The explicit-state explorer's JSON summary for ``check-safety ARGS``."""
    check_safety.main(["--engine", "explicit", "--json", "--no-progress", *args])
    return json.loads(capsys.readouterr().out)


# -- the generator (no SPIN needed) ---------------------------------------------------


def test_tables_in_the_model_are_the_projects_tables():
    model = promela_model(lattice=HEX2, n=3, rules=load_rules(ALL_GIVE_WAY), fuel=20).text
    actions = dict(re.findall(r"ACTION\[(\d)\] = (\w+);", model))
    assert actions == {"0": "STAND_ON", "1": "GIVE_WAY", "2": "GIVE_WAY", "3": "GIVE_WAY", "4": "GIVE_WAY", "5": "GIVE_WAY"}
    default = promela_model(lattice=HEX2, n=3, rules=DEFAULT_RULES, fuel=20).text
    assert dict(re.findall(r"ACTION\[(\d)\] = (\w+);", default))["3"] == "HEAD_ON"
    head_on = {int(d) for d, v in re.findall(r"HEAD_ON_GIVES_WAY\[(\d)\] = (\d);", default) if v == "1"}
    assert head_on == set(DEFAULT_RULES.head_on_give_way)
    assert re.findall(r"RECHOICE\[\d\] = (\d);", default) == [str(s % 6) for s in DEFAULT_RULES.rechoice]
    assert re.findall(r"FALLBACK\[\d\] = (\d);", default) == [str(s % 6) for s in DEFAULT_RULES.fallback]
    # Navigation: every entry set in the model, and 0 (East) elsewhere, is nav_table's.
    nav = [0] * len(nav_table(HEX2))
    set_entries = re.findall(r"NAV\[(\d+)\] = (\d);", default)
    for i, v in set_entries:
        nav[int(i)] = int(v)
    assert len(set_entries) > 1000
    assert nav == [max(0, v) for v in nav_table(HEX2)]
    neighbours = {int(i): int(v) for i, v in re.findall(r"NEIGHBOUR\[(\d+)\] = (\d+);", default)}
    assert neighbours == {i: (255 if v < 0 else v) for i, v in enumerate(HEX2.neighbours)}


def test_initial_choice_has_one_branch_per_plan_and_aircraft():
    space = ConfigurationSpace(HEX2, 3)
    model = promela_model(lattice=HEX2, n=3, rules=DEFAULT_RULES, fuel=20).text
    G = len(space.groups)
    for k in range(3):
        branches = re.findall(rf":: [^\n]*-> pos\[{k}\] = \d+; dest\[{k}\] = \d+; head\[{k}\] = \d", model)
        allowed = sum(len(space.groups[g]) for g in range(k, G - 3 + k + 1))
        assert len(branches) == allowed > 0
    one = promela_model(lattice=HEX2, n=4, rules=DEFAULT_RULES, fuel=20, indices=[7961]).text
    plans = ConfigurationSpace(HEX2, 4).unrank(7961).plans
    for k, p in enumerate(plans):
        assert f"pos[{k}] = {p.origin}; dest[{k}] = {p.destination};" in one
    assert "configuration 7961 only (of 122,415)" in one


def test_generator_refuses_what_it_does_not_encode():
    with pytest.raises(OptionError, match="lookahead = 1 only"):
        promela_model(lattice=HEX2, n=3, rules=DEFAULT_RULES.with_(lookahead=2), fuel=20)
    with pytest.raises(OptionError, match="fuel must be in 1..254"):
        promela_model(lattice=HEX2, n=3, rules=DEFAULT_RULES, fuel=255)
    with pytest.raises(OptionError, match="at most 254 vertices"):
        promela_model(lattice=parse_lattice("para:16x16"), n=2, rules=DEFAULT_RULES, fuel=20)


def test_export_model_writes_or_changes_nothing(tmp_path, capsys):
    out = tmp_path / "n3.pml"
    assert export_model.main(["--format", "promela", "--n", "3", "-o", str(out)]) == 0
    text = out.read_text()
    assert "all 13,840 configurations" in text and "active proctype airspace()" in text
    out.write_text("kept")
    assert export_model.main(["--format", "promela", "--n", "3", "--index", "13840", "-o", str(out)]) == 2
    assert out.read_text() == "kept"
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "export-model: error: configuration index 13840 is out of range 0..13839"
    la2 = tmp_path / "la2.toml"
    la2.write_text("lookahead = 2\n")
    assert export_model.main(["--format", "promela", "--n", "3", "--rules", str(la2)]) == 2
    assert "lookahead = 1 only" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["la2.toml", "n3.pml"]


# -- trails (no SPIN needed: a trail is printed text) ----------------------------------


def _printed(run) -> str:
    """What ``spin -t`` prints for ``run`` (the model's printf format)."""

    def byte(v):
        return 255 if v is None else v

    plans = run.scenario.configuration.plans
    lines = ["CONFIGURATION " + " ".join(f"{p.origin} {p.destination}" for p in plans)]
    for t, (pos, heads) in enumerate(zip(run.arrivals, run.arrival_headings)):
        lines.append(f"STEP {t} " + " ".join(f"{byte(p)} {byte(h)}" for p, h in zip(pos, heads)))
    return "\n".join(lines) + "\n"


def test_trail_checks_every_state_against_the_simulator():
    space = ConfigurationSpace(HEX2, 4)
    sc = Scenario.of(HEX2, space.unrank(7961))
    run = simulate(sc, ImplicitResolver().policy(sc), fuel=20)
    text = _printed(run)
    back = run_from_trail(parse_trail(text), lattice=HEX2, space=space, rules=DEFAULT_RULES, fuel=20,
                          error="assertion violated  !(lost)")
    assert back.outcome == LOSS_OF_SEPARATION and back.scenario.configuration.index == 7961
    assert len(parse_trail(text).steps) == run.end_t + 1 == 5
    # One heading changed at t = 2: the trail no longer is the simulator's run.
    lines = text.splitlines()
    fields = lines[3].split()
    fields[3] = str((int(fields[3]) + 1) % 6)
    lines[3] = " ".join(fields)
    with pytest.raises(TrailMismatch, match="t = 2"):
        run_from_trail(parse_trail("\n".join(lines)), lattice=HEX2, space=space, rules=DEFAULT_RULES, fuel=20,
                       error="assertion violated  !(lost)")
    # The right states with the wrong verdict are refused too.
    with pytest.raises(TrailMismatch, match="non-progress cycle"):
        run_from_trail(parse_trail(text), lattice=HEX2, space=space, rules=DEFAULT_RULES, fuel=20,
                       error="non-progress cycle")


def test_lasso_trail_goes_round_the_cycle():
    rules = load_rules(ALL_GIVE_WAY)
    space = ConfigurationSpace(HEX2, 3)
    sc = Scenario.of(HEX2, space.unrank(533))
    run = simulate(sc, ImplicitResolver(rules=rules).policy(sc), fuel=20)
    assert run.subkind == LIVELOCK_KIND and (run.cycle_start, run.end_t) == (5, 8)
    lines = _printed(run).splitlines()
    # SPIN's marker after t = 6 (its seed), and the trail goes on until it is back at the
    # seed: t = 9..12 repeat t = 6, 7, 8, 6.
    lines.insert(8, "  <<<<<START OF CYCLE>>>>>")
    for t in range(9, 13):
        u = 6 + (t - 6) % 3
        lines.append(f"STEP {t} " + lines[1 + u if u <= 6 else 2 + u].split(maxsplit=2)[2])
    trail = parse_trail("\n".join(lines))
    assert trail.cycle_at == 6 and len(trail.steps) == 13
    back = run_from_trail(trail, lattice=HEX2, space=space, rules=rules, fuel=20, error="non-progress cycle")
    assert back.cycle_start == 5
    # A trail that stops half-way round is not a lasso of this run.
    with pytest.raises(TrailMismatch, match="cycle"):
        run_from_trail(parse_trail("\n".join(lines[:-1])), lattice=HEX2, space=space, rules=rules, fuel=20,
                       error="non-progress cycle")


# -- SPIN ------------------------------------------------------------------------------


@needs_spin
def test_n4_whole_space_safety_trail_is_a_loss_of_separation_that_replays(tmp_path):
    """The whole N = 4 space in one model; SPIN stops at its first assertion violation."""
    model = promela_model(lattice=HEX2, n=4, rules=DEFAULT_RULES, fuel=20)
    result = run_check(model, check=SAFETY, workdir=tmp_path)
    assert result.error == "assertion violated  !(lost)"
    space = ConfigurationSpace(HEX2, 4)
    run = run_from_trail(parse_trail(result.trail_output), lattice=HEX2, space=space, rules=DEFAULT_RULES, fuel=20,
                         error=result.error)
    index = run.scenario.configuration.index
    # The explorer's first loss of separation at N = 4 (docs/traces) and SPIN's first trail.
    assert index == 7961 and run.los.t == 4
    doc = run_to_trace(run, resolver="implicit", rules=DEFAULT_RULES.to_dict(), min_len=4)
    assert replay(parse_trace(json.loads(json.dumps(doc)))) == []


@needs_spin
def test_counts_of_violating_configurations_agree_with_the_explorer(tmp_path, capsys):
    """With configurations kept apart, pan -c0 counts one error per violating configuration."""
    rules = load_rules(ALL_GIVE_WAY)
    model = promela_model(lattice=HEX2, n=3, rules=rules, fuel=20)
    spin = run_check(model, check=SAFETY, workdir=tmp_path / "agw", count=True)
    ex = explorer(["--n", "3", "--rules", str(ALL_GIVE_WAY)], capsys)["outcomes"]
    assert (ex[LOSS_OF_SEPARATION], ex[FUEL_EMERGENCY], ex[LIVELOCK_KIND]) == (90, 30, 30)
    assert spin.stats.errors == ex[LOSS_OF_SEPARATION] + ex[FUEL_EMERGENCY] == 120
    assert spin.stats.exhaustive and spin.stats.complete
    # Fuel 5: late fuel emergencies (the count once caught configurations merged by SPIN).
    short = promela_model(lattice=HEX2, n=3, rules=DEFAULT_RULES, fuel=5)
    spin5 = run_check(short, check=SAFETY, workdir=tmp_path / "f5", count=True)
    ex5 = explorer(["--n", "3", "--fuel", "5"], capsys)["outcomes"]
    assert spin5.stats.errors == ex5[FUEL_EMERGENCY] == 835


@needs_spin
@pytest.mark.parametrize("rules", [DEFAULT_RULES, load_rules(ALL_GIVE_WAY), HEADING_LEFT], ids=lambda r: r.name)
def test_every_state_of_sampled_configurations_is_the_simulators(rules, tmp_path):
    """The Promela step against the Python step, state by state, on 1,000 configurations."""
    space = ConfigurationSpace(HEX2, 3)
    indices = space.sample_indices(1000, seed=15)
    model = promela_model(lattice=HEX2, n=3, rules=rules, fuel=20, indices=indices)
    out, _ = every_run(model, workdir=tmp_path)
    runs = parse_runs(out)
    assert sorted(space.rank(r.plans) for r in runs) == indices
    configurations, states, differences = compare_runs(runs, lattice=HEX2, space=space, rules=rules)
    assert differences == []
    assert configurations == 1000 and states > 5 * 1000


@needs_spin
@pytest.mark.slow
@pytest.mark.parametrize("rules", [DEFAULT_RULES, load_rules(ALL_GIVE_WAY), HEADING_LEFT], ids=lambda r: r.name)
def test_every_state_of_every_n3_configuration_is_the_simulators(rules, tmp_path):
    space = ConfigurationSpace(HEX2, 3)
    out, _ = every_run(promela_model(lattice=HEX2, n=3, rules=rules, fuel=20), workdir=tmp_path)
    configurations, states, differences = compare_runs(parse_runs(out), lattice=HEX2, space=space, rules=rules)
    assert differences == []
    assert configurations == 13_840 and states >= 78_000


@needs_spin
@pytest.mark.slow
def test_n4_whole_space_counts_and_no_livelock(tmp_path):
    model = promela_model(lattice=HEX2, n=4, rules=DEFAULT_RULES, fuel=20)
    counted = run_check(model, check=SAFETY, workdir=tmp_path / "count", count=True)
    assert counted.stats.errors == 130  # the explorer's losses of separation at N = 4 (docs/explorer.md)
    live = run_check(model, check=LIVELOCK, workdir=tmp_path / "live")
    assert live.error is None and live.stats.exhaustive and live.stats.complete
    assert live.stats.states_stored > 900_000


# -- the engine: check-safety --engine spin ------------------------------------------------


def _spin_json(capsys, *args: str) -> tuple[int, dict]:
    code = check_safety.main(["--engine", "spin", "--json", "--no-progress", *args])
    return code, json.loads(capsys.readouterr().out)


def _request(**changes):
    from checkers.engines.base import Request

    space = ConfigurationSpace(HEX2, 3)
    fields = {"space": space, "resolver": ImplicitResolver(), "fuel": 20}
    return Request(**{**fields, **changes})


def test_engine_refuses_in_one_line_what_it_cannot_check():
    from resolvers.collaborative import CollaborativeResolver

    from checkers.engines.spin import SpinEngine

    engine = SpinEngine()
    assert engine.automatic is False
    assert engine.refuses(_request()) is None
    assert engine.refuses(_request(resolver=CollaborativeResolver())) == \
        "encodes the implicit resolver only, not 'collaborative'"
    assert "lookahead = 1 only" in engine.refuses(_request(resolver=ImplicitResolver(rules=DEFAULT_RULES.with_(lookahead=2))))
    assert "no per-configuration records" in engine.refuses(_request(records=True))
    assert "no {store}, {scheduler} or {workers}" in engine.refuses(_request(workers=2))  # options, not flags
    assert "fuel at most 254" in engine.refuses(_request(fuel=300))


def test_missing_spin_is_one_line_with_the_install_hint(monkeypatch, capsys, tmp_path):
    from checkers.explore.spin import runner

    monkeypatch.setattr(runner.shutil, "which", lambda name: None)
    assert check_safety.main(["--engine", "spin", "--n", "3", "--traces", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["check-safety: error: --engine spin: SPIN is not installed (Debian/Ubuntu: apt-get install spin)"]
    assert not (tmp_path / "t").exists()


@needs_spin
def test_engine_and_explorer_agree_on_n3_no_violation(capsys):
    code, s = _spin_json(capsys, "--n", "3")
    assert (code, s["verdict"], s["traces"]) == (0, "holds", [])
    checks = s["spin"]["checks"]
    assert [checks[c]["error"] for c in ("safety", "livelock")] == [None, None]
    assert all(checks[c]["exhaustive"] and checks[c]["complete"] for c in checks)
    assert s["spin"]["configurations"] == 13_840
    assert checks["safety"]["states_stored"] > 13_840 and checks["livelock"]["transitions"] > 13_840
    ex = explorer(["--n", "3"], capsys)
    assert ex["outcomes"]["safe"] == 13_840 and ex["verdict"] == "holds"


@needs_spin
def test_engine_all_give_way_traces_replay_as_a_loss_and_a_livelock_lasso(tmp_path, capsys):
    from checkers.cli import check_trace

    code, s = _spin_json(capsys, "--n", "3", "--rules", str(ALL_GIVE_WAY), "--traces", str(tmp_path))
    assert (code, s["verdict"]) == (1, "violation")
    found = {f["check"]: f for f in s["spin"]["counterexamples"]}
    assert (found["safety"]["kind"], found["livelock"]["kind"]) == (LOSS_OF_SEPARATION, LIVELOCK_KIND)
    assert s["spin"]["checks"]["livelock"]["error"] == "non-progress cycle"
    names = sorted(Path(p).name for p in s["traces"])
    assert names == sorted(f"{f['kind']}-{f['index']:08d}.json" for f in found.values())
    for path in s["traces"]:
        assert check_trace.main(["-q", path]) == 0
    lasso = json.loads(Path(tmp_path / f"livelock-{found['livelock']['index']:08d}.json").read_text())
    v = lasso["violation"]
    assert v["kind"] == LIVELOCK_KIND and 0 <= v["cycle_start"] < v["t"] == len(lasso["steps"]) - 1
    assert lasso["steps"][v["t"]]["positions"] == lasso["steps"][v["cycle_start"]]["positions"]
    # The explorer: SPIN's safety trail is its first violation; it has livelocks too.
    ex = explorer(["--n", "3", "--rules", str(ALL_GIVE_WAY)], capsys)
    assert ex["first_violation"] == found["safety"]["index"] == 84
    assert ex["outcomes"][LIVELOCK_KIND] == 30 and found["livelock"]["index"] == 533  # docs/traces


@needs_spin
@pytest.mark.slow
def test_engine_n4_whole_space(tmp_path, capsys):
    code, s = _spin_json(capsys, "--n", "4", "--traces", str(tmp_path))
    assert (code, s["verdict"]) == (1, "violation")
    assert s["spin"]["checks"]["livelock"]["error"] is None  # no livelock at N = 4, as the explorer
    assert [Path(p).name for p in s["traces"]] == ["loss_of_separation-00007961.json"]
    assert replay(parse_trace(json.loads(Path(s["traces"][0]).read_text()))) == []


PAN_REPORT = """\
error: max search depth too small

(Spin Version 6.5.2 -- 6 December 2019)
Full statespace search for:
State-vector 28 byte, depth reached 99, errors: 0
    52715 states, stored
    13836 states, matched
    66551 transitions (= stored+matched)
   15.880\ttotal actual memory usage
pan: elapsed time 0.16 seconds
"""


def test_pan_report_is_read_and_a_cut_search_is_not_complete():
    from checkers.explore.spin.runner import parse_pan

    st = parse_pan(PAN_REPORT, check=SAFETY)
    assert (st.states_stored, st.states_matched, st.transitions, st.state_vector_bytes) == (52_715, 13_836, 66_551, 28)
    assert (st.memory_mb, st.pan_seconds, st.errors, st.exhaustive, st.complete) == (15.88, 0.16, 0, True, False)
    bitstate = parse_pan(PAN_REPORT.replace("Full statespace", "Bit statespace").replace("error: max search depth too small\n", ""),
                         check=SAFETY)
    assert (bitstate.exhaustive, bitstate.complete) == (False, True)


def _fake_spin(monkeypatch, results: dict):
    """Run the engine on canned pan results (no SPIN needed)."""
    from checkers.engines.spin import SpinEngine
    from checkers.explore.spin import runner

    monkeypatch.setattr(SpinEngine, "unavailable", lambda self: None)
    monkeypatch.setattr(runner, "run_check", lambda model, *, check, workdir: results[check])


def _result(check: str, *, complete: bool = True, error: str | None = None, trail: str | None = None):
    from checkers.explore.spin.runner import SpinResult, parse_pan

    report = PAN_REPORT if not complete else PAN_REPORT.replace("error: max search depth too small\n", "")
    return SpinResult(check=check, stats=parse_pan(report, check=check), error=error, trail_output=trail)


def test_a_cut_search_is_unknown_not_holds(monkeypatch, capsys):
    _fake_spin(monkeypatch, {SAFETY: _result(SAFETY), LIVELOCK: _result(LIVELOCK, complete=False)})
    code, s = _spin_json(capsys, "--n", "3")
    assert (code, s["verdict"]) == (3, "unknown")
    assert check_safety.main(["--engine", "spin", "--n", "3", "--no-progress"]) == 3
    assert capsys.readouterr().out.strip().endswith("UNKNOWN: SPIN's search was cut short (livelock check); "
                                                    "see the warnings in --json")


def test_a_trail_the_simulator_does_not_reproduce_is_reported_never_hidden(monkeypatch, capsys, tmp_path):
    space = ConfigurationSpace(HEX2, 3)
    sc = Scenario.of(HEX2, space.unrank(0))
    safe = _printed(simulate(sc, ImplicitResolver().policy(sc), fuel=20))  # a safe run, claimed a loss
    _fake_spin(monkeypatch, {SAFETY: _result(SAFETY, error="assertion violated  !(lost)", trail=safe),
                             LIVELOCK: _result(LIVELOCK)})
    code, s = _spin_json(capsys, "--n", "3", "--traces", str(tmp_path))
    assert (code, s["verdict"], s["traces"]) == (3, "unknown", [])
    assert s["spin"]["problems"] == ["safety check: configuration 0: SPIN lost separation at t = 4, "
                                     "the simulator has safe at t = 4"]
