"""Holds (hover) in the implicit rules, SPEC §11: the option, hand-checked decisions, the
N = 2 reference figures, and the engines that refuse holds with the reason.
"""

from __future__ import annotations

import pytest

from models.dynamics import simulate
from models.errors import RulesError
from models.lattice import parse_lattice
from models.state import HOLD, Scenario, State, initial_state
from models.traffic import Configuration, ConfigurationSpace, FlightPlan
from resolvers.implicit import ImplicitResolver, implicit_decision, implicit_records
from resolvers.rules import DEFAULT_RULES, HOLD_OPTIONS, RightOfWay

HEX2 = parse_lattice("hex:2")
SPACE2 = ConfigurationSpace(HEX2, 2, min_len=4)
FALLBACK = DEFAULT_RULES.with_(hold="fallback", name="hold-fallback")
GIVE_WAY = DEFAULT_RULES.with_(hold="give_way", name="hold-give-way")


def _figures(rules: RightOfWay, space: ConfigurationSpace, *, fuel: int = 20) -> tuple[dict, float, int]:
    """Outcome counts, mean inefficiency (SPEC §8) and configurations flown, by a plain loop."""
    resolver = ImplicitResolver(rules=rules)
    counts: dict[str, int] = {}
    ratio, aircraft, flown_configs = 0.0, 0, 0
    lat = space.lattice
    for conf in space:
        sc = Scenario.of(lat, conf)
        run = simulate(sc, resolver.policy(sc), fuel=fuel, margins=False)
        key = run.subkind or run.outcome
        counts[key] = counts.get(key, 0) + 1
        flown_configs += 1
        if run.outcome != "loss_of_separation":
            for plan, flown in zip(conf.plans, run.flown):
                ratio += flown / lat.dist(plan.origin, plan.destination)
                aircraft += 1
    return counts, ratio / aircraft, flown_configs


def test_the_option_round_trips_and_bad_values_are_refused():
    assert HOLD_OPTIONS == ("never", "fallback", "give_way") and DEFAULT_RULES.hold == "never"
    assert "hold" not in DEFAULT_RULES.to_dict() and GIVE_WAY.to_dict()["hold"] == "give_way"
    assert RightOfWay.from_dict(GIVE_WAY.to_dict()) == GIVE_WAY
    assert RightOfWay.from_dict({"hold": "fallback"}).hold == "fallback"
    with pytest.raises(RulesError, match="hold must be one of never, fallback, give_way, not 'sometimes'"):
        RightOfWay.from_dict({"hold": "sometimes"})
    with pytest.raises(RulesError, match="hold must be one of"):
        DEFAULT_RULES.with_(hold=True)


