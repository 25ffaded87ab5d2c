"""The vectorised branching search (checkers.robustness.vector) against the plain one and the reference.

The plain search (checkers.robustness.search) is pinned to models.disturbance in
test_robustness_search; this pins the NumPy path to both, configuration by configuration.
"""

from __future__ import annotations

import pytest

from models.disturbance import Delays, NonCompliance
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.robustness.search import RobustSearch
from checkers.robustness.vector import VectorSearch, vector_batch

from .helpers import reference_witnesses

LATTICE = parse_lattice("hex:2")
IMPLICIT = make_resolver("implicit")


def _both(n: int, disturbance, step: int, fuel: int = 20):
    space = ConfigurationSpace(LATTICE, n, min_len=4)
    confs = [space.unrank(i) for i in range(0, len(space), step)]
    batch = vector_batch(LATTICE, IMPLICIT, n, getattr(disturbance, "budget", 1), fuel)
    fast = VectorSearch(LATTICE, batch, fuel=fuel, n=n).results(confs, disturbance)
    plain = RobustSearch(LATTICE, IMPLICIT, fuel=fuel)
    return confs, fast, [plain.result(c, disturbance) for c in confs]


@pytest.mark.parametrize("n, disturbance, step, fuel, expected", [
    (2, Delays(1), 1, 20, {"checked": 1050, "not_robust": 525}),
    (2, NonCompliance(None), 1, 20, {"checked": 1050, "not_robust": 432}),
    (2, Delays(2), 3, 20, {"checked": 350, "not_robust": 274}),
    (2, Delays(1), 3, 4, {"checked": 350, "not_robust": 350}),  # every plan of length 4 is late by one delay
    (3, Delays(1), 41, 20, {"checked": 338, "not_robust": 303}),
    (3, Delays(2), 97, 20, {"checked": 143, "not_robust": 143}),
    (3, NonCompliance(1), 7, 20, {"checked": 1978, "not_robust": 660}),
])
def test_vectorised_search_equals_the_plain_search(n, disturbance, step, fuel, expected):
    confs, fast, plain = _both(n, disturbance, step, fuel)
    assert fast == plain
    assert {"checked": len(fast), "not_robust": sum(not r.robust for r in fast)} == expected


def test_vectorised_witnesses_equal_the_reference_on_a_sample():
    confs, fast, _ = _both(3, Delays(2), 1999)
    checked = 0
    for conf, r in zip(confs, fast):
        sc = Scenario.of(LATTICE, conf)
        assert r.witnesses == reference_witnesses(sc, IMPLICIT.policy(sc), fuel=20, budget=2)
        checked += 1
    assert checked == 7


def test_no_vectorised_path_for_the_collaborative_round():
    assert vector_batch(LATTICE, make_resolver("collaborative"), 3, 1, 20) is None
    assert vector_batch(LATTICE, IMPLICIT, 3, 1, 20) is not None


@pytest.mark.parametrize("spec, n, min_len, budget, fuel, step", [
    # fuel one or two steps above the shortest plans: fuel-emergency witnesses as well as losses
    ("para:4x3", 2, 3, 1, 4, 1),  # a lattice with corners and 3-neighbour edges
    ("para:4x3", 3, 3, 2, 5, 41),  # two delays
    ("hex:1", 3, 2, 1, 3, 3),  # crowded: every vertex but the centre is an origin
])
def test_both_searches_equal_the_reference_on_other_lattices(spec, n, min_len, budget, fuel, step):
    lattice = parse_lattice(spec)
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    confs = [space.unrank(i) for i in range(0, len(space), step)]
    fast = VectorSearch(lattice, vector_batch(lattice, IMPLICIT, n, budget, fuel), fuel=fuel, n=n)
    fast = fast.results(confs, Delays(budget))
    plain = RobustSearch(lattice, IMPLICIT, fuel=fuel)
    kinds = set()
    for conf, r in zip(confs, fast):
        sc = Scenario.of(lattice, conf)
        ref = reference_witnesses(sc, IMPLICIT.policy(sc), fuel=fuel, budget=budget)
        assert r.witnesses == ref == plain.witnesses(sc, budget), conf.index
        kinds |= {k for k, w in (("los", ref.loss_of_separation), ("fe", ref.fuel_emergency)) if w}
    assert len(confs) > 100 and kinds == {"los", "fe"}
