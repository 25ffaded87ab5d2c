"""prove-safety's methods (issue 31): k-induction, PDR with an invariant certificate that a
second solver re-checks from files, BMC to the fuel horizon, auto, --delays, and prove-live
for three aircraft.  Small cases here (about 25 s by default and 35 s more with the slow
ones on a quiet moment; several times that under load); hex:2 N = 3 (minutes) is in
bench/bench_proofs.py and docs/proofs.md."""

from __future__ import annotations

import json

import pytest
import z3

from models.lattice import parse_lattice
from proofs.bmc import LANDING, bmc_horizon
from proofs.pdr import CertificateError, horn_system
from proofs.safety import PROVED, prove_safety
from proofs.solvers import check_smt2, is_installed
from resolvers.rules import DEFAULT_RULES

from checkers.api import check_safety
from checkers.cli.prove_live import main as live_main
from checkers.cli.prove_safety import main
from checkers.traces.format import load_trace, replay

HEX2 = parse_lattice("hex:2")
#: para:3x3 (9 vertices), plans of length >= 3: 76 configurations of 3 aircraft, all safe
#: (the explorer); small enough for BMC of every configuration and for a second solver to
#: re-check the whole unrolling.
SMALL = parse_lattice("para:3x3")
SMALL_ARGS = ["--lattice", "para:3x3", "--min-len", "3"]


@pytest.fixture(scope="module")
def pdr_certificate(tmp_path_factory):
    cert = tmp_path_factory.mktemp("pdr") / "cert"
    code = main(["--n", "2", "--method", "pdr", *SMALL_ARGS, "--certificate", str(cert), "--json"])
    return code, cert


def test_pdr_proves_two_aircraft_and_writes_three_self_contained_obligations(pdr_certificate, capsys):
    code, cert = pdr_certificate
    assert code == 0
    smt2 = sorted(p.name for p in cert.iterdir() if p.suffix == ".smt2")
    assert smt2 == ["pdr-n2-para_3x3-consecution.smt2", "pdr-n2-para_3x3-initiation.smt2",
                    "pdr-n2-para_3x3-safety.smt2"]
    # Only obligations end in .smt2; the rest has another suffix.
    assert sorted(p.name for p in cert.iterdir() if p.suffix != ".smt2") == ["README.txt", "invariant.txt"]
    for name in smt2:
        text = (cert / name).read_text()
        assert text.rstrip().endswith("(check-sat)") and "(declare-fun" in text  # self-contained
        assert check_smt2(text, solver="z3", timeout=120).verdict == "unsat", name


def test_the_pdr_certificate_rechecks_in_cvc5(pdr_certificate):
    if not is_installed("cvc5"):
        pytest.skip("cvc5 is not installed (pip install 'aam-verify[test]')")
    _, cert = pdr_certificate
    checked = 0
    for path in sorted(cert.glob("*.smt2")):
        assert check_smt2(path.read_text(), solver="cvc5", timeout=300).verdict == "unsat", path.name
        checked += 1
    assert checked == 3


def test_a_wrong_invariant_fails_its_obligations():
    # The certificate check is not vacuous: with "every state" as the invariant of three
    # aircraft on hex:2, safety is sat (the one-step claim fails for K = 3), and with
    # "no state" initiation is sat.
    from proofs.pdr import certificate

    system = horn_system(lattice=HEX2, rules=DEFAULT_RULES, n=3)
    verdicts = {}
    for label, inv in (("true", z3.BoolVal(True)), ("false", z3.BoolVal(False))):
        for ob in certificate(system, inv, inv, name=label, where="test"):
            s = z3.SolverFor("QF_BV")
            s.add(*ob.assertions)
            verdicts[ob.name] = str(s.check())
    assert verdicts == {"true-initiation": "unsat", "true-consecution": "unsat", "true-safety": "sat",
                        "false-initiation": "sat", "false-consecution": "unsat", "false-safety": "unsat"}
    assert issubclass(CertificateError, RuntimeError)


