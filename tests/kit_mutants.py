"""The mutants of tests/test_kit_mutants.py: single-field changes of the paper's table."""

from __future__ import annotations

from resolvers.rules import DEFAULT_RULES, GIVE_WAY, HEAD_ON, STAND_ON

__all__ = ["MUTANTS"]


def _angle(angle: int, action: str):
    acts = dict(DEFAULT_RULES.actions)
    acts[angle] = action
    return tuple(sorted(acts.items()))


def _m(name: str, **changes):
    return DEFAULT_RULES.with_(name=name, **changes)


#: One field of the table changed at a time (angles, head-on set and reference, give-way
#: turn, re-choice order and length, fallback, look-ahead).
MUTANTS = (
    _m("60-stands-on", actions=_angle(60, STAND_ON)),
    _m("120-stands-on", actions=_angle(120, STAND_ON)),
    _m("240-gives-way", actions=_angle(240, GIVE_WAY)),
    _m("300-gives-way", actions=_angle(300, GIVE_WAY)),
    _m("180-gives-way", actions=_angle(180, GIVE_WAY)),
    _m("180-stands-on", actions=_angle(180, STAND_ON)),
    _m("120-head-on", actions=_angle(120, HEAD_ON)),
    _m("head-on-without-300", head_on_give_way=frozenset({3, 4})),
    _m("head-on-without-180", head_on_give_way=frozenset({4, 5})),
    _m("head-on-plus-0", head_on_give_way=frozenset({0, 3, 4, 5})),
    _m("head-on-rotated", head_on_give_way=frozenset({0, 4, 5})),
    _m("head-on-alternate", head_on_give_way=frozenset({1, 3, 5})),
    _m("head-on-by-heading", head_on_reference="heading"),
    _m("turn-left-60", give_way_turn=1),
    _m("turn-right-120", give_way_turn=-2),
    _m("turn-left-120", give_way_turn=2),
    _m("turn-180", give_way_turn=3),
    _m("rechoice-empty", rechoice=()),
    _m("rechoice-reversed", rechoice=(2, 1, -2)),
    _m("rechoice-first-only", rechoice=(-2,)),
    _m("rechoice-left-first", rechoice=(1, -2, 2)),
    _m("rechoice-plus-straight", rechoice=(-2, 1, 2, 0)),
    _m("rechoice-left-only", rechoice=(1, 2)),
    _m("fallback-straight-only", fallback=(0,)),
    _m("fallback-back-first", fallback=(3, 0)),
    _m("lookahead-2", lookahead=2),
)
