"""Holds (SPEC §11) in the Promela model: the SPIN step against the Python step, state by state,
and SPIN's count of violating configurations against the kernel's, at N = 3 on hex:2.

Runs SPIN (the Debian package ``spin``) and skips cleanly where it is missing.
"""

from __future__ import annotations

import pytest

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.rules import DEFAULT_RULES

from checkers.explore.spin.promela import promela_model
from checkers.explore.spin.runner import SAFETY, every_run, run_check, spin_unavailable
from checkers.explore.spin.trail import compare_runs, parse_runs

needs_spin = pytest.mark.skipif(spin_unavailable() is not None, reason=f"{spin_unavailable()}")
HEX2 = parse_lattice("hex:2")
N3 = ConfigurationSpace(HEX2, 3)
FALLBACK = DEFAULT_RULES.with_(hold="fallback", name="hold-fallback")
GIVE_WAY = DEFAULT_RULES.with_(hold="give_way", name="hold-give-way")


def test_the_model_states_its_hold_option():
    text = promela_model(lattice=HEX2, n=2, rules=GIVE_WAY, fuel=20).text
    assert "#define HOLD_OPTION   2" in text and "first[i] = HOLD" in text
    assert "#define HOLD_OPTION   0" in promela_model(lattice=HEX2, n=2, rules=DEFAULT_RULES, fuel=20).text


@needs_spin
@pytest.mark.parametrize("rules", [FALLBACK, GIVE_WAY], ids=lambda r: r.hold)
def test_every_state_of_sampled_configurations_is_the_simulators(rules, tmp_path):
    indices = N3.sample_indices(600, seed=28)
    out, _ = every_run(promela_model(lattice=HEX2, n=3, rules=rules, fuel=20, indices=indices), workdir=tmp_path)
    runs = parse_runs(out)
    assert sorted(N3.rank(r.plans) for r in runs) == indices
    configurations, states, differences = compare_runs(runs, lattice=HEX2, space=N3, rules=rules)
    assert differences == [] and configurations == 600 and states > 5 * 600


@needs_spin
def test_spin_counts_the_kernels_violating_configurations_with_give_way_holds(tmp_path):
    # check-safety --n 3 with hold = "give_way": 6 losses of separation and 512 livelocks.
    spin = run_check(promela_model(lattice=HEX2, n=3, rules=GIVE_WAY, fuel=20), check=SAFETY,
                     workdir=tmp_path, count=True)
    assert spin.stats.exhaustive and spin.stats.complete
    assert spin.stats.errors == 6 + 512


@needs_spin
@pytest.mark.slow
@pytest.mark.parametrize("rules", [FALLBACK, GIVE_WAY], ids=lambda r: r.hold)
def test_every_state_of_every_n3_configuration_is_the_simulators(rules, tmp_path):
    out, _ = every_run(promela_model(lattice=HEX2, n=3, rules=rules, fuel=20), workdir=tmp_path)
    configurations, states, differences = compare_runs(parse_runs(out), lattice=HEX2, space=N3, rules=rules)
    assert differences == [] and configurations == 13_840
