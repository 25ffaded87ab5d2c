"""prove-pairwise: the default rules are proved pairwise safe; counterexamples replay."""

import json

import pytest

from models.lattice import parse_lattice
from proofs.pairwise import COUNTEREXAMPLE, PROVED, UNKNOWN, PairState, counterexample_run, prove_pairwise, trace_lattice
from resolvers.rules import DEFAULT_RULES, STAND_ON

from checkers.cli.common import EXIT_INCONCLUSIVE
from checkers.cli.prove_pairwise import main
from checkers.traces.format import load_trace, replay

#: θ = 120° stands on instead of giving way: neither aircraft gives way at 120°/240°.
NO_GIVE_WAY_AT_120 = DEFAULT_RULES.with_(
    actions=tuple((a, STAND_ON if a == 120 else act) for a, act in DEFAULT_RULES.actions), name="120-stands-on"
)


@pytest.mark.parametrize("spec", ["hex:2", "para:5x4", None])
def test_default_rules_are_proved_on_bounded_lattices_and_the_plane(spec):
    lattice = None if spec is None else parse_lattice(spec)
    result = prove_pairwise(lattice=lattice, rules=DEFAULT_RULES, timeout=60)
    assert [(o.name, o.status) for o in result.obligations] == [("separation", PROVED), ("give_way", PROVED)]
    assert result.status == PROVED


def test_default_rules_are_proved_on_a_lattice_with_a_hole():
    # Not convex: the distance is the lattice's own table, not the hex norm.
    holed = parse_lattice("hex:2")
    from models.lattice import Lattice

    lattice = Lattice("hex:2-minus-centre", tuple(c for c in holed.coords if c != (0, 0)))
    from proofs.encoding import LatticeGeometry

    assert not LatticeGeometry(lattice).convex
    assert prove_pairwise(lattice=lattice, rules=DEFAULT_RULES, timeout=60).status == PROVED


@pytest.mark.parametrize("spec", ["hex:2", None])
def test_a_broken_table_gives_a_counterexample_that_the_simulator_confirms(spec):
    lattice = None if spec is None else parse_lattice(spec)
    result = prove_pairwise(lattice=lattice, rules=NO_GIVE_WAY_AT_120, timeout=60)
    assert result.status == COUNTEREXAMPLE
    sep = result.obligations[0]
    assert sep.name == "separation" and sep.status == COUNTEREXAMPLE
    cex = sep.counterexample
    assert cex.positions[0] != cex.positions[1]
    lat = lattice if lattice is not None else trace_lattice(cex)
    run = counterexample_run(cex, lattice=lat, rules=NO_GIVE_WAY_AT_120)
    assert run.los is not None and run.los.t == 1


def test_cli_proves_default_with_exit_0(capsys):
    assert main(["--lattice", "hex:2"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith("proved (solver time")
    assert "separation" in out and "give_way" in out


def test_cli_counterexample_trace_replays_on_the_plane(tmp_path, capsys):
    rules = tmp_path / "r.json"
    rules.write_text(json.dumps(NO_GIVE_WAY_AT_120.to_dict()))
    out = tmp_path / "cex.json"
    assert main(["--unbounded", "--rules", str(rules), "--trace-out", str(out), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "counterexample" and doc["trace"] == str(out)
    trace = load_trace(out)
    # The trace starts at the solver's state, whichever Z3 chose, and names it.
    cex = next(o["counterexample"] for o in doc["obligations"] if o["counterexample"] is not None)
    assert trace.document["start"] == {"positions": [a["position"] for a in cex["aircraft"]],
                                       "headings": [a["heading"] for a in cex["aircraft"]]}
    assert [a["destination"] for a in trace.document["aircraft"]] == [a["destination"] for a in cex["aircraft"]]
    assert trace.document["violation"]["kind"] == "loss_of_separation"
    assert trace.document["violation"]["t"] == 1
    assert replay(trace) == []


#: A counterexample of NO_GIVE_WAY_AT_120 that is its plans' own t = 0 state: both at their
#: origins heading along their first nominal moves (2,952 such states on hex:4's inner
#: hex:2; Z3 5.5.0 returns one with smt.random_seed = 6 or 9).
T0_COUNTEREXAMPLE = PairState(positions=((0, -2), (1, -1)), headings=(0, 4), dests=((1, -2), (1, -2)))


def test_a_t0_counterexample_trace_still_names_its_start(tmp_path, capsys, monkeypatch):
    # Seen once under load: the trace had no "start".  run_to_trace wrote "start" only when
    # the run's first state differed from its plans' t = 0 state, and which state the
    # counterexample is belongs to Z3's model (its seed, its time-bounded tactics, what the
    # shared context holds from earlier queries): some models are t = 0 states.  Proof
    # traces now always carry "start"; here the model is made a t = 0 state on purpose.
    from dataclasses import replace as dc_replace

    import proofs.pairwise as proof
    from models.state import initial_state

    lat = trace_lattice(T0_COUNTEREXAMPLE)
    run = counterexample_run(T0_COUNTEREXAMPLE, lattice=lat, rules=NO_GIVE_WAY_AT_120)
    assert run.states[0] == initial_state(run.scenario) and run.los is not None and run.los.t == 1
    real = proof.prove_pairwise  # what checkers.api.prove_pairwise (the command's one call) runs

    def forced(**kwargs):
        result = real(**kwargs)
        obligations = tuple(dc_replace(o, counterexample=T0_COUNTEREXAMPLE) if o.name == "separation" else o
                            for o in result.obligations)
        return dc_replace(result, obligations=obligations)

    monkeypatch.setattr(proof, "prove_pairwise", forced)
    rules = tmp_path / "r.json"
    rules.write_text(json.dumps(NO_GIVE_WAY_AT_120.to_dict()))
    out = tmp_path / "cex.json"
    assert main(["--unbounded", "--rules", str(rules), "--trace-out", str(out), "--json"]) == 1
    capsys.readouterr()
    trace = load_trace(out)
    assert trace.document["start"] == {"positions": [[0, -2], [1, -1]], "headings": [0, 4]}
    assert trace.start == run.states[0] and replay(trace) == []


def test_cli_reports_a_timeout_as_unknown_never_proved(capsys):
    assert main(["--timeout", "0.0001"]) == EXIT_INCONCLUSIVE == 3
    assert capsys.readouterr().out.splitlines()[-1].startswith("unknown")


def test_unknown_status_is_not_proved():
    result = prove_pairwise(lattice=parse_lattice("hex:2"), rules=DEFAULT_RULES, timeout=0.0001)
    assert result.status == UNKNOWN


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--lattice", "nowhere:3"], "unknown lattice shape"),
        (["--lattice", "hex:2", "--unbounded"], "not allowed with"),
        (["--timeout", "0"], "--timeout must be > 0"),
        (["--rules", "/no/such/rules.toml"], "cannot read rules file"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_lookahead_two_is_refused_not_silently_proved(tmp_path, capsys):
    from checkers.cli.prove_pairwise import main as prove_main

    f = tmp_path / "la.toml"
    f.write_text("lookahead = 2\n")
    assert prove_main(["--rules", str(f)]) == 2
    err = capsys.readouterr().err
    assert "covers lookahead = 1 only" in err and len(err.strip().splitlines()) == 1
