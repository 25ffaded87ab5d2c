"""SMT bounded model checking agrees with the simulator (findings, times, absence)."""

import json

import pytest

from models.dynamics import LIVELOCK, LOSS_OF_SEPARATION, SAFE
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from proofs.bmc import bmc_configurations, bmc_symbolic
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES

from checkers.cli.check_safety import main as check_safety
from checkers.results import run_configuration
from checkers.traces.format import load_trace, replay

HEX2 = parse_lattice("hex:2")
LEFT = DEFAULT_RULES.with_(give_way_turn=1, name="left")  # loses separation at N = 3
TURN_BACK = DEFAULT_RULES.with_(give_way_turn=3, name="turn-back")  # livelocks at N = 3


def _simulated(rules, conf):
    return run_configuration(HEX2, conf, ImplicitResolver(rules=rules), fuel=20).run


def test_per_configuration_search_agrees_with_the_simulator_on_a_sample_of_n3():
    space = ConfigurationSpace(HEX2, 3)
    confs = [space.unrank(i) for i in space.sample_indices(60, 7)]
    results = list(bmc_configurations(lattice=HEX2, rules=DEFAULT_RULES, configurations=confs, depth=20))
    assert [c.index for c, _, _ in results] == [c.index for c in confs]
    assert all(f is None for _, f, _ in results)
    assert all(_simulated(DEFAULT_RULES, c).outcome == SAFE for c in confs)


def test_per_configuration_search_finds_the_n4_losses_of_the_simulator():
    space = ConfigurationSpace(HEX2, 4)
    # 7961 is the first N = 4 configuration to lose separation (t = 4, aircraft 1 and 3, edge).
    indices = [7960, 7961, 7962, 67016, 91116]
    found = {c.index: f for c, f, _ in bmc_configurations(
        lattice=HEX2, rules=DEFAULT_RULES, configurations=[space.unrank(i) for i in indices], depth=6)}
    for i in indices:
        run = _simulated(DEFAULT_RULES, space.unrank(i))
        if run.outcome == SAFE:
            assert found[i] is None
        else:
            assert found[i].kind == LOSS_OF_SEPARATION and found[i].t == run.los.t
    first = found[7961]
    assert (first.t, first.run.los.aircraft, first.run.los.kind) == (4, (1, 3), "edge")


def test_per_configuration_search_finds_a_livelock_lasso():
    space = ConfigurationSpace(HEX2, 3)
    conf = space.unrank(3372)
    run = _simulated(TURN_BACK, conf)
    assert run.subkind == LIVELOCK and (run.cycle_start, run.end_t) == (4, 6)
    [(_, finding, _)] = bmc_configurations(lattice=HEX2, rules=TURN_BACK, configurations=[conf], depth=8)
    assert (finding.kind, finding.t, finding.cycle_start) == (LIVELOCK, 6, 4)
    [(_, short, _)] = bmc_configurations(lattice=HEX2, rules=TURN_BACK, configurations=[conf], depth=5)
    assert short is None  # the lasso closes at t = 6: not within 5 steps


def test_symbolic_search_over_all_n3_configurations():
    clean = bmc_symbolic(lattice=HEX2, rules=DEFAULT_RULES, n=3, depth=1)
    assert clean.findings == () and clean.clear_depths == (1,)
    broken = bmc_symbolic(lattice=HEX2, rules=LEFT, n=3, depth=1, max_findings=2)
    assert [f.t for f in broken.findings] == [1, 1]
    for f in broken.findings:  # confirmed against the simulator inside bmc; check again
        run = _simulated(LEFT, f.configuration)
        assert run.los.t == 1 and f.configuration == ConfigurationSpace(HEX2, 3).unrank(f.configuration.index)


def test_check_safety_engine_smt_writes_replayable_traces(tmp_path, capsys):
    rules = tmp_path / "left.json"
    rules.write_text(json.dumps(LEFT.to_dict()))
    argv = ["--engine", "smt", "--smt-search", "symbolic", "--n", "3", "--rules", str(rules), "--depth", "2",
            "--max-traces", "2", "--traces", str(tmp_path / "t"), "--json", "--no-progress"]
    assert check_safety(argv) == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["events_within_depth"][LOSS_OF_SEPARATION] == 2
    assert len(summary["traces"]) == 2
    for path in summary["traces"]:
        trace = load_trace(path)
        assert trace.document["violation"]["kind"] == LOSS_OF_SEPARATION
        assert replay(trace) == []


def test_check_safety_engine_smt_counts_match_the_simulator_on_a_sample(capsys):
    rules = LEFT
    space = ConfigurationSpace(HEX2, 3)
    indices = space.sample_indices(150, 4)
    expected = sum(_simulated(rules, space.unrank(i)).outcome == LOSS_OF_SEPARATION for i in indices)
    assert expected > 0
    found = [f for _, f, _ in bmc_configurations(
        lattice=HEX2, rules=rules, configurations=[space.unrank(i) for i in indices], depth=20) if f is not None]
    assert len(found) == expected and {f.kind for f in found} == {LOSS_OF_SEPARATION}


def test_check_safety_engine_smt_holds_with_exit_0(capsys):
    argv = ["--engine", "smt", "--n", "3", "--sample", "10", "--depth", "20", "--no-progress"]
    assert check_safety(argv) == 0
    assert "HOLDS up to depth 20" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--depth", "3"], "--depth is an option of --engine smt"),
        (["--engine", "smt", "--resolver", "collaborative"], "implicit resolver only"),
        (["--engine", "smt", "--smt-search", "symbolic", "--sample", "3"], "does not take --sample"),
    ],
)
def test_check_safety_smt_bad_options_exit_2(argv, message, capsys):
    assert check_safety(argv) == 2
    assert message in capsys.readouterr().err
