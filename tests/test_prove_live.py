"""prove-live: the ranking function is proved; the tightest extra-distance bound on hex:2
is the simulator's (2, attained by configuration 789)."""

import pytest

from models.lattice import parse_lattice
from proofs.liveness import prove_live
from resolvers.rules import DEFAULT_RULES

from checkers.cli.prove_live import main


def test_ranking_is_proved_on_the_plane():
    r = prove_live(lattice=None, rules=DEFAULT_RULES, timeout=120)
    assert [(o.name, o.status) for o in r.obligations] == [("rank", "proved"), ("single", "proved")]
    assert r.bound is None


def test_a_give_way_turn_of_180_breaks_the_ranking():
    r = prove_live(lattice=None, rules=DEFAULT_RULES.with_(give_way_turn=3, name="u-turn"), timeout=120)
    assert r.status == "counterexample" and r.obligations[0].counterexample is not None


@pytest.mark.slow
def test_tightest_bound_on_hex2_is_two():
    r = prove_live(lattice=parse_lattice("hex:2"), rules=DEFAULT_RULES, timeout=600)
    assert r.status == "proved" and r.bound == 2
    assert [v for _, v, _ in r.bound_queries] == ["sat", "sat", "unsat"]
    assert max(r.bound_witness.flown[k] - r.bound_witness.scenario.lattice.dist(p.origin, p.destination)
               for k, p in enumerate(r.bound_witness.scenario.configuration.plans)) == 2


def test_cli_refuses_three_aircraft_on_the_plane(capsys):
    # N >= 3 is BMC of a finite lattice's configurations (tests/test_proofs_methods.py)
    assert main(["--n", "3", "--unbounded"]) == 2
    err = capsys.readouterr().err.strip()
    assert "prove-live: error: --n 3 needs a finite lattice" in err and len(err.splitlines()) == 1