def test_an_unknown_hold_value_is_one_line_exit_2(tmp_path, capsys):
    from checkers.cli.check_safety import main

    bad = tmp_path / "bad.toml"
    bad.write_text('hold = "sometimes"\n')
    assert main(["--n", "2", "--rules", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "hold must be one of never, fallback, give_way, not 'sometimes'" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_give_way_by_holding_hand_checked():
    # Configuration 43: aircraft 0 flies NE (1) and aircraft 1 NW (2) into one vertex:
    # θ = 60° for aircraft 0 (it gives way), 300° for aircraft 1 (it stands on).  With
    # hold = "give_way" aircraft 0's m1 is a hold, and nobody enters its vertex: it holds.
    sc = Scenario.of(HEX2, SPACE2.unrank(43))
    state = initial_state(sc)
    plain = implicit_decision(sc, state, DEFAULT_RULES)
    assert plain.nominal == (1, 2) and plain.give_way == {0} and plain.moves == (0, 2)
    dec = implicit_decision(sc, state, GIVE_WAY)
    assert dec.conflicts == ((0, 1),) and dec.give_way == {0}
    assert dec.first_order == (HOLD, 2) and dec.moves == (HOLD, 2)
    rec0, rec1 = implicit_records(sc, state, GIVE_WAY)
    assert rec0.outcome == "give_way" and rec0.move == HOLD and rec0.tried[0].target == state.positions[0]
    assert rec1.outcome == "stand_on"
    # The hold is flown: aircraft 0 stays on its vertex with its heading.
    run = simulate(sc, ImplicitResolver(rules=GIVE_WAY).policy(sc), fuel=20)
    assert run.states[1].positions[0] == state.positions[0] and run.states[1].headings[0] == state.headings[0]
    # fallback = the paper's move here: the give-way turn is free.
    assert implicit_decision(sc, state, FALLBACK).moves == plain.moves


def _cornered() -> tuple[Scenario, State]:
    """Four aircraft where aircraft 1 gives way and finds no free re-choice (found by search)."""
    c = HEX2.coords.index
    plans = [((0, -2), (2, 0)), ((2, -1), (-2, 0)), ((-2, 0), (1, 1)), ((-2, 2), (2, -2))]
    conf = Configuration(tuple(FlightPlan(c(o), c(d)) for o, d in plans))
    return Scenario.of(HEX2, conf), State((6, 11, 10, 15), (2, 4, 3, 3))


def test_fallback_holds_where_the_paper_keeps_m1():
    sc, state = _cornered()
    plain = implicit_decision(sc, state, DEFAULT_RULES)
    assert plain.give_way == {1, 3} and plain.first_order[1] == 2 and plain.moves == (1, 2, 1, 3)
    dec = implicit_decision(sc, state, FALLBACK)
    # Same conflicts, G and m1 (others judge aircraft 1 by its m1, a turn), but the hold.
    assert (dec.give_way, dec.first_order) == (plain.give_way, plain.first_order)
    assert dec.moves == (1, HOLD, 1, 3)
    rec = implicit_records(sc, state, FALLBACK)[1]
    assert rec.outcome == "hold" and [m.role for m in rec.tried] == ["give_way", "rechoice", "rechoice", "rechoice"]
    assert not any(m.chosen for m in rec.tried)
    # give_way: aircraft 1 and 3 both hold as m1.
    assert implicit_decision(sc, state, GIVE_WAY).first_order[1] == HOLD


def test_no_following_does_not_block_a_hold_on_its_own_vertex():
    rules = GIVE_WAY.with_(following="give_way")
    sc = Scenario.of(HEX2, SPACE2.unrank(43))
    dec = implicit_decision(sc, initial_state(sc), rules)
    assert dec.moves[0] == HOLD and implicit_records(sc, initial_state(sc), rules)[0].outcome == "give_way"


@pytest.mark.parametrize(
    "rules, counts, inefficiency",
    [
        (DEFAULT_RULES, {"safe": 1050}, 1.0396),
        (FALLBACK, {"safe": 1050}, 1.0396),  # SPEC §11: the paper's figures
        (GIVE_WAY, {"safe": 1050}, 1.0661),  # SPEC §11: all safe, more time
    ],
)
def test_the_n2_reference_figures_of_spec_11(rules, counts, inefficiency):
    got, ineff, checked = _figures(rules, SPACE2)
    assert checked == 1050 and got == counts and round(ineff, 4) == inefficiency


@pytest.mark.parametrize("engine", ["explicit", "simulate", "kernel", "auto"])
def test_check_safety_flies_holds_on_the_engines_that_have_them(tmp_path, capsys, engine):
    import json

    from checkers.cli.check_safety import main

    if engine == "kernel":
        pytest.importorskip("numba")
    argv = ["--n", "2", "--rules", str(_rules_file(tmp_path, "give_way")), "--json", "--no-progress", "--engine", engine]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["outcomes"]["safe"] == 1050 and round(doc["inefficiency"], 4) == 1.0661


def _rules_file(tmp_path, hold: str):
    path = tmp_path / f"hold-{hold}.toml"
    path.write_text(f'hold = "{hold}"\n')
    return path


def test_engines_without_holds_refuse_them_with_the_reason(tmp_path, capsys):
    from checkers.cli.prove_pairwise import main as prove_pairwise

    # The pairwise proof assumes every step flies an edge: one line, exit 2.
    assert prove_pairwise(["--rules", str(_rules_file(tmp_path, "fallback"))]) == 2
    err = capsys.readouterr().err
    assert "the pairwise proof covers hold = 'never' only, not 'fallback'" in err and len(err.strip().splitlines()) == 1
    # The vectorised explorer step declines holds: the explorer takes its generic path, and the
    # summary engine (the vectorised explorer alone) refuses them with the reason.
    from checkers.cli.check_safety import main

    assert main(["--n", "2", "--rules", str(_rules_file(tmp_path, "give_way")), "--engine", "summary"]) == 2
    err = capsys.readouterr().err
    assert "vectorised step does not encode holds (hold = 'give_way'" in err and len(err.strip().splitlines()) == 1
    assert ImplicitResolver(rules=GIVE_WAY).batch(HEX2) is None
    assert ImplicitResolver(rules=FALLBACK).batch(HEX2) is None
