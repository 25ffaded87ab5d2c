"""Proof obligations re-checked from their SMT-LIB 2 text by every installed solver (z3
and cvc5), in the manner of pySMT: the same verdict as the proof; a solver that is not
installed is skipped by name.

The re-checked set is stated, not implied: ``RECHECKED`` names every obligation whose
verdict each solver must reproduce (six: the one-step theorem for K = 2 on hex:2, K = 2
and K = 3 on the plane, the K = 3 counterexample on hex:2, and both liveness ranking
obligations on the plane).  Obligations cvc5 1.4.2 does not decide within the bound are
listed in docs/proofs.md ("Second solver") and are not in this set.
"""

import pytest

from models.lattice import parse_lattice
from proofs.liveness import prove_live
from proofs.smtlib import logic_of, to_smt2
from proofs.solvers import SOLVERS, check_smt2, is_installed
from proofs.step import prove_step
from resolvers.rules import DEFAULT_RULES

HEX2 = parse_lattice("hex:2")

#: name -> z3's verdict, every obligation re-checked by every installed solver.
RECHECKED = {
    "step-n2-hex:2": "unsat",
    "step-n3-hex:2": "sat",
    "step-n2-unbounded plane": "unsat",
    "step-n3-unbounded plane": "unsat",
    "live-rank-unbounded plane": "unsat",
    "live-single-unbounded plane": "unsat",
}


def _solver(name):
    return pytest.param(name, marks=pytest.mark.skipif(not is_installed(name), reason=f"solver {name} not installed"))


SOLVER_PARAMS = [_solver(name) for name in SOLVERS]


@pytest.fixture(scope="module")
def live_plane():
    return {o.name: o for o in prove_live(lattice=None, rules=DEFAULT_RULES, timeout=120).smt}


@pytest.fixture(scope="module")
def obligations(live_plane):
    obs = {o.name: o for o in (
        prove_step(lattice=HEX2, rules=DEFAULT_RULES, n=2, timeout=120).obligation,
        prove_step(lattice=HEX2, rules=DEFAULT_RULES, n=3, timeout=120).obligation,
        prove_step(lattice=None, rules=DEFAULT_RULES, n=2, timeout=120).obligation,
        prove_step(lattice=None, rules=DEFAULT_RULES, n=3, timeout=600).obligation,
    )}
    obs.update(live_plane)
    assert {name: o.expected for name, o in obs.items()} == RECHECKED
    return obs


def test_obligations_declare_a_precise_logic(live_plane):
    # Bit-vectors on a finite lattice, linear integers on the plane; never "ALL" (cvc5 is
    # ~9x slower on the plane's K = 2 step under ALL).
    step = prove_step(lattice=HEX2, rules=DEFAULT_RULES, n=2, timeout=120).obligation
    texts = {"QF_BV": to_smt2(step), "QF_LIA": to_smt2(live_plane["live-single-unbounded plane"])}
    for logic, text in texts.items():
        assert f"(set-logic {logic})" in text and "(set-logic ALL)" not in text
        assert text.startswith("; aam-verify proof obligation") and text.count("(check-sat)") == 1
    assert logic_of(step) == "QF_BV" and logic_of(live_plane["live-rank-unbounded plane"]) == "QF_LIA"


@pytest.mark.parametrize("solver", SOLVER_PARAMS)
def test_the_single_aircraft_obligation_is_rechecked_quickly(solver, live_plane):
    # The cheapest obligation (cvc5: about 2 s) in the default run; the rest are slow.
    ob = live_plane["live-single-unbounded plane"]
    assert check_smt2(to_smt2(ob), solver=solver, timeout=60).verdict == ob.expected == "unsat"


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVER_PARAMS)
def test_every_rechecked_obligation_has_the_same_verdict_from_its_smt2(solver, obligations):
    checked = []
    for name, ob in obligations.items():
        answer = check_smt2(to_smt2(ob), solver=solver, timeout=180)
        assert answer.verdict == ob.expected, (name, answer)
        checked.append(name)
    assert sorted(checked) == sorted(RECHECKED) and len(checked) == 6
