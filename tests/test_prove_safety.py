"""prove-safety: proved on the plane by the inductive one-step theorem; on hex:2 never
refuted at N = 3, refuted at N = 4 by a configuration that replays."""

import pytest

from checkers.cli.prove_safety import main
from checkers.traces.format import load_trace, replay
from models.lattice import parse_lattice
from proofs.safety import PROVED, REFUTED, UNKNOWN, prove_safety
from resolvers.rules import DEFAULT_RULES

HEX2 = parse_lattice("hex:2")


def test_two_aircraft_are_proved_safe_on_hex2_and_the_plane():
    for lattice in (HEX2, None):
        r = prove_safety(lattice=lattice, rules=DEFAULT_RULES, n=2, timeout=120)
        assert r.status == PROVED and [q.status for q in r.queries] == ["unsat"]


def test_n3_on_hex2_is_not_refuted_at_depth_one():
    r = prove_safety(lattice=HEX2, rules=DEFAULT_RULES, n=3, timeout=300, search_depth=1, max_depth=1, max_ctis=2)
    assert r.status == UNKNOWN and r.run is None
    assert r.blocked == 2 and r.cti is not None
    assert r.cti_reachability.verdict == "unreachable"


@pytest.mark.slow
def test_three_aircraft_are_proved_safe_on_the_plane(capsys):
    assert main(["--n", "3", "--unbounded"]) == 0


@pytest.mark.slow
def test_n4_on_hex2_is_refuted_by_a_replayable_configuration(tmp_path):
    out = tmp_path / "loss.json"
    assert main(["--n", "4", "--search-depth", "4", "--trace-out", str(out)]) == 1
    trace = load_trace(out)
    assert "start" not in trace.document and trace.document["violation"]["kind"] == "loss_of_separation"
    assert replay(trace) == []


def test_cli_bad_input(capsys):
    assert main(["--n", "13"]) == 2
    err = capsys.readouterr().err
    assert "larger than lattice hex:2 allows" in err and len(err.strip().splitlines()) == 1
