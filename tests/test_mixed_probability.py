"""check-probability --p-lost Q (SPEC §13): exact P(LoS) under random lost rounds, our engine
against Storm and Monte Carlo at N = 2, and the two ends q = 0 and q = 1."""

from __future__ import annotations

import importlib.util
import json
import random
from fractions import Fraction

import pytest

from models.lattice import hex_lattice
from models.traffic import ConfigurationSpace
from resolvers.mixed import MixedResolver

from checkers.cli.check_probability import main
from checkers.probability.base import ProbabilityRequest, engine_named, run_probabilities

HEX2 = hex_lattice(2)


def _request(equipped, qs, indices, *, exact=False, n=2, options=None):
    space = ConfigurationSpace(HEX2, n)
    return ProbabilityRequest(lattice=HEX2, space=space, resolver=MixedResolver(equipped=equipped),
                              resolver_name="mixed", fuel=20, min_len=4, indices=indices,
                              p_delay=tuple(Fraction(q) for q in qs), exact=exact, lost=True,
                              options=options or {})


def _per_config(engine, request):
    got = {}
    run_probabilities(engine_named(engine, request), request, on_result=lambda r: got.__setitem__(r.index, r))
    return got


def test_the_ends_q0_is_the_fleet_and_q1_is_the_implicit_rules():
    indices = list(range(0, 1050, 7))
    r = _per_config("exact", _request([0, 1], [0, 1], indices))
    assert len(r) == len(indices)
    assert all(x.p_los == (0.0, 0.0) for x in r.values())  # collaborative and implicit are each safe at N = 2
    # one of two equipped: q = 0 is the mixed fleet (108 of 1,050 lose separation), q = 1 the implicit rules
    r = _per_config("exact", _request([0], [0, 1], range(1050)))
    assert sum(x.p_los[0] for x in r.values()) == 108 and sum(x.p_los[1] for x in r.values()) == 0


def test_exact_rationals_and_floats_agree():
    r = _per_config("exact", _request([0, 1], ["1/10"], range(0, 1050, 25), exact=True))
    assert any(x.exact_los[0] > 0 for x in r.values())
    for x in r.values():
        assert abs(float(x.exact_los[0]) - x.p_los[0]) < 1e-12


@pytest.mark.skipif(importlib.util.find_spec("stormpy") is None, reason="stormpy not installed")
@pytest.mark.parametrize("equipped, n, sample", [([0, 1], 2, 120), ([1], 2, 120), ([0, 2], 3, 25)])
def test_storm_agrees_with_our_engine(equipped, n, sample):
    count = ConfigurationSpace(HEX2, n).count
    indices = sorted(random.Random(13).sample(range(count), sample))
    ours = _per_config("exact", _request(equipped, ["0.1", "0.3"], indices, n=n))
    storm = _per_config("storm", _request(equipped, ["0.1", "0.3"], indices, n=n))
    assert len(ours) == len(storm) == sample
    nonzero = 0
    for i in indices:
        for a, b in zip(ours[i].p_los + ours[i].p_fe, storm[i].p_los + storm[i].p_fe):
            assert abs(a - b) < 1e-9
        nonzero += ours[i].p_los[0] > 0
    assert nonzero > 0


def test_monte_carlo_agrees_within_its_interval():
    indices = [8, 16, 26, 34, 37]
    ours = _per_config("exact", _request([0, 1], ["0.2"], indices))
    sim = _per_config("simulate", _request([0, 1], ["0.2"], indices, options={"runs": 2000, "seed": 1,
                                                                           "confidence": 0.999}))
    for i in indices:
        lo, hi = sim[i].interval_los[0]
        assert lo <= ours[i].p_los[0] <= hi and ours[i].p_los[0] > 0


def test_cli_json_and_records(tmp_path, capsys):
    results = tmp_path / "r.jsonl"
    code = main(["--n", "2", "--p-lost", "1/10", "--resolver", "collaborative", "--json", "--no-progress",
                 "--sample", "50", "--results", str(results)])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["p_lost_exact"] == "1/10" and doc["disturbance"] == {"kind": "lost"}
    assert doc["equipage"] == {"equipped": [0, 1]} and "p_delay" not in doc
    lines = [json.loads(x) for x in results.read_text().splitlines()]
    assert len(lines) == 50 and all("p_lost" in x and "p_loss_of_separation" in x for x in lines)
    # the text table names the loss probability too, not a delay's
    assert main(["--n", "2", "--p-lost", "1/10", "--resolver", "collaborative", "--no-progress", "--sample", "5"]) == 0
    text = capsys.readouterr().out
    assert "  p_lost " in text and "p_delay" not in text and "lost-round branches" in text


