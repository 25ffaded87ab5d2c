"""Every proof obligation re-checked from its SMT-LIB 2 text by every installed solver
(z3 and cvc5), in the manner of pySMT: same verdict as the proof; a solver that is not
installed is skipped by name."""

import pytest

from models.lattice import parse_lattice
from proofs.liveness import prove_live
from proofs.smtlib import to_smt2
from proofs.solvers import SOLVERS, check_smt2, is_installed
from proofs.step import prove_step
from resolvers.rules import DEFAULT_RULES

HEX2 = parse_lattice("hex:2")


def _solver(name):
    return pytest.param(name, marks=pytest.mark.skipif(not is_installed(name), reason=f"solver {name} not installed"))


SOLVER_PARAMS = [_solver(name) for name in SOLVERS]


@pytest.fixture(scope="module")
def obligations():
    obs = [
        prove_step(lattice=HEX2, rules=DEFAULT_RULES, n=2, timeout=120).obligation,
        prove_step(lattice=HEX2, rules=DEFAULT_RULES, n=3, timeout=120).obligation,
        prove_step(lattice=None, rules=DEFAULT_RULES, n=2, timeout=120).obligation,
        *prove_live(lattice=None, rules=DEFAULT_RULES, timeout=120).smt,
    ]
    assert [o.expected for o in obs] == ["unsat", "sat", "unsat", "unsat", "unsat"]
    return obs


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVER_PARAMS)
def test_plane_obligations_have_the_same_verdict_from_their_smt2(solver, obligations):
    # Measured 23:05 on the shared machine: cvc5 1.4.2 did NOT confirm these within 120 s
    # each (failed); z3 re-reads and re-decides them. Open finding, see docs/proofs.md.
    checked = 0
    for ob in obligations:
        if "plane" not in ob.name:
            continue
        text = to_smt2(ob)
        assert check_smt2(text, solver=solver, timeout=120).verdict == ob.expected, ob.name
        checked += 1
    assert checked == 3


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVER_PARAMS)
def test_every_obligation_has_the_same_verdict_from_its_smt2(solver, obligations):
    # Measured: cvc5 1.4.2 answered unknown after 300 s on the bit-vector hex:2 step
    # obligation (z3: about a second), so this is slow and may fail on cvc5: a finding.
    checked = 0
    for ob in obligations:
        text = to_smt2(ob)
        assert text.startswith("; aam-verify proof obligation") and "(check-sat)" in text
        assert check_smt2(text, solver=solver, timeout=300).verdict == ob.expected, ob.name
        checked += 1
    assert checked == 5