@pytest.mark.slow
def test_bmc_to_the_horizon_decides_every_configuration_and_writes_its_unrolling(tmp_path, capsys):
    # para:3x3, three aircraft, plans >= 3 edges: every one of the 76 configurations checked to
    # t = 8, no loss (the explorer agrees); the certificate is the unrolling from all of them.
    explorer = check_safety(3, lattice="para:3x3", min_len=3, fuel=8)
    assert explorer.configurations == 76 and explorer.outcomes["safe"] == 76
    cert = tmp_path / "cert"
    assert main(["--n", "3", "--method", "bmc", *SMALL_ARGS, "--fuel", "8", "--certificate", str(cert), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "proved" and doc["method_used"] == "bmc"
    assert doc["queries"][-1]["name"] == "BMC to t = 8 of 76 of 76 configurations, one query each"
    [path] = list(cert.glob("*.smt2"))
    assert path.name == "bmc-n3-para_3x3-to-t8.smt2"
    solvers = ["z3"] + (["cvc5"] if is_installed("cvc5") else [])
    for solver in solvers:
        assert check_smt2(path.read_text(), solver=solver, timeout=120).verdict == "unsat", solver
    assert len(solvers) >= 1


def test_bmc_to_the_horizon_finds_the_explorers_first_loss():
    # para:2x3 with plans >= 2 edges has losses at N = 3: BMC stops at the explorer's first.
    lattice = parse_lattice("para:2x3")
    explorer = check_safety(3, lattice="para:2x3", min_len=2, fuel=8)
    result = bmc_horizon(lattice=lattice, rules=DEFAULT_RULES, n=3, fuel=8, min_len=2)
    assert result.first is not None and result.first.kind == "loss_of_separation"
    assert result.first.configuration.index == explorer.first_violation and result.checked == explorer.first_violation + 1
    assert replay_run_is_loss(result.first.run)


def replay_run_is_loss(run) -> bool:
    return run.los is not None and run.outcome == "loss_of_separation"


def test_bmc_refutes_hex2_n4_with_the_explorers_first_loss(tmp_path, capsys):
    out = tmp_path / "loss.json"
    assert main(["--n", "4", "--method", "bmc", "--trace-out", str(out), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "refuted" and doc["configuration"] == 7961 and doc["method_used"] == "bmc"
    assert replay(load_trace(out)) == []


def test_auto_explains_each_step(capsys):
    assert main(["--n", "2"]) == 0
    out = capsys.readouterr().out
    assert "auto: k-induction first" in out and "k-induction: proved" in out
    assert out.splitlines()[-1].startswith("proved (kind): the one-step theorem holds for K = 2..2")


@pytest.mark.slow
def test_auto_goes_on_to_pdr_when_k_induction_is_unknown(monkeypatch):
    # k-induction left unknown (a stub of its result), auto tries PDR next, which proves N = 2.
    import proofs.safety as safety

    real = safety.prove_kind

    def unknown(**kw):
        from dataclasses import replace

        return replace(real(**kw), status=safety.UNKNOWN, reason="stubbed")

    monkeypatch.setattr(safety, "prove_kind", unknown)
    r = prove_safety(lattice=HEX2, rules=DEFAULT_RULES, n=2, method="auto")
    assert r.status == PROVED and r.engine == "pdr" and len(r.certificate) == 3
    assert [e.split(":")[0] for e in r.explanation] == ["auto", "k-induction", "PDR"]


def test_delays_refutation_is_check_safetys_canonical_witness_and_replays(tmp_path, capsys):
    out = tmp_path / "witness.json"
    assert main(["--n", "2", "--delays", "1", "--trace-out", str(out), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "refuted" and doc["delays"] == 1
    report = check_safety(2, delays=1)
    first = next(r for r in report.records() if r["witness"]["loss_of_separation"] is not None)
    assert doc["configuration"] == first["index"] == 0
    assert doc["schedule"] == first["witness"]["loss_of_separation"] == [[0, 1]]
    trace = load_trace(out)
    assert trace.document["disturbance"] == {"kind": "delay", "schedule": [[0, 1]]}
    assert replay(trace) == []


def test_the_most_delay_robust_table_loses_separation_at_n3_undisturbed(tmp_path, capsys):
    # docs/design.md: r-b20e1310 (no following) loses separation in 42 configurations at N = 3;
    # prove-safety refutes it with the explorer's first.
    rules = "docs/design-robustness/most-robust.toml"
    out = tmp_path / "loss.json"
    assert main(["--n", "3", "--rules", rules, "--trace-out", str(out), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    explorer = check_safety(3, rules=rules)
    assert explorer.outcomes["loss_of_separation"] == 42
    assert doc["configuration"] == explorer.first_violation == 533
    assert replay(load_trace(out)) == []


@pytest.mark.slow
def test_prove_live_three_aircraft_by_bmc_to_the_horizon(tmp_path, capsys):
    smt = tmp_path / "smt"
    assert live_main(["--n", "3", *SMALL_ARGS, "--fuel", "8", "--smt2", str(smt), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "proved" and [o["name"] for o in doc["obligations"]] == ["landing"]
    [path] = list(smt.iterdir())
    assert check_smt2(path.read_text(), solver="z3", timeout=120).verdict == "unsat"


def test_prove_live_finds_a_fuel_emergency_when_fuel_is_short(tmp_path, capsys):
    out = tmp_path / "fuel.json"
    # fuel 3 with plans of exactly 3 edges: the first configuration where someone gives way
    # (the explorer's first fuel emergency at that fuel) is reported and replays.
    explorer = check_safety(3, lattice="para:3x3", min_len=3, fuel=3)
    code = live_main(["--n", "3", *SMALL_ARGS, "--fuel", "3", "--trace-out", str(out)])
    assert code == 1
    assert "fuel emergency at t = 3" in capsys.readouterr().out
    assert replay(load_trace(out)) == []
    result = bmc_horizon(lattice=SMALL, rules=DEFAULT_RULES, n=3, fuel=3, min_len=3, claim=LANDING)
    assert result.first is not None and result.first.run.outcome == "fuel_emergency"
    assert result.first.configuration.index == explorer.first_violation


@pytest.mark.parametrize("argv, message", [
    (["--method", "magic"], "--method: unknown method 'magic' (choose from auto, kind, pdr, bmc)"),
    (["--method", "pdr", "--unbounded"], "--method pdr needs a finite lattice"),
    (["--method", "bmc", "--unbounded"], "--method bmc needs a finite lattice"),
    (["--delays", "1", "--method", "kind"], "--delays is decided by bounded model checking"),
    (["--delays", "1", "--unbounded"], "--delays needs a finite lattice"),
    (["--certificate", "/proc/version/cert"], "cannot write into --certificate /proc/version/cert"),
])
def test_bad_input_is_one_line_exit_2(argv, message, capsys):
    assert main(["--n", "2"] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_certificate_on_an_existing_file_changes_nothing(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["--n", "2", "--certificate", str(blocker)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    assert blocker.read_text() == "x"


def test_lookahead_two_is_refused_with_the_reason(tmp_path, capsys):
    rules = tmp_path / "la2.toml"
    rules.write_text('name = "la2"\nlookahead = 2\n')
    assert main(["--n", "2", "--rules", str(rules)]) == 2
    err = capsys.readouterr().err.strip()
    assert "covers lookahead = 1 only" in err and len(err.splitlines()) == 1