@pytest.mark.parametrize("argv, why", [
    (["--p-lost", "0.1"], "give --resolver collaborative or --equipped LIST"),
    (["--p-lost", "0.1", "--p-delay", "0.1", "--resolver", "collaborative"], "two disturbances"),
    (["--p-lost", "-0.1", "--resolver", "collaborative"], "outside [0, 1]"),
    (["--p-lost", "2", "--resolver", "collaborative"], "outside [0, 1]"),
    (["--p-lost", "0.1", "--equipped", "0,0"], "listed twice"),
    (["--p-lost", "0.1", "--equipped", "0", "--resolver", "strategic"], "not 'strategic'"),
])
def test_bad_input_one_line_exit_2(capsys, argv, why):
    assert main(["--n", "2", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert why in err and len(err.strip().splitlines()) == 1


@pytest.mark.skipif(importlib.util.find_spec("stormpy") is None, reason="stormpy not installed")
@pytest.mark.parametrize("argv, equipped", [(["--resolver", "collaborative"], [0, 1]), (["--equipped", "0"], [0])])
def test_prism_export_with_lost_rounds_round_trips_through_stormpy(tmp_path, capsys, argv, equipped):
    import stormpy

    from checkers.cli import export_model

    path = tmp_path / "c.prism"
    assert export_model.main(["--format", "prism", "--n", "2", "--index", "8", "--p-lost", "1/10", *argv,
                              "-o", str(path)]) == 0
    capsys.readouterr()
    text = path.read_text()
    assert "loses its coordination round" in text and "lost {a" in text
    program = stormpy.parse_prism_program(str(path))
    props = stormpy.parse_properties('P=? [F "los"]; P=? [F "fuel"]', program)
    model = stormpy.build_model(program, props)
    got = [stormpy.model_checking(model, prop).get_value(model.initial_states[0]) for prop in props]
    ours = _per_config("exact", _request(equipped, ["1/10"], [8]))[8]
    assert got[0] == pytest.approx(ours.p_los[0], abs=1e-9) and got[1] == pytest.approx(ours.p_fe[0], abs=1e-9)
    assert got[0] > 0


def test_the_curve_against_q_is_the_engine_at_every_q():
    """probability_curves(lost=True), which draws docs/mixed.md's curve: the fleet's means at
    each q; at N = 2 one of two equipped is 108/1,050 at q = 0 (SPEC §13) and 0 at q = 1."""
    from checkers.probability.curves import probability_curves

    qs = [Fraction(0), Fraction(1, 2), Fraction(1)]
    (everyone, one) = probability_curves(HEX2, resolvers=["collaborative", "mixed:0"], ns=[2], ps=qs, lost=True)
    assert everyone["configurations"] == one["configurations"] == 1050
    assert one["p_loss_of_separation"][0] == pytest.approx(108 / 1050) and one["p_loss_of_separation"][2] == 0
    assert everyone["p_loss_of_separation"][0] == 0 and everyone["p_loss_of_separation"][2] == 0
    direct = _per_config("exact", _request([0, 1], [Fraction(1, 2)], range(1050)))
    assert everyone["p_loss_of_separation"][1] == pytest.approx(sum(r.p_los[0] for r in direct.values()) / 1050)


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("stormpy") is None, reason="stormpy not installed")
@pytest.mark.parametrize("equipped", [[0, 1], [0], [1]])
def test_storm_agrees_with_our_engine_on_every_two_aircraft_configuration(equipped):
    """Issue 29's bar: every N = 2 configuration, each fleet of two aircraft, to 1e-9."""
    ours = _per_config("exact", _request(equipped, ["0.1", "0.3"], range(1050)))
    storm = _per_config("storm", _request(equipped, ["0.1", "0.3"], range(1050)))
    assert len(ours) == len(storm) == 1050
    for i in range(1050):
        for a, b in zip(ours[i].p_los + ours[i].p_fe, storm[i].p_los + storm[i].p_fe):
            assert abs(a - b) < 1e-9, (equipped, i)
    assert sum(ours[i].p_los[0] > 0 for i in range(1050)) > 0
