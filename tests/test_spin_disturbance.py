"""SPIN with disturbances (SPEC §10) and the "no following" option (SPEC §5), against the reference.

The Promela model's nondeterministic delays (a budget counter and a delay choice per
airborne aircraft per step) and non-compliant aircraft must find a violation in exactly
the configurations where :mod:`models.disturbance` finds a witness; a trail must replay
through :func:`models.disturbance.fly`.  Each SPIN test compiles one verifier (1-3 s).
"""

from __future__ import annotations

import dataclasses

import pytest

from models.disturbance import Delays, NonCompliance, fly
from models.dynamics import LOSS_OF_SEPARATION
from models.errors import OptionError
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES

from checkers.explore.spin.promela import promela_model
from checkers.explore.spin.runner import SAFETY, every_run, run_check, spin_unavailable, violating_configurations
from checkers.explore.spin.trail import (
    TrailMismatch,
    compare_runs,
    disturbed_run_from_trail,
    disturbed_trail_to_trace,
    parse_runs,
    parse_trail,
)

from .helpers import reference_witnesses

HEX2 = parse_lattice("hex:2")
SPACE2 = ConfigurationSpace(HEX2, 2, min_len=4)
NO_FOLLOWING = DEFAULT_RULES.with_(following="give_way", name="no-following")

needs_spin = pytest.mark.skipif(spin_unavailable() is not None, reason=f"{spin_unavailable()}")


def _plans(conf) -> tuple[tuple[int, int], ...]:
    return tuple((p.origin, p.destination) for p in conf.plans)


def _reference_delays(rules, budget: int = 1) -> tuple[set, set, int]:
    los, fe, checked = set(), set(), 0
    resolver = ImplicitResolver(rules=rules)
    for conf in SPACE2:
        sc = Scenario.of(HEX2, conf)
        w = reference_witnesses(sc, resolver.policy(sc), fuel=20, budget=budget)
        if w.loss_of_separation is not None:
            los.add(_plans(conf))
        if w.fuel_emergency is not None:
            fe.add(_plans(conf))
        checked += 1
    return los, fe, checked


def _spin(rules, disturbance, tmp_path):
    model = promela_model(lattice=HEX2, n=2, rules=rules, fuel=20, disturbance=disturbance)
    found, stats = violating_configurations(model, workdir=tmp_path)
    assert stats.exhaustive and stats.complete
    return found


@needs_spin
def test_spin_finds_a_loss_exactly_where_the_reference_has_a_one_delay_witness(tmp_path):
    los, fe, checked = _reference_delays(DEFAULT_RULES)
    assert checked == 1050 and len(los) == 525 and fe == set()
    found = _spin(DEFAULT_RULES, Delays(1), tmp_path)
    assert found["loss_of_separation"] == los
    assert found["fuel_emergency"] == set()


@needs_spin
def test_spin_noncompliance_equals_the_reference(tmp_path):
    resolver = ImplicitResolver(rules=DEFAULT_RULES)
    by_aircraft: list[set] = [set(), set()]
    for conf in SPACE2:
        sc = Scenario.of(HEX2, conf)
        for i in range(2):
            if fly(sc, resolver.policy(sc), fuel=20, noncompliant=i).outcome == LOSS_OF_SEPARATION:
                by_aircraft[i].add(_plans(conf))
    assert [len(s) for s in by_aircraft] == [187, 246]
    found = _spin(DEFAULT_RULES, NonCompliance(None), tmp_path / "any")
    assert found["loss_of_separation"] == by_aircraft[0] | by_aircraft[1]
    assert len(found["loss_of_separation"]) == 432 and found["fuel_emergency"] == set()
    found = _spin(DEFAULT_RULES, NonCompliance(1), tmp_path / "one")
    assert found["loss_of_separation"] == by_aircraft[1]


@needs_spin
def test_no_following_under_one_delay_spin_equals_the_reference(tmp_path):
    los, fe, checked = _reference_delays(NO_FOLLOWING)
    assert checked == 1050 and len(los) == 27 and fe == set()
    found = _spin(NO_FOLLOWING, Delays(1), tmp_path)
    assert found["loss_of_separation"] == los and found["fuel_emergency"] == set()


