import itertools
import random

import pytest

from models.errors import ConfigurationError
from models.lattice import parse_lattice
from models.traffic import Configuration, ConfigurationSpace, FlightPlan, flight_plans

HEX2 = parse_lattice("hex:2")


@pytest.mark.parametrize(
    "n, count",
    [(1, 48), (2, 1_050), (3, 13_840), (4, 122_415), (5, 765_408), (6, 3_468_844), (7, 11_481_120), (8, 27_543_375)],
)
def test_configuration_counts_on_hex2(n, count):
    assert len(ConfigurationSpace(HEX2, n)) == count


def test_exhaustive_enumeration_counts_and_indices():
    for n, count in [(1, 48), (2, 1_050), (3, 13_840)]:
        confs = list(ConfigurationSpace(HEX2, n))
        assert len(confs) == count
        assert [c.index for c in confs] == list(range(count))


@pytest.mark.slow
def test_exhaustive_enumeration_n4():
    assert sum(1 for _ in ConfigurationSpace(HEX2, 4)) == 122_415


def test_plans_have_minimum_length_and_canonical_order():
    plans = flight_plans(HEX2, 4)
    assert len(plans) == 48
    assert list(plans) == sorted(plans)
    assert all(HEX2.dist(p.origin, p.destination) >= 4 for p in plans)
    assert len({p.origin for p in plans}) == 12  # only the 12 boundary vertices have a plan


@pytest.mark.parametrize("n", [2, 3])
def test_canonical_order_is_filtered_combinations(n):
    plans = flight_plans(HEX2, 4)
    expected = [c for c in itertools.combinations(plans, n) if len({p.origin for p in c}) == n]
    assert [c.plans for c in ConfigurationSpace(HEX2, n)] == expected


def test_unrank_inverts_enumeration():
    space = ConfigurationSpace(HEX2, 3)
    confs = list(space)
    for i in random.Random(7).sample(range(len(confs)), 300) + [0, len(confs) - 1]:
        assert space.unrank(i) == confs[i]


def test_unrank_at_large_n_is_valid_and_ordered():
    space = ConfigurationSpace(HEX2, 8)
    first, last = space.unrank(0), space.unrank(len(space) - 1)
    for conf in (first, last, space.unrank(12_345_678)):
        assert list(conf.plans) == sorted(conf.plans)
        assert len(set(conf.origins)) == 8
    assert (first.plans, ) < (last.plans, )


def test_sample_is_the_spec_formula():
    space = ConfigurationSpace(HEX2, 4)
    idx = space.sample_indices(50, 11)
    assert idx == sorted(random.Random(11).sample(range(122_415), 50))
    assert [c.index for c in space.sample(50, 11)] == idx


def test_destinations_may_coincide_and_be_origins():
    confs = list(ConfigurationSpace(HEX2, 2))
    assert any(a.destination == b.destination for a, b in (c.plans for c in confs))
    assert any(a.destination == b.origin for a, b in (c.plans for c in confs))


@pytest.mark.parametrize(
    "n, min_len, words",
    [(0, 4, "N must be ≥ 1"), (13, 4, "larger than lattice hex:2 allows"), (2, 0, "minimum plan length"), (1, 5, "larger")],
)
def test_bad_parameters(n, min_len, words):
    with pytest.raises(ConfigurationError, match=words):
        ConfigurationSpace(HEX2, n, min_len=min_len)


def test_shared_origin_is_rejected():
    with pytest.raises(ConfigurationError, match="share an origin"):
        Configuration((FlightPlan(0, 10), FlightPlan(0, 11)))


def test_bad_sample_and_index():
    space = ConfigurationSpace(HEX2, 2)
    with pytest.raises(ConfigurationError, match="sample size"):
        space.sample_indices(1_051, 0)
    with pytest.raises(ConfigurationError, match="out of range"):
        space.unrank(1_050)
