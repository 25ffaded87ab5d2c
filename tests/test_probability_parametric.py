"""``check-probability --parametric``: P_LoS(c) and P_FE(c) as exact polynomials in p.

Pinned here: the polynomials at p = 1/10 against the exact engine's rationals on every
N = 2 configuration; the compiled (modular, CRT) path against the plain Python-integer
backward induction; the identity tying the p^0 and p^1 coefficients to the one-delay
schedules of the worst-case definition (and the worst-case engine's witnesses); p* and
its certificate by evaluating the exact mean on either side; Storm's parametric engine
against ours; the polynomial algebra on hand-made cases; the command's inputs and outputs.
"""

from __future__ import annotations

import json
from fractions import Fraction

import pytest

from models.disturbance import Delays, fly, schedules
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION
from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.cli import check_probability, export_model
from checkers.probability.base import ProbabilityRequest, engine_named, run_probabilities
from checkers.probability.chain import compiled_chain, kernel_arguments
from checkers.probability.parametric import chain_polynomials, moduli_for
from checkers.probability.polynomial import (
    derivative,
    enclosure,
    evaluate,
    odd_part,
    p_star,
    roots_in,
    sturm_sequence,
    trim,
)

LATTICE = parse_lattice("hex:2")


def space(n: int) -> ConfigurationSpace:
    return ConfigurationSpace(LATTICE, n, min_len=4)


def request(n: int, *, indices=None, resolver: str = "implicit", parametric=None, ps=()) -> ProbabilityRequest:
    sp = space(n)
    return ProbabilityRequest(lattice=LATTICE, space=sp, resolver=make_resolver(resolver), resolver_name=resolver,
                              fuel=20, min_len=4, indices=range(len(sp)) if indices is None else indices,
                              p_delay=tuple(Fraction(p) for p in ps), exact=bool(ps), parametric=parametric)


def polynomials(n: int, indices=None, engine: str = "exact") -> dict:
    req = request(n, indices=indices, parametric="delay")
    return {r.index: r for r in engine_named(engine, req).results(req)}


def run_cli(capsys, *argv):
    code = check_probability.main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


# -- the polynomials against the point engine -----------------------------------------
def test_polynomials_at_one_tenth_equal_the_exact_rationals_on_every_two_aircraft_configuration():
    polys = polynomials(2)
    req = request(2, ps=("1/10",))
    point = {r.index: r for r in engine_named("exact", req).results(req)}
    assert len(polys) == len(point) == 1050
    tenth = Fraction(1, 10)
    for index, r in polys.items():
        assert all(type(c) is int for c in r.los_polynomial + r.fe_polynomial)
        assert r.los_polynomial == trim(r.los_polynomial) and r.fe_polynomial == trim(r.fe_polynomial)
        assert evaluate(r.los_polynomial, tenth) == point[index].exact_los[0], index
        assert evaluate(r.fe_polynomial, tenth) == point[index].exact_fe[0], index
    # at p = 1 nothing moves: every configuration ends in a fuel emergency
    assert all(evaluate(r.los_polynomial, 1) == 0 and evaluate(r.fe_polynomial, 1) == 1 for r in polys.values())


@pytest.mark.parametrize("n, k", [(2, 30), (3, 6), pytest.param(4, 2, marks=pytest.mark.slow)])
def test_compiled_modular_path_equals_the_plain_integer_induction(n, k):
    sp = space(n)
    indices = sp.sample_indices(k, 7)
    polys = polynomials(n, indices)
    resolver = make_resolver("implicit")
    args = kernel_arguments(sp, resolver, 20)
    for index in indices:
        chain = compiled_chain(Scenario.of(LATTICE, sp.unrank(index)), resolver, fuel=20, arguments=args)
        assert chain_polynomials(chain) == (polys[index].los_polynomial, polys[index].fe_polynomial), index
    assert len(indices) == k


def test_moduli_cover_the_bound():
    assert moduli_for(0.0) == 1 and moduli_for(2.0**62) == 1 and moduli_for(2.0**63) == 2
    assert moduli_for(3.0**80) == 2 and moduli_for(3.0**100) == 3
    with pytest.raises(ValueError):
        moduli_for(1e300)


