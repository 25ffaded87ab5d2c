"""The compiled kernel under disturbances (SPEC §10) against the reference, models.disturbance.

Delays: the kernel's canonical witnesses equal :func:`models.disturbance.canonical_witnesses`
configuration by configuration (every N = 2 configuration at K = 1 and 2, seeded N = 3
samples, both kernel resolvers, a rules file variant at a fuel where delays cause fuel
emergencies).  Non-compliance: the outcome per aircraft equals :func:`models.disturbance.fly`
with that aircraft non-compliant.  The hand-checked figures of SPEC §10 are asserted.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("numba")

from models.disturbance import Delays, NonCompliance, fly  # noqa: E402
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE  # noqa: E402
from models.errors import OptionError  # noqa: E402
from models.lattice import hex_lattice, parse_lattice  # noqa: E402
from models.state import Scenario  # noqa: E402
from models.traffic import ConfigurationSpace  # noqa: E402
from resolvers.implicit import ImplicitResolver  # noqa: E402
from resolvers.registry import make_resolver  # noqa: E402
from resolvers.rules import DEFAULT_RULES, load_rules  # noqa: E402

from checkers.explore import kernel  # noqa: E402
from checkers.explore.kernel.disturbance import (  # noqa: E402
    kernel_robustness,
    refuses_disturbance,
    robust_results,
    robust_summary,
)

from .helpers import reference_witnesses  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ALL_GIVE_WAY = load_rules(ROOT / "docs" / "traces" / "rules-all-give-way.toml")
HEX2 = hex_lattice(2)
N2 = ConfigurationSpace(HEX2, 2)
N3 = ConfigurationSpace(HEX2, 3)


def _reference_witnesses(space, resolver, index, *, fuel, budget):
    sc = Scenario.of(space.lattice, space.unrank(index))
    return reference_witnesses(sc, resolver.policy(sc), fuel=fuel, budget=budget)


def _compare_delays(space, resolver, indices, *, fuel=20, budget=1, workers=1):
    """Kernel and reference witnesses of ``indices``; returns the reference witnesses compared."""
    indices = list(indices)
    got = list(robust_results(space, resolver, fuel=fuel, disturbance=Delays(budget), indices=indices,
                              workers=workers))
    assert [r.index for r in got] == indices
    out = []
    for g in got:
        ref = _reference_witnesses(space, resolver, g.index, fuel=fuel, budget=budget)
        assert g.witnesses == ref, f"configuration {g.index}, K = {budget}"
        assert g.noncompliant is None
        out.append(ref)
    return out


def _sizes(witnesses):
    """(kind, size) for every witness found: which branches of the search were exercised."""
    seen = set()
    for w in witnesses:
        if w.loss_of_separation is not None:
            seen.add(("los", len(w.loss_of_separation)))
        if w.fuel_emergency is not None:
            seen.add(("fe", len(w.fuel_emergency)))
    return seen


def test_n2_one_delay_every_configuration_and_the_spec_figures():
    refs = _compare_delays(N2, ImplicitResolver(), range(len(N2)))
    assert len(refs) == 1050
    assert sum(w.loss_of_separation is not None for w in refs) == 525
    assert sum(w.fuel_emergency is not None for w in refs) == 0
    assert refs[0].loss_of_separation == ((0, 1),)
    s = robust_summary(N2, ImplicitResolver(), fuel=20, disturbance=Delays(1), workers=1)
    assert s.as_dict() == {"configurations": 1050, "loss_of_separation": 525, "fuel_emergency": 0, "robust": 525}
    assert s.witness_sizes == {LOSS_OF_SEPARATION: [0, 525], FUEL_EMERGENCY: [0, 0]}
    assert s.first_violation == 0 and s.first[LOSS_OF_SEPARATION][:2] == [0, 1]


def test_n2_two_delays_every_configuration():
    refs = _compare_delays(N2, ImplicitResolver(), range(len(N2)), budget=2, workers=2)
    assert len(refs) == 1050
    # every configuration with a one-delay witness keeps it; two delays break more
    assert sum(w.loss_of_separation is not None and len(w.loss_of_separation) == 1 for w in refs) == 525
    assert ("los", 2) in _sizes(refs)


def test_n3_seeded_samples_one_and_two_delays():
    refs = _compare_delays(N3, ImplicitResolver(), N3.sample_indices(300, seed=19))
    assert len(refs) == 300 and ("los", 1) in _sizes(refs)
    refs = _compare_delays(N3, ImplicitResolver(), N3.sample_indices(80, seed=20), budget=2, workers=2)
    assert len(refs) == 80 and {("los", 1), ("los", 2)} <= _sizes(refs)


@pytest.mark.parametrize("name", ["collaborative", "collaborative-greedy"])
def test_collaborative_rounds_under_delays(name):
    resolver = make_resolver(name)
    refs = _compare_delays(N2, resolver, range(0, len(N2), 3))
    assert len(refs) == 350 and ("los", 1) in _sizes(refs)
    refs = _compare_delays(N3, resolver, N3.sample_indices(40, seed=21), budget=2)
    assert len(refs) == 40


def test_rules_file_variant_with_fuel_emergencies_under_delays():
    # At fuel 6 a delay makes runs late: fuel-emergency witnesses of sizes 0, 1 and 2, found
    # independently of the LoS witnesses (some configurations have both).
    resolver = ImplicitResolver(rules=ALL_GIVE_WAY)
    refs = _compare_delays(N2, resolver, range(0, len(N2), 2), fuel=6, budget=2)
    refs += _compare_delays(N3, resolver, N3.sample_indices(60, seed=22), fuel=6, budget=2)
    assert len(refs) == 525 + 60
    assert {("fe", 0), ("fe", 1), ("fe", 2), ("los", 1)} <= _sizes(refs)
    assert any(w.loss_of_separation is not None and w.fuel_emergency is not None for w in refs)


def test_a_para_lattice_under_delays_and_non_compliance():
    space = ConfigurationSpace(parse_lattice("para:5x4"), 3, min_len=3)
    resolver = ImplicitResolver(rules=ALL_GIVE_WAY)
    indices = space.sample_indices(60, seed=27)
    refs = _compare_delays(space, resolver, indices, fuel=8, budget=2)
    assert len(refs) == 60 and ("los", 1) in _sizes(refs)
    got = list(robust_results(space, resolver, fuel=8, disturbance=NonCompliance(None), indices=indices))
    for g in got:
        sc = Scenario.of(space.lattice, space.unrank(g.index))
        assert g.noncompliant == tuple(fly(sc, resolver.policy(sc), fuel=8, noncompliant=i).outcome
                                       for i in range(3)), g.index
    assert len(got) == 60


def test_three_delays_general_budget():
    resolver = ImplicitResolver(rules=ALL_GIVE_WAY)
    refs = _compare_delays(N2, resolver, N2.sample_indices(25, seed=23), fuel=6, budget=3)
    assert len(refs) == 25
    assert {("fe", 3), ("los", 3)} & _sizes(refs), _sizes(refs)


@pytest.mark.parametrize("name", ["implicit", "collaborative"])
def test_noncompliance_every_n2_configuration_and_aircraft(name):
    resolver = make_resolver(name)
    got = list(robust_results(N2, resolver, fuel=20, disturbance=NonCompliance(None), workers=2))
    assert len(got) == 1050
    for g in got:
        sc = Scenario.of(HEX2, N2.unrank(g.index))
        policy = resolver.policy(sc)
        assert g.noncompliant == tuple(fly(sc, policy, fuel=20, noncompliant=i).outcome for i in range(2)), g.index
    if name == "implicit":
        s = robust_summary(N2, resolver, fuel=20, disturbance=NonCompliance(None))
        assert s.by_aircraft == [[187, 0], [246, 0]]
        assert (s.loss_of_separation, s.fuel_emergency, s.robust) == (432, 0, 618)


def test_noncompliance_of_one_given_aircraft_and_on_n3():
    resolver = ImplicitResolver(rules=ALL_GIVE_WAY)
    indices = N3.sample_indices(150, seed=24)
    got = list(robust_results(N3, resolver, fuel=8, disturbance=NonCompliance(2), indices=indices))
    outcomes = set()
    for g in got:
        sc = Scenario.of(HEX2, N3.unrank(g.index))
        assert g.noncompliant[:2] == (None, None)
        ref = fly(sc, resolver.policy(sc), fuel=8, noncompliant=2).outcome
        assert g.noncompliant[2] == ref, g.index
        outcomes.add(ref)
    assert len(got) == 150 and {SAFE, LOSS_OF_SEPARATION} <= outcomes
    s = robust_summary(N3, resolver, fuel=8, disturbance=NonCompliance(2), indices=indices)
    assert len(s.by_aircraft) == 1
    assert s.by_aircraft[0][0] == s.loss_of_separation == sum(g.noncompliant[2] == LOSS_OF_SEPARATION for g in got)


def test_summary_is_the_tally_of_the_results_whatever_the_chunks_and_threads():
    resolver = ImplicitResolver()
    indices = N3.sample_indices(700, seed=25)
    got = list(kernel_robustness(N3, indices, resolver, 20, Delays(1)))
    want = (len(got), sum(g.loss_of_separation for g in got), sum(g.fuel_emergency for g in got),
            sum(g.robust for g in got))
    assert want[0] == 700 and want[1] > 0
    for chunk, workers in ((64, 1), (300, 2), (1 << 15, 2)):
        s = robust_summary(N3, resolver, fuel=20, disturbance=Delays(1), indices=indices, chunk=chunk,
                           workers=workers)
        assert (s.configurations, s.loss_of_separation, s.fuel_emergency, s.robust) == want
        assert s.first_violation == next(g.index for g in got if not g.robust)


def test_refusals_name_the_reason():
    assert refuses_disturbance(NonCompliance(2), n=2) == "non-compliant aircraft 2 is not one of the 2 aircraft"
    assert refuses_disturbance(Delays(1), n=2) is None
    with pytest.raises(OptionError, match="not one of the 2 aircraft"):
        list(robust_results(N2, ImplicitResolver(), fuel=20, disturbance=NonCompliance(3)))
    with pytest.raises(OptionError, match="implicit and collaborative"):
        list(robust_results(N2, make_resolver("collaborative-dynamic"), fuel=20, disturbance=Delays(1)))
    assert kernel.refuses(resolver=ImplicitResolver(rules=DEFAULT_RULES), lattice=HEX2, n=2) is None


def test_ctrl_c_ends_the_run_after_the_chunk_in_flight(monkeypatch):
    from checkers.engines._kernel_disturbance import run_disturbed
    from checkers.engines.base import Request
    from checkers.explore.kernel import disturbance as kd

    real, calls = kd._fly_parallel, []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(kd, "_fly_parallel", interrupted)
    s = robust_summary(N3, ImplicitResolver(), fuel=20, disturbance=Delays(1), chunk=1000, workers=1)
    assert not s.complete and s.configurations == 2000 and len(calls) == 3
    monkeypatch.setattr(kd, "_fly_parallel", real)
    # interrupted during the undisturbed pass: the worst case is not started
    monkeypatch.setattr(kernel, "summarise", lambda *a, **k: kernel.KernelSummary(kernel.Tally(HEX2), complete=False))
    report = run_disturbed(Request(space=N3, resolver=ImplicitResolver(), fuel=20, disturbance=Delays(1)))
    assert not report.complete and report.stats["robustness"]["configurations"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["collaborative", "collaborative-greedy"])
def test_collaborative_every_n2_configuration_two_delays(name):
    refs = _compare_delays(N2, make_resolver(name), range(len(N2)), budget=2, workers=2)
    assert len(refs) == 1050


@pytest.mark.slow
def test_n3_large_samples_two_delays():
    for name in ("implicit", "collaborative"):
        refs = _compare_delays(N3, make_resolver(name), N3.sample_indices(600, seed=26), budget=2, workers=2)
        assert len(refs) == 600
