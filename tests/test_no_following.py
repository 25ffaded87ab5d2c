"""The "no following" rule option (SPEC §5): definition, hand-checked decision, refusals.

With ``following = "give_way"`` an aircraft whose nominal move enters a vertex another
airborne aircraft occupies now gives way, and a give-way candidate entering an occupied
vertex is blocked.  The Promela and Z3 encodings are pinned to this in
tests/test_spin_disturbance.py and tests/test_proofs_conformance.py.
"""

from __future__ import annotations

import pytest

from models.disturbance import canonical_witnesses
from models.errors import RulesError
from models.lattice import parse_lattice
from models.state import Scenario, initial_state
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver, implicit_decision, implicit_records
from resolvers.rules import DEFAULT_RULES, RightOfWay

HEX2 = parse_lattice("hex:2")
SPACE2 = ConfigurationSpace(HEX2, 2, min_len=4)
NO_FOLLOWING = DEFAULT_RULES.with_(following="give_way", name="no-following")


def test_configuration_0_the_follower_gives_way_and_avoids_the_occupied_vertex():
    # Aircraft 0 at (0,-2) would fly East into (1,-2), aircraft 1's origin, as it leaves:
    # legal following with the paper's rules, a following conflict with the option.
    sc = Scenario.of(HEX2, SPACE2.unrank(0))
    state = initial_state(sc)
    plain = implicit_decision(sc, state, DEFAULT_RULES)
    assert plain.moves == plain.nominal == (0, 2) and plain.followings == ()
    dec = implicit_decision(sc, state, NO_FOLLOWING)
    assert dec.followings == ((0, 1),) and dec.give_way == {0} and dec.conflicts == ()
    # m1 (right 60°, SE) and right 120° leave the lattice; left 60° (NE) reaches (0,-1),
    # where aircraft 1's move goes; left 120° (NW) to (-1,-1) is free.
    assert dec.first_order == (5, 2) and dec.moves == (2, 2)
    rec0, rec1 = implicit_records(sc, state, NO_FOLLOWING)
    assert [(c.other, c.kind, c.gives_way) for c in rec0.conflicts] == [(1, "follow", True)]
    assert rec0.outcome == "rechoice" and rec1.outcome == "nominal"


def test_no_following_tolerates_delays_far_better_on_two_aircraft():
    # The paper's table: 525 of 1,050 configurations have a one-delay LoS witness (SPEC §10).
    counts = {"los": 0, "fe": 0, "checked": 0}
    resolver = ImplicitResolver(rules=NO_FOLLOWING)
    for conf in SPACE2:
        sc = Scenario.of(HEX2, conf)
        w = canonical_witnesses(sc, resolver.policy(sc), fuel=20, budget=1)
        counts["los"] += w.loss_of_separation is not None
        counts["fe"] += w.fuel_emergency is not None
        counts["checked"] += 1
    assert counts == {"los": 27, "fe": 0, "checked": 1050}


def test_the_option_round_trips_and_bad_values_are_refused():
    doc = NO_FOLLOWING.to_dict()
    assert doc["following"] == "give_way" and "following" not in DEFAULT_RULES.to_dict()
    assert RightOfWay.from_dict(doc) == NO_FOLLOWING
    with pytest.raises(RulesError, match="following must be one of legal, give_way"):
        RightOfWay.from_dict({"following": "never"})
    with pytest.raises(RulesError, match="following must be one of"):
        DEFAULT_RULES.with_(following=True)


def test_engines_without_the_option_refuse_it_with_the_reason():
    from checkers.explore.kernel import refuses

    resolver = ImplicitResolver(rules=NO_FOLLOWING)
    reason = refuses(resolver=resolver, lattice=HEX2, n=3)
    assert reason is not None and "following = 'give_way'" in reason and "legal' only" in reason
    assert refuses(resolver=ImplicitResolver(), lattice=HEX2, n=3) is None
    # The vectorised explorer path declines it (the generic path runs it).
    assert resolver.batch(HEX2) is None and ImplicitResolver().batch(HEX2) is not None


def test_show_trace_explains_a_following_conflict():
    from models.dynamics import simulate

    from checkers.traces.explain import step_text
    from checkers.traces.format import run_to_trace

    sc = Scenario.of(HEX2, SPACE2.unrank(0))
    resolver = ImplicitResolver(rules=NO_FOLLOWING)
    run = simulate(sc, resolver.policy(sc), fuel=20)
    doc = run_to_trace(run, resolver="implicit", rules=resolver.describe(), min_len=4, decisions=True)
    lines = step_text(doc, 0)
    assert "aircraft 0's nominal move enters the vertex of aircraft 1 (no following): aircraft 0 gives way" in lines
