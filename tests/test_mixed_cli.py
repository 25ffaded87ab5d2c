"""check-safety --equipped LIST|mixed and --lost-messages K (SPEC §13): the N = 2 reference
figures, JSON shape, records, witness traces that replay, tampering, and bad input."""

from __future__ import annotations

import json

import pytest

from models.disturbance import Coordinated, LostRounds, canonical_witnesses, lost_successors
from models.lattice import hex_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.mixed import MixedResolver

from checkers.cli.check_safety import main
from checkers.cli.check_trace import check_trace_main
from checkers.robustness.search import scenario_witnesses

HEX2 = hex_lattice(2)


def run_json(capsys, *argv):
    code = main(["--json", "--no-progress", *argv])
    captured = capsys.readouterr()
    return code, json.loads(captured.out), captured.err


@pytest.mark.parametrize("resolver", ["implicit", "collaborative"])
def test_equipped_mixed_n2_figures_by_set(capsys, resolver):
    code, s, _ = run_json(capsys, "--n", "2", "--equipped", "mixed", "--resolver", resolver, "--engine", "explicit")
    assert code == 1 and s["verdict"] == "violation" and s["first_violation"] == 8
    assert s["equipage"] == {"equipped": "mixed"}
    assert s["robustness"] == {
        "configurations": 1050, "loss_of_separation": 210, "fuel_emergency": 0, "robust": 840,
        "by_set": [{"equipped": [0], "loss_of_separation": 108, "fuel_emergency": 0},
                   {"equipped": [1], "loss_of_separation": 102, "fuel_emergency": 0}]}
    assert s["outcomes"]["safe"] == 1050  # the baseline fleet: nobody equipped (the implicit rules)


@pytest.mark.parametrize("equipped, los", [("0", 108), ("1", 102), ("0,1", 0), ("1,0", 0)])
def test_equipped_list_is_one_fleet(capsys, equipped, los):
    code, s, _ = run_json(capsys, "--n", "2", "--equipped", equipped, "--engine", "explicit")
    assert s["outcomes"]["loss_of_separation"] == los and code == (1 if los else 0)
    assert s["equipage"] == {"equipped": sorted(int(x) for x in equipped.split(","))}


def test_records_carry_the_outcome_per_set(tmp_path, capsys):
    results = tmp_path / "r.jsonl"
    main(["--json", "--no-progress", "--n", "2", "--equipped", "mixed", "--results", str(results)])
    capsys.readouterr()
    records = [json.loads(line) for line in results.read_text().splitlines()]
    assert len(records) == 1050
    assert records[8]["by_set"] == ["loss_of_separation", "safe"]
    assert sum(r["by_set"][0] == "loss_of_separation" for r in records) == 108


def test_one_lost_round_n2_reference_figure(capsys, tmp_path):
    """SPEC §13: both equipped, at most one lost round: 234 of 1,050 not robust."""
    results = tmp_path / "r.jsonl"
    code, s, _ = run_json(capsys, "--n", "2", "--resolver", "collaborative", "--lost-messages", "1",
                          "--engine", "explicit", "--results", str(results))
    assert code == 1
    assert s["disturbance"] == {"kind": "lost", "budget": 1}
    assert s["equipage"] == {"equipped": [0, 1]}
    assert s["robustness"] == {"configurations": 1050, "loss_of_separation": 234, "fuel_emergency": 0, "robust": 816}
    records = [json.loads(line) for line in results.read_text().splitlines()]
    witnesses = [r["witness"]["loss_of_separation"] for r in records if r["witness"]["loss_of_separation"] is not None]
    assert len(witnesses) == 234 and all(len(w) == 1 for w in witnesses)  # none fails undisturbed
    # --equipped 0,1 is the same fleet (in the compiled kernel: the explicit search above took 2.5 s)
    code, s2, _ = run_json(capsys, "--n", "2", "--equipped", "0,1", "--lost-messages", "1", "--engine", "kernel")
    assert s2["robustness"] == s["robustness"]


def test_lost_round_search_equals_plain_enumeration():
    """The branching search's canonical witnesses equal the definition (every schedule re-flown)."""
    space = list(ConfigurationSpace(HEX2, 2))
    checked = 0
    for equipped in ([0, 1], [1]):
        resolver = MixedResolver(equipped=equipped)
        for conf in space[::35]:
            scenario = Scenario.of(HEX2, conf)
            policy = resolver.coordinated(scenario)
            assert isinstance(policy, Coordinated)
            got = scenario_witnesses(scenario, policy, fuel=20, budget=2, branches=lost_successors)
            assert got == canonical_witnesses(scenario, policy, fuel=20, budget=2)
            checked += 1
    assert checked == 2 * len(space[::35])