def test_reference_path_resolver_gives_the_same_polynomials_as_the_point_engine():
    # look-ahead 2 rules are not compiled: the plain path (reference_chain + Python integers)
    from dataclasses import replace as dc_replace

    from resolvers.implicit import ImplicitResolver
    from resolvers.rules import DEFAULT_RULES

    resolver = ImplicitResolver(rules=dc_replace(DEFAULT_RULES, name="lookahead-2", lookahead=2))
    sp = space(2)
    indices = [0, 17, 400]
    common = dict(lattice=LATTICE, space=sp, resolver=resolver, resolver_name="implicit", fuel=20, min_len=4,
                  indices=indices)
    req = ProbabilityRequest(**common, p_delay=(), parametric="delay")
    engine = engine_named("exact", req)
    polys = {r.index: r for r in engine.results(req)}
    assert engine.stats()["path"] == "reference"
    req2 = ProbabilityRequest(**common, p_delay=(Fraction(1, 20),), exact=True)
    for r in engine_named("exact", req2).results(req2):
        assert evaluate(polys[r.index].los_polynomial, Fraction(1, 20)) == r.exact_los[0]
        assert evaluate(polys[r.index].fe_polynomial, Fraction(1, 20)) == r.exact_fe[0]
    assert len(polys) == 3


# -- the identity -----------------------------------------------------------------------
def _identity_case(sp, index, resolver, polys):
    """Check c_0 and c_1 of P_LoS and P_FE against the one-delay schedules; returns (safe?, count)."""
    scenario = Scenario.of(LATTICE, sp.unrank(index))
    policy = resolver.disturbed_policy(scenario)
    runs = list(schedules(scenario, policy, fuel=20, budget=1))
    undisturbed = runs[0][1]
    assert runs[0][0] == ()
    one = [run for sched, run in runs[1:]]
    # the undisturbed run's airborne aircraft-steps: the (1-p) factors of its weight
    steps = sum(len(undisturbed.states[t].airborne) for t in range(undisturbed.end_t))
    r = polys[index]
    out = {}
    for kind, poly in ((LOSS_OF_SEPARATION, r.los_polynomial), (FUEL_EMERGENCY, r.fe_polynomial)):
        c0 = poly[0]
        c1 = poly[1] if len(poly) > 1 else 0
        base = int(undisturbed.outcome == kind)
        count = sum(run.outcome == kind for run in one)
        assert c0 == base, (index, kind)
        assert c1 == count - base * steps, (index, kind, c1, count, steps)  # the general identity
        out[kind] = (base, count)
    return out


def _identity(n, indices, robust_check=True):
    from checkers.robustness.search import RobustSearch

    sp = space(n)
    resolver = make_resolver("implicit")
    polys = polynomials(n, indices)
    search = RobustSearch(LATTICE, resolver, fuel=20)
    safe = unsafe = 0
    for index in indices:
        out = _identity_case(sp, index, resolver, polys)
        base, count = out[LOSS_OF_SEPARATION]
        if base == 0:  # the identity: c_1 is the count itself
            safe += 1
            assert (polys[index].los_polynomial + (0,))[1] == count
        else:
            unsafe += 1
        if robust_check:  # the worst-case engine: a LoS within one delay iff c_0 = 1 or c_1 > 0
            w = search.result(sp.unrank(index), Delays(1)).witnesses
            assert (w.loss_of_separation is not None) == (base == 1 or count > 0), index
            if w.loss_of_separation:
                assert fly(Scenario.of(LATTICE, sp.unrank(index)), resolver.disturbed_policy(
                    Scenario.of(LATTICE, sp.unrank(index))), fuel=20,
                    schedule=w.loss_of_separation).outcome == LOSS_OF_SEPARATION
    return safe, unsafe


def test_p1_coefficient_counts_the_one_delay_schedules_ending_in_los_two_aircraft_sample():
    safe, unsafe = _identity(2, space(2).sample_indices(80, 3))
    assert safe == 80 and unsafe == 0  # every undisturbed N = 2 run is safe


