"""prove-safety: proved on the plane by the inductive one-step theorem; on hex:2 never
refuted at N = 3, refuted at N = 4 by a configuration that replays."""

import json

import pytest

from models.lattice import parse_lattice
from proofs.safety import PROVED, UNKNOWN, prove_safety, search_by_flight
from resolvers.rules import DEFAULT_RULES

from checkers.cli.prove_safety import main
from checkers.traces.format import load_trace, replay

HEX2 = parse_lattice("hex:2")


def test_two_aircraft_are_proved_safe_on_hex2_and_the_plane():
    for lattice in (HEX2, None):
        r = prove_safety(lattice=lattice, rules=DEFAULT_RULES, n=2, timeout=120)
        assert r.status == PROVED and [q.status for q in r.queries] == ["unsat"]


@pytest.mark.slow
def test_n3_on_hex2_is_not_refuted_at_depth_one():
    # k-induction on its own (auto would go on to PDR and BMC, and prove it: issue 31)
    r = prove_safety(lattice=HEX2, rules=DEFAULT_RULES, n=3, method="kind", timeout=300, search_depth=1, max_depth=1,
                     max_ctis=2)
    assert r.status == UNKNOWN and r.run is None
    # every one of the 13,840 configurations flown, no loss; so no symbolic BMC query
    assert [q.name for q in r.queries[:3]] == ["step K=2", "step K=3", "flight of 13,840 of 13,840 configurations in canonical order"]
    assert [q.status for q in r.queries[:3]] == ["unsat", "sat", "unsat"]
    assert not any(q.name.startswith("BMC") for q in r.queries)
    assert r.blocked == 2 and r.cti is not None
    assert r.cti_reachability.verdict == "unreachable"


def test_flight_search_respects_its_limit_and_is_complete_without_a_loss():
    # N = 4: configurations 0..7960 have no loss (7961 is the first; the CLI test below)
    short = search_by_flight(lattice=HEX2, rules=DEFAULT_RULES, n=4, limit=7961)
    assert short.run is None and short.flown == 7961 and short.total == 122_415 and not short.complete
    # N = 3: every configuration flown, none loses separation (the explorer agrees)
    every = search_by_flight(lattice=HEX2, rules=DEFAULT_RULES, n=3, limit=200_000)
    assert every.run is None and every.flown == every.total == 13_840 and every.complete


def test_n4_on_hex2_is_refuted_by_a_replayable_configuration(tmp_path, capsys):
    out, smt = tmp_path / "loss.json", tmp_path / "smt"
    assert main(["--n", "4", "--trace-out", str(out), "--smt2", str(smt), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "refuted" and doc["configuration"] == 7961
    assert [q["status"] for q in doc["queries"]] == ["unsat", "sat", "sat"]
    trace = load_trace(out)
    assert "start" not in trace.document and trace.document["violation"]["kind"] == "loss_of_separation"
    assert trace.document["violation"]["t"] == 4
    assert replay(trace) == []
    # --smt2: the one-step obligations decided on the way, with z3's verdicts
    files = sorted(p.name for p in smt.iterdir())
    assert files == ["step-n2-hex_2.smt2", "step-n3-hex_2.smt2"]
    assert "(set-info :status unsat)" in (smt / files[0]).read_text()
    assert "(set-info :status sat)" in (smt / files[1]).read_text()
    assert sorted(doc["smt2"]) == sorted(str(smt / f) for f in files)


@pytest.mark.slow
def test_three_aircraft_are_proved_safe_on_the_plane(tmp_path, capsys):
    smt = tmp_path / "smt"
    assert main(["--n", "3", "--unbounded", "--smt2", str(smt)]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("proved (kind): the one-step theorem holds for K = 2..3")
    assert sorted(p.name for p in smt.iterdir()) == ["step-n2-unbounded_plane.smt2", "step-n3-unbounded_plane.smt2"]


def test_cli_bad_input(tmp_path, capsys):
    assert main(["--n", "13"]) == 2
    err = capsys.readouterr().err
    assert "larger than lattice hex:2 allows" in err and len(err.strip().splitlines()) == 1
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["--n", "2", "--smt2", str(blocker)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    assert blocker.read_text() == "x"


@pytest.mark.parametrize("spec, index, wide", [("hex:3", 838888, "hex:7"), ("hex:4", 1536704523, "hex:8")])
def test_the_hex3_and_hex4_refutations_are_confirmed_by_bmc_and_are_boundary_effects(spec, index, wide):
    # prove-safety --n 3 --lattice hex:3 flies 838,889 configurations (about 3 min) and
    # stops at 838888; on hex:4 the flight of 1,000,000 finds none and the third
    # counterexample to induction is reachable, from 1536704523 (about 9 min). Here those
    # configurations alone: Z3 BMC finds the same loss (t = 4, aircraft 1 and 2), and the
    # same plans flown on a lattice twice as wide (no edge nearby) are safe.
    from models.dynamics import simulate
    from models.state import Scenario
    from models.traffic import Configuration, ConfigurationSpace, FlightPlan
    from proofs.bmc import bmc_configurations
    from resolvers.implicit import ImplicitResolver

    small, large = parse_lattice(spec), parse_lattice(wide)
    conf = ConfigurationSpace(small, 3).unrank(index)
    [(_, finding, _)] = bmc_configurations(lattice=small, rules=DEFAULT_RULES, configurations=[conf], depth=4)
    assert finding is not None and finding.kind == "loss_of_separation" and finding.t == 4
    assert finding.run.los.aircraft == (1, 2)
    plans = tuple(FlightPlan(large.vertex(*small.coords[p.origin]), large.vertex(*small.coords[p.destination]))
                  for p in conf.plans)
    scenario = Scenario.of(large, Configuration(plans, ConfigurationSpace(large, 3).rank(plans)))
    assert simulate(scenario, ImplicitResolver().policy(scenario), fuel=30).outcome == "safe"
