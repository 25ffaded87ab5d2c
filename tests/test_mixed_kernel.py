"""SPEC §13 on the compiled kernel: every mixed equipage and one lost round, pinned to the
explicit explorer (the Python reference) configuration by configuration."""

from __future__ import annotations

import random

import pytest

pytest.importorskip("numba")

from models.disturbance import LostRounds, MixedEquipage
from models.lattice import hex_lattice
from models.traffic import ConfigurationSpace
from resolvers.mixed import MixedResolver, equipage_sets

from checkers.explore.kernel.mixed import robust_figures, robust_results
from checkers.robustness.search import RobustSearch

HEX2 = hex_lattice(2)


def _agree(n, indices, resolver, disturbance):
    space = ConfigurationSpace(HEX2, n)
    search = RobustSearch(HEX2, resolver, fuel=20)
    got = list(robust_results(space, resolver, fuel=20, disturbance=disturbance, indices=indices))
    assert [r.index for r in got] == list(indices)
    bad = 0
    for r in got:
        assert r == search.result(space.unrank(r.index), disturbance), r.index
        bad += not r.robust
    return bad


def test_kernel_n2_reference_figures():
    space = ConfigurationSpace(HEX2, 2)
    f = robust_figures(space, MixedResolver(equipped=[]), fuel=20, disturbance=MixedEquipage(equipage_sets(2)))
    assert (f.loss_of_separation, f.by_set) == (210, [[108, 0], [102, 0]])
    f = robust_figures(space, MixedResolver(equipped=[0, 1]), fuel=20, disturbance=LostRounds(1))
    assert (f.configurations, f.loss_of_separation, f.robust) == (1050, 234, 816)


@pytest.mark.parametrize("n, k", [(3, 120), (4, 30)])
def test_kernel_agrees_with_the_explorer_on_a_sample(n, k):
    count = ConfigurationSpace(HEX2, n).count
    indices = sorted(random.Random(n).sample(range(count), k))
    bad = _agree(n, indices, MixedResolver(equipped=[]), MixedEquipage(equipage_sets(n)))
    bad += _agree(n, indices, MixedResolver(equipped=list(range(n))), LostRounds(1))
    bad += _agree(n, indices, MixedResolver(equipped=[0, n - 1]), LostRounds(1))
    assert bad > 0  # the sample holds failures: the comparison is not vacuous


@pytest.mark.slow
def test_kernel_agrees_with_the_explorer_exhaustively_n3():
    """Exact counts at N = 3 (13,840 configurations): kernel and explorer under every set; one lost round
    on a seeded sample of 4,000 (the explorer's lost-round search is the slow half: ~7 min for all)."""
    space = ConfigurationSpace(HEX2, 3)
    d = MixedEquipage(equipage_sets(3))
    f = robust_figures(space, MixedResolver(equipped=[]), fuel=20, disturbance=d)
    search = RobustSearch(HEX2, MixedResolver(equipped=[]), fuel=20)
    by_set = [[0, 0] for _ in d.sets]
    for conf in space:
        r = search.result(conf, d)
        for s, outcome in enumerate(r.by_set):
            by_set[s][0] += outcome == "loss_of_separation"
            by_set[s][1] += outcome == "fuel_emergency"
    assert f.by_set == by_set
    fleet = MixedResolver(equipped=[0, 1, 2])
    indices = sorted(random.Random(3).sample(range(space.count), 4000))
    lost = robust_figures(space, fleet, fuel=20, disturbance=LostRounds(1), indices=indices)
    search = RobustSearch(HEX2, fleet, fuel=20)
    counted = [search.result(space.unrank(i), LostRounds(1)) for i in indices]
    assert lost.loss_of_separation == sum(r.loss_of_separation for r in counted)
    assert lost.fuel_emergency == sum(r.fuel_emergency for r in counted)


def test_compare_resolvers_mixed_table_n2():
    from checkers.report.claims import _mixed_lines
    from checkers.report.compare import mixed_row

    row = mixed_row(HEX2, 2, fuel=20, min_len=4)
    assert (row["fails_mixed"], row["by_size"], row["lost_round"]) == (210, {"1": [210, 0, 210]}, [234, 0, 234])
    lines = _mixed_lines([row])
    assert lines[-1].startswith("| 2 | 1,050 | 20.0% (210) | 20.0% | 22.3% (234) |")