def test_witness_traces_replay_and_a_tampered_set_does_not(tmp_path, capsys):
    traces = tmp_path / "t"
    main(["--no-progress", "--n", "2", "--resolver", "collaborative", "--lost-messages", "1",
          "--traces", str(traces), "--max-traces", "1"])
    main(["--no-progress", "--n", "2", "--equipped", "mixed", "--traces", str(traces / "m"), "--max-traces", "1"])
    capsys.readouterr()
    lost = traces / "loss_of_separation-00000008-lost.json"
    mixed = traces / "m" / "loss_of_separation-00000008-eq0.json"
    for path in (lost, mixed):
        assert check_trace_main(["-q", str(path)]) == 0
    doc = json.loads(lost.read_text())
    assert doc["equipage"] == {"equipped": [0, 1]} and doc["disturbance"]["kind"] == "lost"
    assert doc["disturbance"]["schedule"] and all("lost" in d for d in doc["decisions"] if d["t"] ==
                                                  doc["disturbance"]["schedule"][0][0])
    assert json.loads(mixed.read_text())["equipage"] == {"equipped": [0]}

    def tampered(path, change):
        d = json.loads(path.read_text())
        change(d)
        out = tmp_path / "x.json"
        out.write_text(json.dumps(d))
        return check_trace_main(["-q", str(out)])

    # the set alone changed: refused as altered (input error)
    assert tampered(mixed, lambda d: d.update(equipage={"equipped": [1]})) == 2
    # both copies changed consistently: another fleet, which flies otherwise
    assert tampered(mixed, lambda d: (d.update(equipage={"equipped": [1]}),
                                      d.update(resolver_options={"equipped": [1]}))) == 1
    # the lost round moved to another step or aircraft: does not replay
    assert tampered(lost, lambda d: d["disturbance"].update(schedule=[[0, 0]])) == 1
    # a lost round of an unequipped aircraft
    assert tampered(mixed, lambda d: d.update(disturbance={"kind": "lost", "schedule": [[0, 1]]})) == 2


@pytest.mark.parametrize("argv, why", [
    (["--equipped", "2"], "not an aircraft of N=2"),
    (["--equipped", "0,0"], "listed twice"),
    (["--equipped="], "the list is empty"),
    (["--equipped", "a"], "give 'mixed'"),
    (["--equipped", "0", "--resolver", "strategic"], "not 'strategic'"),
    (["--equipped", "0", "--resolver", "collaborative-greedy"], "not 'collaborative-greedy'"),
    (["--lost-messages", "0"], "K must be an integer >= 1"),
    (["--lost-messages", "-1", "--resolver", "collaborative"], "K must be an integer >= 1"),
    (["--lost-messages", "1"], "give --resolver collaborative or --equipped LIST"),
    (["--lost-messages", "1", "--equipped", "mixed"], "not mixed"),
    (["--lost-messages", "1", "--resolver", "collaborative", "--delays", "1"], "not combined with --delays"),
    (["--equipped", "mixed", "--noncompliant", "any"], "not combined with --delays or --noncompliant"),
    (["--equipped", "0", "--all-priorities"], "no --all-priorities"),
    (["--equipped", "mixed", "--n", "1"], "N=1 has none"),
    (["--equipped", "0", "--resolver", "collaborative", "--holds"], "--holds is not defined for a mixed fleet"),
    (["--lost-messages", "1", "--resolver", "collaborative", "--holds"], "--holds is not defined for a mixed fleet"),
])
def test_bad_input_one_line_exit_2_no_file(tmp_path, capsys, argv, why):
    results = tmp_path / "r.jsonl"
    assert main(["--no-progress", "--n", "2", "--results", str(results), *argv]) == 2
    err = capsys.readouterr().err
    assert why in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not results.exists()


def test_lost_rounds_value_checked():
    with pytest.raises(ValueError):
        LostRounds(0)


def test_show_trace_explains_why_the_mix_broke(tmp_path, capsys):
    from checkers.cli.show_trace import main as show_main

    main(["--no-progress", "--n", "2", "--equipped", "mixed", "--traces", str(tmp_path), "--max-traces", "1"])
    main(["--no-progress", "--n", "2", "--equipped", "0,1", "--lost-messages", "1", "--traces", str(tmp_path / "l"),
          "--max-traces", "1"])
    capsys.readouterr()
    assert show_main(["--explain", str(tmp_path / "loss_of_separation-00000008-eq0.json")]) == 0
    text = capsys.readouterr().out
    assert "equipage: aircraft 0 equipped (collaborative round); aircraft 1 unequipped (implicit rules)" in text
    assert ("aircraft 1, unequipped, gives way right 60° (SE) into (2,-2)" in text
            and "aircraft 0, equipped, avoided aircraft 1's predicted move (its nominal E into (2,-1)) and took NW "
                "into (1,-1)" in text)
    assert show_main(["--explain", str(tmp_path / "l" / "loss_of_separation-00000008-lost.json")]) == 0
    text = capsys.readouterr().out
    assert "aircraft 1's coordination messages are lost" in text and "1 lost round: aircraft 1 in step 2 → 3" in text


def test_the_api_takes_equipage_and_lost_rounds():
    from checkers.api import check_safety
    from checkers.traces.format import parse_trace, replay

    report = check_safety(2, equipped="mixed")
    assert report.verdict == "violation" and report.robustness["loss_of_separation"] == 210
    docs = report.traces(limit=2)
    assert len(docs) == 2 and all(d["equipage"] == {"equipped": [0]} for d in docs)
    assert all(replay(parse_trace(d)) == [] for d in docs)
    report = check_safety(2, resolver="collaborative", lost_messages=1, sample=60, seed=3)
    docs = report.traces(limit=1)
    assert docs and docs[0]["disturbance"]["kind"] == "lost" and replay(parse_trace(docs[0])) == []
    records = list(report.records())
    assert len(records) == 60 and all("witness" in r for r in records)


def test_the_viewer_marks_equipped_aircraft_and_lost_rounds(tmp_path, capsys):
    from checkers.traces.format import load_trace
    from checkers.traces.html import viewer_page

    main(["--no-progress", "--n", "2", "--resolver", "collaborative", "--lost-messages", "1", "--traces",
          str(tmp_path), "--max-traces", "1"])
    capsys.readouterr()
    page = viewer_page(load_trace(tmp_path / "loss_of_separation-00000008-lost.json"))
    assert page.count("(equipped)") == 2 and "1 lost round: aircraft 1 in step 2 → 3" in page
