"""Look-ahead 2 (the paper's look-ahead for the implicit rules) in the compiled kernel and
the vectorised explorer.

``lookahead = 2``: pairs whose coming nominal moves are free but whose second nominal moves
conflict also give way now (:func:`resolvers.implicit._second_step_conflicts`).  The kernel
must equal the simulator configuration by configuration: every N = 2 configuration,
seeded samples of N = 3 and N = 4, the paper's table and the all-give-way variant, and
under disturbances (SPEC §10).  Each test also checks that its configurations include
runs that look-ahead changes, so a kernel ignoring the option would fail.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("numba")

from models.disturbance import Delays, NonCompliance, canonical_witnesses, fly  # noqa: E402
from models.lattice import hex_lattice  # noqa: E402
from models.state import Scenario  # noqa: E402
from models.traffic import ConfigurationSpace  # noqa: E402
from resolvers.implicit import ImplicitResolver  # noqa: E402
from resolvers.rules import DEFAULT_RULES, load_rules  # noqa: E402

from checkers.explore import kernel  # noqa: E402
from checkers.explore.kernel.disturbance import robust_results  # noqa: E402
from checkers.explore.scenarios import explicit_engine, fast_batch  # noqa: E402
from checkers.results import run_configuration  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ALL_GIVE_WAY = load_rules(ROOT / "docs" / "traces" / "rules-all-give-way.toml")
HEX2 = hex_lattice(2)
PAPER2 = ImplicitResolver(rules=DEFAULT_RULES.with_(lookahead=2))
ALL2 = ImplicitResolver(rules=ALL_GIVE_WAY.with_(lookahead=2))


def _key(r):
    return (r.outcome, r.subkind, r.flown, r.los)


def _compare(space, resolver, indices, *, fuel=20):
    """Kernel == simulator on ``indices``; returns how many runs look-ahead 2 changes."""
    indices = list(indices)
    got = list(kernel.results(space, resolver, fuel=fuel, indices=indices))
    assert [r.index for r in got] == indices
    one = ImplicitResolver(rules=resolver.rules.with_(lookahead=1))
    changed = 0
    for g in got:
        conf = space.unrank(g.index)
        ref = run_configuration(space.lattice, conf, resolver, fuel=fuel)
        assert _key(g) == _key(ref), f"configuration {g.index}"
        changed += _key(run_configuration(space.lattice, conf, one, fuel=fuel)) != _key(ref)
    return changed


def test_every_n2_configuration():
    space = ConfigurationSpace(HEX2, 2)
    assert _compare(space, PAPER2, range(len(space))) > 0
    assert _compare(space, ALL2, range(len(space)), fuel=8) > 0


@pytest.mark.parametrize("n, k", [(3, 300), (4, 150)])
def test_seeded_samples(n, k):
    space = ConfigurationSpace(HEX2, n)
    changed = _compare(space, PAPER2, space.sample_indices(k, seed=40 + n))
    changed += _compare(space, ALL2, space.sample_indices(k // 2, seed=50 + n), fuel=8)
    assert changed > 0


def test_summary_counts_equal_the_records():
    space = ConfigurationSpace(HEX2, 3)
    indices = space.sample_indices(500, seed=44)
    s = kernel.summarise(space, ALL2, fuel=8, indices=indices, workers=2)
    got = list(kernel.results(space, ALL2, fuel=8, indices=indices))
    assert s.tally.configurations == 500
    assert s.tally.outcomes["loss_of_separation"] == sum(r.outcome == "loss_of_separation" for r in got)
    assert s.tally.outcomes["fuel_emergency"] == sum(r.outcome == "fuel_emergency" for r in got)


def test_disturbances_under_lookahead_two():
    space = ConfigurationSpace(HEX2, 2)
    indices = range(0, len(space), 3)
    got = list(robust_results(space, PAPER2, fuel=20, disturbance=Delays(1), indices=indices))
    nc = list(robust_results(space, PAPER2, fuel=20, disturbance=NonCompliance(None), indices=indices))
    assert len(got) == len(nc) == 350
    for g, h in zip(got, nc):
        sc = Scenario.of(HEX2, space.unrank(g.index))
        policy = PAPER2.policy(sc)
        assert g.witnesses == canonical_witnesses(sc, policy, fuel=20, budget=1), g.index
        assert h.noncompliant == tuple(fly(sc, policy, fuel=20, noncompliant=i).outcome for i in range(2)), g.index
    assert any(not g.robust for g in got)


def test_the_vectorised_explorer_runs_lookahead_two():
    changed = checked = 0
    for n, k, resolver, fuel in ((2, None, PAPER2, 20), (2, None, ALL2, 8), (3, 400, PAPER2, 20), (4, 200, ALL2, 8)):
        space = ConfigurationSpace(HEX2, n)
        assert fast_batch(HEX2, resolver, n) is not None  # the fast path, not the generic one
        indices = range(len(space)) if k is None else space.sample_indices(k, seed=60 + n)
        confs = [space.unrank(i) for i in indices]
        got = list(explicit_engine(lattice=HEX2, configurations=confs, resolver=resolver, fuel=fuel))
        one = ImplicitResolver(rules=resolver.rules.with_(lookahead=1))
        for conf, g in zip(confs, got):
            ref = run_configuration(HEX2, conf, resolver, fuel=fuel)
            assert _key(g) == _key(ref), f"N={n} configuration {conf.index}"
            changed += _key(run_configuration(HEX2, conf, one, fuel=fuel)) != _key(ref)
            checked += 1
    assert checked == 1050 * 2 + 400 + 200 and changed > 0
