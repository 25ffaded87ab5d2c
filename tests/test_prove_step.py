"""prove-step: the one-step theorem for K aircraft (re-choice and fallback exercised),
counterexamples classified by exact backward search, traces that replay."""

import json

import pytest

from models.lattice import parse_lattice
from proofs.pairwise import prove_pairwise
from proofs.reach import REACHABLE, UNREACHABLE, classify_state
from proofs.states import KState
from proofs.step import COUNTEREXAMPLE, PROVED, prove_step
from resolvers.rules import DEFAULT_RULES, STAND_ON

from checkers.cli.prove_step import main
from checkers.traces.format import load_trace, replay

HEX2 = parse_lattice("hex:2")
NO_RECHOICE = DEFAULT_RULES.with_(rechoice=(), name="no-rechoice")


@pytest.mark.parametrize("rules", [DEFAULT_RULES, DEFAULT_RULES.with_(
    actions=tuple((a, STAND_ON if a == 120 else act) for a, act in DEFAULT_RULES.actions), name="120-stands-on")],
    ids=["default", "120-stands-on"])
def test_k2_agrees_with_prove_pairwise(rules):
    pair = prove_pairwise(lattice=HEX2, rules=rules, timeout=60).obligations[0].status
    assert prove_step(lattice=HEX2, rules=rules, n=2, timeout=60).status == pair


def test_k3_on_hex2_is_refuted_by_unreachable_states_only():
    seen = []
    result = prove_step(lattice=HEX2, rules=DEFAULT_RULES, n=3, timeout=120, max_counterexamples=2,
                        classify=lambda s: seen.append(s) or classify_state(lattice=HEX2, rules=DEFAULT_RULES, state=s))
    assert result.status == COUNTEREXAMPLE
    assert len(result.counterexamples) == 2 == len(seen)
    assert len({c.state for c in result.counterexamples}) == 2  # blocking gives new states
    assert all(c.reachability.verdict == UNREACHABLE for c in result.counterexamples)


def test_k2_and_k3_are_proved_on_the_plane_and_no_rechoice_is_refuted():
    assert prove_step(lattice=None, rules=DEFAULT_RULES, n=2, timeout=120).status == PROVED
    r = prove_step(lattice=None, rules=NO_RECHOICE, n=3, timeout=120)
    assert r.status == COUNTEREXAMPLE and r.counterexamples[0].state.norm <= 3 + 3


@pytest.mark.slow
def test_k3_is_proved_on_the_plane():
    assert prove_step(lattice=None, rules=DEFAULT_RULES, n=3, timeout=600).status == PROVED


def test_backward_search_finds_a_configuration_for_a_reachable_state():
    # The t = 2 state of configuration 100 of N = 3 is reachable; the search must find
    # a configuration that is in exactly that state at t = 2 (shortest: t <= 2).
    from models.dynamics import simulate
    from models.state import Scenario
    from models.traffic import ConfigurationSpace
    from resolvers.implicit import ImplicitResolver

    conf = ConfigurationSpace(HEX2, 3).unrank(100)
    sc = Scenario.of(HEX2, conf)
    run = simulate(sc, ImplicitResolver().policy(sc), fuel=20)
    st = run.states[2]
    ks = KState(tuple(HEX2.coords[p] for p in st.positions), tuple(st.headings),
                tuple(HEX2.coords[d] for d in conf.destinations))
    r = classify_state(lattice=HEX2, rules=DEFAULT_RULES, state=ks)
    assert r.verdict == REACHABLE and r.t <= 2
    assert r.run.states[r.t] == st


def test_cli_trace_has_a_start_state_and_replays(tmp_path, capsys):
    out = tmp_path / "cex.json"
    smt = tmp_path / "smt"
    assert main(["--n", "3", "--max-counterexamples", "2", "--trace-out", str(out), "--smt2", str(smt), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "counterexample" and len(doc["counterexamples"]) == 2
    assert [c["reachability"]["verdict"] for c in doc["counterexamples"]] == ["unreachable", "unreachable"]
    trace = load_trace(out)
    assert "start" in trace.document and trace.document["violation"]["t"] == 1
    assert replay(trace) == []
    assert [p.name for p in smt.iterdir()] == ["step-n3-hex_2.smt2"]


def test_cli_proves_k2_exit_0(capsys):
    assert main(["--n", "2"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("proved")


@pytest.mark.parametrize("argv, message", [
    (["--n", "1"], "must be ≥ 2"),
    (["--n", "3", "--unbounded", "--history", "1"], "--history needs a finite lattice"),
    (["--lattice", "nowhere:3"], "unknown lattice shape"),
    (["--timeout", "0"], "--timeout must be > 0"),
])
def test_cli_bad_input_is_one_line_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
