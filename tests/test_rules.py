import json

import pytest

from models.errors import RulesError
from resolvers.rules import DEFAULT_RULES, GIVE_WAY, HEAD_ON, STAND_ON, RightOfWay, load_rules


def exactly_one_gives_way(rules: RightOfWay) -> list[tuple[int, int]]:
    """Pairs of nominal directions (a_i, a_j), a_i != a_j, where not exactly one gives way."""
    return [
        (a, b)
        for a in range(6)
        for b in range(6)
        if a != b and rules.gives_way(a, b) + rules.gives_way(b, a) != 1
    ]


def test_default_table_is_the_papers():
    assert DEFAULT_RULES.action(1) == DEFAULT_RULES.action(2) == GIVE_WAY
    assert DEFAULT_RULES.action(3) == HEAD_ON
    assert DEFAULT_RULES.action(4) == DEFAULT_RULES.action(5) == STAND_ON
    assert DEFAULT_RULES.action(0) == STAND_ON  # θ = 0 is left out: stands on
    assert DEFAULT_RULES.head_on_give_way == {3, 4, 5}  # 180°, 240°, 300°


def test_default_table_exactly_one_gives_way_for_every_angle():
    assert exactly_one_gives_way(DEFAULT_RULES) == []


def test_mutants_break_exactly_one():
    assert exactly_one_gives_way(DEFAULT_RULES.with_(actions=((60, GIVE_WAY), (120, STAND_ON), (180, HEAD_ON))))
    assert exactly_one_gives_way(DEFAULT_RULES.with_(head_on_give_way=frozenset({0, 3, 4, 5})))


def test_head_on_reference_heading_variant():
    r = DEFAULT_RULES.with_(head_on_reference="heading")
    # nominal W (3) vs E (0): judged by the last-flown heading, NE (1) does not give way
    assert DEFAULT_RULES.gives_way(3, 0, 1) and not r.gives_way(3, 0, 1)


def test_round_trip_through_the_file_form(tmp_path):
    f = tmp_path / "r.json"
    f.write_text(json.dumps(DEFAULT_RULES.to_dict()))
    assert load_rules(f) == DEFAULT_RULES


def test_toml_rules_file(tmp_path):
    f = tmp_path / "no120.toml"
    f.write_text(
        'name = "no-120"\n[angles]\n60 = "give_way"\n180 = "head_on"\n'
        "[manoeuvre]\ngive_way_turn = 60\nrechoice = [120, -60]\n"
    )
    r = load_rules(f)
    assert r.name == "no-120"
    assert r.action(2) == STAND_ON and r.action(1) == GIVE_WAY
    assert r.give_way_turn == 1 and r.rechoice == (2, -1)
    assert r.fallback == DEFAULT_RULES.fallback


def test_partial_file_keeps_defaults(tmp_path):
    f = tmp_path / "r.toml"
    f.write_text('[head_on]\nreference = "heading"\n')
    r = load_rules(f)
    assert r.actions == DEFAULT_RULES.actions and r.head_on_reference == "heading"


@pytest.mark.parametrize(
    "suffix, content, words",
    [
        (".toml", "[angles\n", "not valid TOML"),
        (".json", "{", "not valid JSON"),
        (".json", "[1, 2]", "must be an object"),
        (".toml", "colour = 1\n", "unknown key 'colour'"),
        (".toml", '[angles]\n90 = "give_way"\n', "not an angle of conflict"),
        (".toml", '[angles]\n60 = "dodge"\n', "not one of give_way"),
        (".toml", '[angles]\nsixty = "give_way"\n', "not an integer"),
        (".toml", "[head_on]\ngive_way_headings = [45]\n", "multiple of 60"),
        (".toml", '[head_on]\nreference = "mood"\n', "'nominal' or 'heading'"),
        (".toml", "[manoeuvre]\ngive_way_turn = 0\n", "must be a turn"),
        (".toml", "[manoeuvre]\nfallback = []\n", "must not be empty"),
        (".toml", "[manoeuvre]\nrechoice = 60\n", "must be a list"),
        (".toml", "[manoeuvre]\nspin = 1\n", "unknown key 'spin'"),
    ],
)
def test_malformed_rules_files_are_named(tmp_path, suffix, content, words):
    f = tmp_path / f"bad{suffix}"
    f.write_text(content)
    with pytest.raises(RulesError, match=words):
        load_rules(f)


def test_missing_rules_file():
    with pytest.raises(RulesError, match="cannot read rules file"):
        load_rules("/no/such/rules.toml")


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"fallback": (-2,)}, "fallback must include 0"),
        ({"fallback": ()}, "fallback must not be empty"),
        ({"actions": ((90, GIVE_WAY),)}, "not an angle of conflict"),
        ({"actions": ((60, "dodge"),)}, "not one of give_way"),
        ({"actions": ((60, GIVE_WAY), (60, STAND_ON))}, "listed twice"),
        ({"head_on_give_way": frozenset({6})}, "direction indices 0..5"),
        ({"head_on_reference": "mood"}, "'nominal' or 'heading'"),
        ({"give_way_turn": 0}, "not 0"),
        ({"give_way_turn": 4}, "give_way_turn must be a turn"),
        ({"rechoice": (1, 7)}, "rechoice must be a tuple of turns"),
        ({"rechoice": [1, 2]}, "rechoice must be a tuple of turns"),
        ({"lookahead": 3}, "lookahead must be 1 or 2"),
        ({"lookahead": True}, "lookahead must be 1 or 2"),
        ({"name": 7}, "name must be a string"),
    ],
)
def test_every_path_to_a_table_checks_it(changes, words):
    # with_ and the constructor check what from_dict checks: no path makes a table the
    # resolver cannot fly.
    with pytest.raises(RulesError, match=words):
        DEFAULT_RULES.with_(**changes)
    with pytest.raises(RulesError, match=words):
        RightOfWay(**changes)


def test_with_normalises_the_table():
    unsorted = DEFAULT_RULES.with_(actions=tuple(reversed(DEFAULT_RULES.actions)), head_on_give_way={3, 4, 5})
    assert unsorted == DEFAULT_RULES and isinstance(unsorted.head_on_give_way, frozenset)
