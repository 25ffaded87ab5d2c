"""ConfigurationSpace.rank: the inverse of unrank (used to name BMC findings by index)."""

import random

import pytest

from models.errors import ConfigurationError
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace, FlightPlan


def test_rank_inverts_enumeration_exhaustively_for_n3():
    space = ConfigurationSpace(parse_lattice("hex:2"), 3)
    assert [space.rank(c.plans) for c in space] == list(range(13_840))


def test_rank_inverts_unrank_on_a_sample_of_n6():
    space = ConfigurationSpace(parse_lattice("hex:2"), 6)
    for i in random.Random(3).sample(range(len(space)), 300):
        assert space.rank(space.unrank(i).plans) == i


def test_rank_rejects_a_non_canonical_or_foreign_configuration():
    space = ConfigurationSpace(parse_lattice("hex:2"), 2)
    a, b = space.unrank(5).plans
    with pytest.raises(ConfigurationError):
        space.rank((b, a))
    with pytest.raises(ConfigurationError):
        space.rank((a, FlightPlan(b.origin, b.origin)))
    with pytest.raises(ConfigurationError):
        space.rank((a,))
