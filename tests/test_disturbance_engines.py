"""The spin and smt engines answer a request's disturbance (SPEC §10) with the reference's figures.

Engine by engine through :class:`Request` with its ``disturbance``; the command line
(check-safety --engine spin|smt --delays/--noncompliant) at the end.
"""

from __future__ import annotations

import pytest

from models.disturbance import Delays, NonCompliance, canonical_witnesses, fly
from models.dynamics import LOSS_OF_SEPARATION
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver

from checkers.engines.base import HOLDS, VIOLATION, Request, engine_named
from checkers.explore.spin.runner import spin_unavailable

HEX2 = parse_lattice("hex:2")
SPACE2 = ConfigurationSpace(HEX2, 2, min_len=4)


def _request(disturbance, indices=None, **kw) -> Request:
    return Request(space=SPACE2, resolver=ImplicitResolver(), fuel=20, indices=indices,
                            disturbance=disturbance, **kw)


@pytest.mark.skipif(spin_unavailable() is not None, reason=f"{spin_unavailable()}")
def test_spin_engine_one_delay_figures_witnesses_and_trace():
    engine = engine_named("spin")
    assert {"delay", "noncompliant"} <= engine.disturbances
    request = _request(Delays(1), max_violations=2)
    assert engine.refusal(request) is None
    report = engine.run(request)
    assert report.verdict == VIOLATION and report.first_violation == 0
    assert report.stats["robustness"] == {"configurations": 1050, "loss_of_separation": 525, "fuel_emergency": 0,
                                          "robust": 525}
    assert report.stats["disturbance"] == {"kind": "delay", "budget": 1}
    (first, second) = report.witnesses[LOSS_OF_SEPARATION]
    assert (first.index, first.witnesses.loss_of_separation) == (0, ((0, 1),))
    (trace,) = report.traces
    assert trace.document["disturbance"]["kind"] == "delay" and trace.kind == LOSS_OF_SEPARATION


def test_smt_engine_agrees_with_the_reference_on_a_sample():
    engine = engine_named("smt")
    indices = [0, 3, 8, 15, 43, 57]
    resolver = ImplicitResolver()
    want_delay, want_nc, by = 0, 0, [0, 0]
    for i in indices:
        sc = Scenario.of(HEX2, SPACE2.unrank(i))
        want_delay += not canonical_witnesses(sc, resolver.policy(sc), fuel=20, budget=1).robust
        outcomes = [fly(sc, resolver.policy(sc), fuel=20, noncompliant=k).outcome for k in range(2)]
        want_nc += LOSS_OF_SEPARATION in outcomes
        by = [b + (o == LOSS_OF_SEPARATION) for b, o in zip(by, outcomes)]
    assert (want_delay, want_nc, by) == (4, 2, [1, 1])  # delays break 0, 8, 15, 43; non-compliance 8 and 43
    report = engine.run(_request(Delays(1), indices))
    r = report.stats["robustness"]
    assert (r["configurations"], r["loss_of_separation"], r["robust"]) == (6, want_delay, 6 - want_delay)
    assert report.verdict == VIOLATION and report.first_violation == 0
    assert report.witnesses[LOSS_OF_SEPARATION][0].witnesses.loss_of_separation == ((0, 1),)  # canonical
    report = engine.run(_request(NonCompliance(None), indices))
    r = report.stats["robustness"]
    assert r["loss_of_separation"] == want_nc and [x[LOSS_OF_SEPARATION] for x in r["by_aircraft"]] == by
    report = engine.run(_request(NonCompliance(None), [3, 57]))
    assert report.verdict == HOLDS and report.stats["robustness"]["robust"] == 2


def test_smt_engine_refuses_a_depth_under_a_disturbance():
    engine = engine_named("smt")
    reason = engine.refusal(_request(Delays(1), options={"depth": 5}))
    assert reason is not None and "unrolls every run to the fuel" in reason


@pytest.mark.skipif(spin_unavailable() is not None, reason=f"{spin_unavailable()}")
def test_check_safety_engine_spin_delays_figures_and_a_trace_that_replays(tmp_path, capsys):
    import json

    from checkers.cli.check_safety import main as check_safety
    from checkers.cli.check_trace import main as check_trace

    out = tmp_path / "traces"
    code = check_safety(["--n", "2", "--engine", "spin", "--delays", "1", "--json", "--traces", str(out),
                         "--no-progress"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1
    assert summary["robustness"] == {"configurations": 1050, "loss_of_separation": 525, "fuel_emergency": 0,
                                     "robust": 525}
    assert summary["first_violation"] == 0
    spin_trace = out / "loss_of_separation-00000000.json"  # SPIN's own trail, re-flown
    assert json.loads(spin_trace.read_text())["disturbance"] == {"kind": "delay", "schedule": [[0, 1]]}
    assert check_trace([str(spin_trace)]) == 0


@pytest.mark.slow  # ~30 s: Z3 per configuration; the sample agreement of the smt engine stays in the default suite
def test_check_safety_engine_smt_noncompliance_on_a_sample(capsys):
    import json

    from checkers.cli.check_safety import main as check_safety

    code = check_safety(["--n", "2", "--engine", "smt", "--noncompliant", "any", "--sample", "6", "--seed", "1",
                         "--json", "--no-progress"])
    summary = json.loads(capsys.readouterr().out)
    r = summary["robustness"]
    assert r["configurations"] == 6 and len(r["by_aircraft"]) == 2
    # The same sample through the branching explorer (the default engine): the same figures.
    check_safety(["--n", "2", "--noncompliant", "any", "--sample", "6", "--seed", "1", "--json", "--no-progress"])
    assert json.loads(capsys.readouterr().out)["robustness"] == r
    assert code == (1 if r["robust"] < 6 else 0)