def test_p1_identity_on_a_seeded_three_aircraft_sample():
    safe, _ = _identity(3, space(3).sample_indices(10, 5))
    assert safe == 10


def test_general_identity_where_the_undisturbed_run_loses_separation():
    # N = 4 has undisturbed losses of separation (130 under the paper's rules): c_0 = 1 and
    # c_1 = (one-delay schedules ending in LoS) - (airborne aircraft-steps of the undisturbed run)
    sp = space(4)
    resolver = make_resolver("implicit")
    found = []
    for index in range(0, len(sp), 7):
        sc = Scenario.of(LATTICE, sp.unrank(index))
        if fly(sc, resolver.disturbed_policy(sc), fuel=20).outcome == LOSS_OF_SEPARATION:
            found.append(index)
            if len(found) == 2:
                break
    assert len(found) == 2
    polys = polynomials(4, found)
    for index in found:
        out = _identity_case(sp, index, resolver, polys)
        assert out[LOSS_OF_SEPARATION][0] == 1


@pytest.mark.slow
def test_p1_identity_on_every_two_aircraft_configuration():
    safe, unsafe = _identity(2, list(range(1050)))
    assert safe == 1050


# -- p* ---------------------------------------------------------------------------------
def test_p_star_of_the_two_aircraft_mean_is_certified_by_evaluation():
    req = request(2, parametric="delay")
    report = run_probabilities(engine_named("exact", req), req)
    mean, _ = report.mean_polynomials()
    for target in (Fraction(1, 100), Fraction(1, 1000), Fraction(1, 10000)):
        star = p_star(mean, target)
        lo, hi = star.value, star.upper
        assert 0 < lo < hi and hi - lo <= lo / 10**6
        assert evaluate(mean, lo) <= target < evaluate(mean, hi)
        # no crossing below lo: the Sturm count of the odd part on (0, lo] is 0
        assert star.certificate["sturm_roots_in_(0,lo]"] == 0
        grid = [lo * j / 64 for j in range(65)]
        assert all(evaluate(mean, x) <= target for x in grid)


def test_p_star_hand_made_cases():
    # P = 2p - p^2, R = 3/4: P - R = -(p - 1/2)(p - 3/2): p* = 1/2 exactly
    s = p_star((0, 2, -1), Fraction(3, 4))
    assert s.value == Fraction(1, 2) and s.exact
    # Q = (p - 1/4)^2 (p - 3/4) touches 0 at 1/4 (no sign change) and crosses at 3/4
    q = (Fraction(-3, 64), Fraction(7, 16), Fraction(-5, 4), 1)
    target = Fraction(1, 10)
    s = p_star(tuple(c + (target if j == 0 else 0) for j, c in enumerate(q)), target)
    assert s.value == Fraction(3, 4) and s.exact
    assert p_star((Fraction(1, 2),), Fraction(1, 10)).value is None  # P(0) > R already
    assert p_star((0, 1, -1), Fraction(1, 2)).value == 1  # p - p^2 <= 1/4 < 1/2 everywhere
    s = p_star((0, 3), Fraction(1, 7))  # 3p = 1/7 at p = 1/21: not dyadic, bracketed
    assert s.value < Fraction(1, 21) <= s.upper and s.upper - s.value <= s.value / 10**6


def test_polynomial_algebra():
    p = (1, 0, -3, 2)  # 1 - 3p^2 + 2p^3 = (p - 1)^2 (2p + 1)
    assert derivative(p) == (0, -6, 6) and derivative((5,)) == (0,)
    assert evaluate(p, Fraction(1, 2)) == Fraction(1, 2)
    assert odd_part(p) == (Fraction(1, 2), 1)  # the simple factor p + 1/2, monic
    lo, hi = enclosure(p, 0, 1)
    xs = [Fraction(j, 50) for j in range(51)]
    assert all(lo <= evaluate(p, x) <= hi for x in xs)
    assert lo <= 0 <= hi and hi == 1  # the end point p = 0 is a Bernstein coefficient
    seq = sturm_sequence((Fraction(-1, 4), 0, 1))  # p^2 - 1/4: roots ±1/2
    assert roots_in(seq, Fraction(0), Fraction(1)) == 1 and roots_in(seq, Fraction(-1), Fraction(1)) == 2
    assert trim([0, 0]) == (0,) and trim([1, 2, 0]) == (1, 2)