@needs_spin
def test_a_delay_trail_replays_through_the_reference_and_becomes_a_witness_trace(tmp_path):
    model = promela_model(lattice=HEX2, n=2, rules=DEFAULT_RULES, fuel=20, disturbance=Delays(1))
    result = run_check(model, check=SAFETY, workdir=tmp_path)
    assert result.error is not None and "!(lost)" in result.error
    trail = parse_trail(result.trail_output)
    assert 1 <= len(trail.schedule) <= 1 and trail.noncompliant is None
    doc = disturbed_trail_to_trace(trail, lattice=HEX2, space=SPACE2, rules=DEFAULT_RULES, fuel=20, min_len=4,
                                   error=result.error)
    assert doc["disturbance"] == {"kind": "delay", "schedule": [list(d) for d in trail.schedule]}
    assert doc["violation"]["kind"] == LOSS_OF_SEPARATION
    # The reference flies the trail's configuration under the trail's schedule into the same loss.
    sc = Scenario.of(HEX2, SPACE2.unrank(doc["index"]))
    run = fly(sc, ImplicitResolver().policy(sc), fuel=20, schedule=doc["disturbance"]["schedule"])
    assert run.outcome == LOSS_OF_SEPARATION and run.los.t == doc["violation"]["t"]
    # A tampered schedule (another aircraft delayed) is refused.
    (t, i), = trail.schedule
    bad = dataclasses.replace(trail, schedule=((t, 1 - i),))
    with pytest.raises(TrailMismatch):
        disturbed_run_from_trail(bad, lattice=HEX2, space=SPACE2, rules=DEFAULT_RULES, fuel=20, error=result.error)


@needs_spin
def test_a_noncompliance_trail_replays(tmp_path):
    model = promela_model(lattice=HEX2, n=2, rules=DEFAULT_RULES, fuel=20, disturbance=NonCompliance(None))
    result = run_check(model, check=SAFETY, workdir=tmp_path)
    trail = parse_trail(result.trail_output)
    assert trail.noncompliant in (0, 1) and trail.schedule == ()
    doc = disturbed_trail_to_trace(trail, lattice=HEX2, space=SPACE2, rules=DEFAULT_RULES, fuel=20, min_len=4,
                                   error=result.error)
    assert doc["disturbance"] == {"kind": "noncompliant", "aircraft": trail.noncompliant}
    sc = Scenario.of(HEX2, SPACE2.unrank(doc["index"]))
    assert fly(sc, ImplicitResolver().policy(sc), fuel=20, noncompliant=trail.noncompliant).outcome == LOSS_OF_SEPARATION


@needs_spin
def test_no_following_promela_step_equals_python_state_by_state(tmp_path):
    space = ConfigurationSpace(HEX2, 3, min_len=4)
    indices = list(range(0, len(space), 97))
    model = promela_model(lattice=HEX2, n=3, rules=NO_FOLLOWING, fuel=20, indices=indices)
    text, _ = every_run(model, workdir=tmp_path)
    runs = parse_runs(text)
    configurations, states, differences = compare_runs(runs, lattice=HEX2, space=space, rules=NO_FOLLOWING)
    assert differences == []
    assert configurations == len(indices) == 143 and states > 700


def test_disturbed_model_refuses_what_it_cannot_hold():
    with pytest.raises(OptionError, match="not one of the 2 aircraft"):
        promela_model(lattice=HEX2, n=2, rules=DEFAULT_RULES, fuel=20, disturbance=NonCompliance(2))
    text = promela_model(lattice=HEX2, n=2, rules=DEFAULT_RULES, fuel=20, disturbance=Delays(2)).text
    assert "#define DELAYS" in text and "#define BUDGET 2" in text
    assert "#define DELAYS" not in promela_model(lattice=HEX2, n=2, rules=DEFAULT_RULES, fuel=20).text


@needs_spin
def test_spin_robustness_figures_and_witnesses(tmp_path):
    from checkers.explore.spin.disturbed import first_witnesses, spin_robustness

    r = spin_robustness(space=SPACE2, rules=DEFAULT_RULES, fuel=20, disturbance=Delays(1), indices=None,
                        workdir=tmp_path)
    assert r.robustness() == {"configurations": 1050, "loss_of_separation": 525, "fuel_emergency": 0, "robust": 525}
    assert r.problems == [] and r.trace["disturbance"]["kind"] == "delay"
    assert len(r.trace["disturbance"]["schedule"]) == 1
    witnesses = first_witnesses(space=SPACE2, rules=DEFAULT_RULES, fuel=20, disturbance=Delays(1), indices=r.indices,
                                limit=2)
    assert [w.index for w in witnesses["loss_of_separation"]] == r.indices["loss_of_separation"][:2] == [0, 1]
    assert witnesses["loss_of_separation"][0].witnesses.loss_of_separation == ((0, 1),)


@pytest.mark.slow
@needs_spin
def test_spin_n3_one_delay_equals_the_reference(tmp_path):
    # Whole N = 3 space (13,840): SPIN's violating set against the reference, configuration by configuration.
    space = ConfigurationSpace(HEX2, 3, min_len=4)
    model = promela_model(lattice=HEX2, n=3, rules=DEFAULT_RULES, fuel=20, disturbance=Delays(1))
    found, _ = violating_configurations(model, workdir=tmp_path)
    resolver = ImplicitResolver()
    want = set()
    for conf in space:
        sc = Scenario.of(HEX2, conf)
        if reference_witnesses(sc, resolver.policy(sc), fuel=20, budget=1).loss_of_separation is not None:
            want.add(_plans(conf))
    assert found["loss_of_separation"] == want and len(want) == 12_189 and found["fuel_emergency"] == set()
