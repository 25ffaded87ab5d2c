"""Mixed equipage (SPEC §13): the reference figures at N = 2, the round with fixed options
against brute force, and the two extremes (everyone equipped, nobody equipped)."""

from __future__ import annotations

import itertools
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.dynamics import LOSS_OF_SEPARATION, simulate
from models.errors import ResolverError
from models.lattice import hex_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.collaborative import CollaborativeResolver, collaborative_decision
from resolvers.implicit import ImplicitResolver, implicit_decision
from resolvers.mixed import MixedResolver, equipage_sets, mixed_decision
from resolvers.registry import make_resolver

from checkers.testing.strategies import lattices, states

from .helpers import Hits

HEX2 = hex_lattice(2)
FUEL = 20


def _runs(resolver, n, indices=None):
    space = list(ConfigurationSpace(HEX2, n))
    picked = space if indices is None else [space[i] for i in indices]
    for conf in picked:
        scenario = Scenario.of(HEX2, conf)
        yield conf.index, simulate(scenario, resolver.policy(scenario), fuel=FUEL, margins=False)


def _los(resolver, n=2):
    return {i for i, run in _runs(resolver, n) if run.outcome == LOSS_OF_SEPARATION}


def test_reference_figures_n2():
    """SPEC §13: one of two equipped, 210 of 1,050 lose separation (108 with 0, 102 with 1)."""
    with0, with1 = _los(MixedResolver(equipped=[0])), _los(MixedResolver(equipped=[1]))
    assert (len(with0), len(with1), len(with0 | with1)) == (108, 102, 210)


def test_configuration_8_swaps_at_t3():
    """SPEC §13: aircraft 1 gives way SE into (2,-2); aircraft 0 avoids 1's nominal claim, NW into (1,-1)."""
    conf = list(ConfigurationSpace(HEX2, 2))[8]
    scenario = Scenario.of(HEX2, conf)
    resolver = MixedResolver(equipped=[0])
    run = simulate(scenario, resolver.policy(scenario), fuel=FUEL)
    at2 = run.states[2]
    assert [HEX2.coords[p] for p in at2.positions] == [(2, -2), (1, -1)]
    dec = mixed_decision(scenario, at2, equipped={0})
    ne, e, nw, se = 1, 0, 2, 5
    assert dec.implicit.nominal == (ne, e)
    assert 1 in dec.implicit.give_way and dec.moves == (nw, se)
    assert dec.round.options[1] == ((e, HEX2.vertex(2, -1)),)  # the one fixed option: its nominal move
    assert (run.los.t, run.los.aircraft, run.los.kind) == (3, (0, 1), "edge")


@pytest.mark.parametrize("n, sample", [(2, None), (3, 150)])
def test_everyone_equipped_is_collaborative_and_nobody_is_implicit(n, sample):
    indices = None if sample is None else sorted(random.Random(29).sample(range(13840), sample))
    pairs = [
        (MixedResolver(equipped=list(range(n))), CollaborativeResolver()),
        (MixedResolver(equipped=[]), ImplicitResolver()),
    ]
    checked = 0
    for mixed, plain in pairs:
        for (i, a), (j, b) in zip(_runs(mixed, n, indices), _runs(plain, n, indices)):
            assert i == j and (a.outcome, a.states, a.los) == (b.outcome, b.states, b.los)
            checked += 1
    assert checked == 2 * (1050 if sample is None else sample)


def _brute_force(scenario, state, equipped):
    """SPEC §13 read literally: unequipped aircraft have the one option ranked first (nominal);
    the least rank vector in priority order over all conflict-free joint moves, or None."""
    dec = collaborative_decision(scenario, state)  # for the full ranked options only
    air = sorted(state.airborne, key=lambda k: scenario.priorities[k])
    opts = {k: dec.options[k] if k in equipped else dec.options[k][:1] for k in air}
    pos = state.positions
    best = None
    for ranks in itertools.product(*(range(len(opts[k])) for k in air)):
        tgt = {k: opts[k][r][1] for k, r in zip(air, ranks)}
        if any(tgt[i] == tgt[j] or (tgt[i] == pos[j] and tgt[j] == pos[i]) for i, j in itertools.combinations(air, 2)):
            continue
        if best is None or ranks < best:
            best = ranks
    return air, opts, best


HITS = Hits(40, "a round with a fixed option and a conflict-free joint move")


@HITS.require
@settings(max_examples=250, deadline=None)
@given(states(lattices(max_radius=2, max_side=4, max_obstacles=3, min_len=1), (2, 5), any_priorities=True),
       st.integers(0, 31))
def test_round_with_fixed_options_equals_brute_force(drawn, mask):
    scenario, state = drawn
    equipped = frozenset(k for k in range(scenario.n) if mask >> k & 1)
    dec = mixed_decision(scenario, state, equipped=equipped)
    imp = implicit_decision(scenario, state)
    air, opts, best = _brute_force(scenario, state, equipped)
    for k in air:
        if k not in equipped:
            assert dec.moves[k] == imp.moves[k]  # the implicit rules, unchanged
    if not equipped & set(air):
        assert dec.round is None
        return
    rnd = dec.round
    if best is None:
        assert rnd.fallback
        # Serial allocation in priority order with the fixed options included.
        serial = collaborative_decision(scenario, state, backtracking=False, fixed=frozenset(air) - equipped)
        assert rnd.moves == serial.moves
    else:
        assert not rnd.fallback and tuple(rnd.ranks[k] for k in air) == best
        if set(air) - equipped:
            HITS()
    for k in equipped & set(air):
        assert dec.moves[k] == rnd.moves[k]


def test_registry_and_options_round_trip():
    resolver = make_resolver("mixed", equipped=[1, 0])
    assert resolver.equipped == (0, 1) and resolver.options() == {"equipped": [0, 1]}
    assert make_resolver("mixed", **resolver.options()).equipped == (0, 1)


@pytest.mark.parametrize("equipped, message", [([0, 0], "twice"), ([-1], ">= 0"), (["a"], ">= 0")])
def test_bad_equipage_is_refused(equipped, message):
    with pytest.raises(ResolverError, match=message):
        MixedResolver(equipped=equipped)


def test_index_beyond_the_configuration_is_refused():
    conf = list(ConfigurationSpace(HEX2, 2))[0]
    with pytest.raises(ResolverError, match="not one of the 2 aircraft"):
        MixedResolver(equipped=[2]).policy(Scenario.of(HEX2, conf))


def test_equipage_sets_in_bitmask_order():
    assert equipage_sets(3) == ((0,), (1,), (0, 1), (2,), (0, 2), (1, 2))
    assert len(equipage_sets(4)) == 14


def test_the_mixed_resolver_needs_its_fleet():
    with pytest.raises(ResolverError, match="needs its equipped aircraft"):
        make_resolver("mixed")