# -- Storm ------------------------------------------------------------------------------
def _storm_or_skip():
    pytest.importorskip("stormpy")
    from checkers.probability.storm import parametric_refusal

    why = parametric_refusal()
    if why is not None:
        pytest.skip(why)


def test_storm_parametric_equals_ours_on_a_two_aircraft_sample():
    _storm_or_skip()
    indices = sorted(set(space(2).sample_indices(4, 11)) | {9})
    ours, storm = polynomials(2, indices), polynomials(2, indices, engine="storm")
    assert ours[9].los_polynomial == (0,)  # Storm's constant rational function, read too
    for index in indices:
        assert storm[index].decided
        assert storm[index].los_polynomial == ours[index].los_polynomial
        assert storm[index].fe_polynomial == ours[index].fe_polynomial
    assert len(indices) == 5


@pytest.mark.slow
def test_storm_parametric_equals_ours_on_every_two_aircraft_configuration():
    _storm_or_skip()
    ours, storm = polynomials(2), polynomials(2, engine="storm")
    assert len(storm) == 1050
    assert all(storm[i].los_polynomial == ours[i].los_polynomial and storm[i].fe_polynomial == ours[i].fe_polynomial
               for i in ours)


# -- the command ------------------------------------------------------------------------
@pytest.mark.parametrize("argv, words", [
    (["--target", "0"], "must be in (0, 1)"),
    (["--target", "1.5"], "outside [0, 1]"),
    (["--target", "1"], "must be in (0, 1)"),
    (["--parametric", "--p-delay", "0.1"], "takes no --p-delay"),
    (["--target", "0.01", "--p-delay", "0.1"], "takes no --p-delay"),
    (["--parametric", "--engine", "simulate"], "cannot give it as a function of p"),
    (["--parametric", "lost"], "needs SPEC §13 (lost coordination messages)"),
    (["--parametric", "wind"], "the parameter is 'delay'"),
    (["--parametric", "--max-p", "0.1"], "use --target R"),
    (["--parametric", "--exact"], "exact already"),
    (["--at", "0.1", "--p-delay", "0.1"], "give --parametric too"),
    ([], "give --p-delay P"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, words):
    code, out, err = run_cli(capsys, "--n", "2", *argv)
    assert code == 2, err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err and out == ""


def test_results_and_json_summary(capsys, tmp_path):
    out_file = tmp_path / "r.jsonl"
    code, out, err = run_cli(capsys, "--n", "2", "--target", "1/1000", "--sample", "6", "--seed", "2", "--at", "1/10",
                             "--results", str(out_file), "--json", "--no-progress")
    assert code == 0, err
    doc = json.loads(out)
    lines = [json.loads(x) for x in out_file.read_text().splitlines()]
    assert len(lines) == doc["configurations"] == 6
    total = [Fraction(0)] * 41
    for line in lines:
        assert all(type(c) is int for c in line["p_los_polynomial"] + line["p_fe_polynomial"])
        for j, c in enumerate(line["p_los_polynomial"]):
            total[j] += c
        if line["p_star"] is not None:
            lo, hi = Fraction(line["p_star"]), Fraction(line["p_star_upper"])
            assert evaluate(line["p_los_polynomial"], lo) <= Fraction(1, 1000)
            assert line["p_star_exact"] or evaluate(line["p_los_polynomial"], hi) > Fraction(1, 1000)
    mean = trim([c / 6 for c in total])
    assert [Fraction(x) for x in doc["p_loss_of_separation_polynomial"]] == list(mean)
    star = Fraction(doc["p_star"])
    assert evaluate(mean, star) <= Fraction(1, 1000) < evaluate(mean, Fraction(doc["p_star_upper"]))
    assert doc["at"]["p_loss_of_separation_derivative"] == \
        f"{evaluate(derivative(mean), Fraction(1, 10)).numerator}/{evaluate(derivative(mean), Fraction(1, 10)).denominator}"
    code, text, _ = run_cli(capsys, "--n", "2", "--target", "1/1000", "--sample", "6", "--seed", "2", "--no-progress")
    assert code == 0 and "p* for R = 0.001" in text and "Sturm sequence" in text


def test_zero_polynomial_is_a_list_of_one_zero(capsys, tmp_path):
    # a configuration whose aircraft can never meet: P_LoS = 0 for every p
    polys = polynomials(2)
    zeros = [i for i, r in polys.items() if r.los_polynomial == (0,)]
    assert zeros, "expected some N = 2 configurations that cannot lose separation"
    out_file = tmp_path / "z.jsonl"
    code, _, err = run_cli(capsys, "--n", "2", "--parametric", "--results", str(out_file), "--no-progress", "--json")
    assert code == 0, err
    by_index = {json.loads(x)["index"]: json.loads(x) for x in out_file.read_text().splitlines()}
    assert by_index[zeros[0]]["p_los_polynomial"] == [0]


def test_export_model_parametric_leaves_p_undefined(capsys, tmp_path):
    path = tmp_path / "c.prism"
    assert export_model.main(["--format", "prism", "--parametric", "--n", "2", "--index", "0", "-o", str(path)]) == 0
    text = path.read_text()
    assert "const double p;" in text and "const double p =" not in text
    capsys.readouterr()
    assert export_model.main(["--format", "prism", "--parametric", "--p-delay", "0.1", "--n", "2", "--index",
                              "0"]) == 2
    assert "takes no --p-delay" in capsys.readouterr().err


# -- the likeliest LoS history (Viterbi) -----------------------------------------------
def test_likeliest_history_is_the_most_probable_of_the_short_schedules_and_replays(capsys, tmp_path):
    from checkers.cli import check_trace
    from checkers.probability.parametric import configuration_chain, likeliest_schedule

    p = Fraction(1, 10)
    req = request(2, parametric="delay")
    resolver = req.resolver
    checked = 0
    for index in space(2).sample_indices(25, 13):
        found = likeliest_schedule(configuration_chain(req, index), p)
        scenario = Scenario.of(LATTICE, space(2).unrank(index))
        policy = resolver.disturbed_policy(scenario)

        def probability(run):  # p^K (1-p)^L of the history flown
            late = sum(len(d) for d in run.delayed)
            steps = sum(len(run.states[t].airborne) for t in range(run.end_t))
            return p**late * (1 - p) ** (steps - late)

        brute = [probability(run) for _, run in schedules(scenario, policy, fuel=20, budget=2)
                 if run.outcome == LOSS_OF_SEPARATION]
        if found.schedule is None:
            assert not brute
            continue
        run = fly(scenario, policy, fuel=20, schedule=found.schedule)
        assert run.outcome == LOSS_OF_SEPARATION and probability(run) == found.probability
        if len(found.schedule) <= 2:
            assert found.probability == max(brute)
        else:
            assert found.probability >= max(brute, default=0)
        checked += 1
    assert checked >= 10
    trace = tmp_path / "likeliest.json"
    code, out, err = run_cli(capsys, "--n", "2", "--parametric", "--likeliest", "1/10", "--trace", str(trace),
                             "--sample", "30", "--seed", "4", "--json", "--no-progress")
    assert code == 0, err
    best = json.loads(out)["likeliest_los"]
    assert best["trace"] == str(trace) and Fraction(best["probability"]) > 0
    assert check_trace.main([str(trace)]) == 0
    assert "reproduces" in capsys.readouterr().out
    code, _, err = run_cli(capsys, "--n", "2", "--p-delay", "0.1", "--likeliest", "0.1")
    assert code == 2 and "goes with --parametric" in err


def test_per_configuration_p_star_agrees_with_sturm():
    from checkers.probability.polynomial import p_star_fast

    polys = polynomials(2, space(2).sample_indices(12, 21))
    checked = 0
    for r in polys.values():
        for target in (Fraction(1, 100), Fraction(1, 10000)):
            fast, sturm = p_star_fast(r.los_polynomial, target), p_star(r.los_polynomial, target)
            if sturm.value is None:
                assert fast.value is None
                continue
            assert fast.value <= sturm.upper and sturm.value <= fast.upper  # both bracket the one p*
            assert evaluate(r.los_polynomial, fast.value) <= target
            assert fast.exact or evaluate(r.los_polynomial, fast.upper) > target
            checked += 1
    assert checked >= 12
    # hand-made: a touching root at 1/4 before the crossing at 3/4 (needs a split or Sturm)
    q = (Fraction(-3, 64), Fraction(7, 16), Fraction(-5, 4), 1)
    target = Fraction(1, 10)
    s = p_star_fast(tuple(c + (target if j == 0 else 0) for j, c in enumerate(q)), target)
    assert s.value <= Fraction(3, 4) <= s.upper


def test_api_probability_polynomials():
    from checkers import api

    rep = api.probability_polynomials(2, sample=5, seed=1)
    assert len(rep.per_configuration) == 5 and rep.complete
    total = [Fraction(0)] * 41
    for los, _ in rep.per_configuration.values():
        for j, c in enumerate(los):
            total[j] += c
    assert rep.mean_los == trim([c / 5 for c in total])
    x = Fraction(1, 20)
    lo, hi = api.polynomial_bounds(rep.mean_los, 0, x)
    assert lo <= api.polynomial_value(rep.mean_los, x) <= hi
    assert api.polynomial_derivative((0, 3, 1)) == (3, 2)
    assert api.largest_tolerable_p(rep.mean_los, Fraction(1, 100)).value > 0
    from models.errors import OptionError

    with pytest.raises(OptionError, match="cannot give it as a function of p"):
        api.probability_polynomials(2, sample=2, engine="simulate")


def test_parametric_interrupt_keeps_the_records_and_exits_130(capsys, tmp_path, monkeypatch):
    from .helpers import interrupt_exact_engine_after

    interrupt_exact_engine_after(monkeypatch, 3)
    out_file = tmp_path / "r.jsonl"
    code, out, err = run_cli(capsys, "--n", "2", "--target", "1/100", "--workers", "2", "--results", str(out_file),
                             "--json", "--no-progress")
    assert code == 130 and "interrupted after 3 of 1,050" in err
    doc = json.loads(out)
    assert doc["complete"] is False and doc["configurations"] == 3 and "p_star" not in doc
    assert len(out_file.read_text().splitlines()) == 3


def test_workers_threads_give_the_same_polynomials():
    indices = space(3).sample_indices(10, 8)
    one = polynomials(3, indices)
    req = request(3, indices=indices, parametric="delay")
    req = ProbabilityRequest(**{**req.__dict__, "workers": 2})
    two = {r.index: r for r in engine_named("exact", req).results(req)}
    assert list(two) == list(indices)
    assert all(one[i].los_polynomial == two[i].los_polynomial and one[i].fe_polynomial == two[i].fe_polynomial
               for i in indices)


def test_storm_without_a_parametric_builder_is_refused_in_one_line(capsys, monkeypatch):
    pytest.importorskip("stormpy")
    import stormpy

    from checkers.probability import storm

    monkeypatch.delattr(stormpy, "build_model")  # a wheel without the template family
    why = storm.parametric_refusal()
    assert why is not None and "no parametric model builder" in why
    code, out, err = run_cli(capsys, "--n", "2", "--parametric", "--engine", "storm")
    assert code == 2 and "no parametric model builder" in err and err.count("\n") == 1 and out == ""


def test_an_undecided_configuration_exits_3(capsys, monkeypatch):
    from checkers.probability import exact
    from checkers.probability.base import ConfigProbability

    original = exact.ExactEngine.results

    def one_undecided(self, request):
        for k, r in enumerate(original(self, request)):
            yield ConfigProbability(index=r.index, p_los=(), p_fe=(), decided=False, reason="test") if k == 1 else r

    monkeypatch.setattr(exact.ExactEngine, "results", one_undecided)
    code, out, err = run_cli(capsys, "--n", "2", "--parametric", "--sample", "3", "--seed", "1", "--json")
    assert code == 3 and "could not decide" in err
    assert json.loads(out)["undecided"] == 1
