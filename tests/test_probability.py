"""Probabilities under random delays (SPEC §10): the engines against each other and against the definition.

Pinned here: the compiled chain against the Python transition function state by state;
the compiled floats against the plain recursion; the exact rationals against the floats
and against the recursion in Fractions; ``exact`` against Storm on every N = 2 configuration
and a seeded N = 3 sample (all of N = 3 with ``--run-slow``); the Monte Carlo interval
around the exact value; p = 0 against ``check-safety``; p = 1; the command's inputs,
outputs and exit codes.
"""

from __future__ import annotations

import json
from fractions import Fraction

import pytest

from models.lattice import parse_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.cli import check_probability
from checkers.probability.base import ProbabilityRequest, engine_named, parse_probabilities, run_probabilities
from checkers.probability.chain import compiled_chain, reference_chain, solve_exact, solve_floats
from checkers.probability.reference import recursive_probabilities

LATTICE = parse_lattice("hex:2")
ALL_GIVE_WAY = "docs/traces/rules-all-give-way.toml"
FIELDS = ("t", "positions", "headings", "moves", "first", "child", "mask")


def space(n: int) -> ConfigurationSpace:
    return ConfigurationSpace(LATTICE, n, min_len=4)


def request(n: int, ps, *, indices=None, resolver: str = "implicit", exact: bool = False, **kw) -> ProbabilityRequest:
    sp = space(n)
    options = {"fuel": 20} if resolver == "strategic" else {}
    return ProbabilityRequest(lattice=LATTICE, space=sp, resolver=make_resolver(resolver, **options),
                              resolver_name=resolver, fuel=20, min_len=4,
                              indices=range(len(sp)) if indices is None else indices,
                              p_delay=tuple(Fraction(p) for p in ps), exact=exact, **kw)


def records(engine: str, req: ProbabilityRequest) -> list:
    return list(engine_named(engine, req).results(req))


def run_cli(capsys, *argv):
    code = check_probability.main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


# -- the chain -----------------------------------------------------------------------
@pytest.mark.parametrize("n, resolver, step", [(2, "implicit", 25), (3, "implicit", 2800), (3, "collaborative", 3500),
                                                (3, "collaborative-greedy", 7000)])
def test_compiled_chain_is_the_python_transition_function_state_by_state(n, resolver, step):
    r = make_resolver(resolver)
    checked = 0
    for index in range(0, len(space(n)), step):
        sc = Scenario.of(LATTICE, space(n).unrank(index))
        ref = reference_chain(sc, r.policy(sc), fuel=20)
        fast = compiled_chain(sc, r, fuel=20)
        for f in FIELDS:
            assert getattr(ref, f).tolist() == getattr(fast, f).tolist(), (index, f)
        checked += 1
    assert checked == len(range(0, len(space(n)), step))


def test_compiled_floats_and_rationals_equal_the_plain_recursion():
    r = make_resolver("implicit")
    checked = 0
    for n, indices in ((2, (0, 7, 525, 1049)), (3, (0, 6920))):
        for index in indices:
            sc = Scenario.of(LATTICE, space(n).unrank(index))
            chain = compiled_chain(sc, r, fuel=20)
            los, fe = solve_floats(chain, [0.05, 0.3])
            for i, p in enumerate((0.05, 0.3)):
                a, b = recursive_probabilities(sc, r.policy(sc), fuel=20, p=p)
                assert los[i] == pytest.approx(a, abs=1e-13) and fe[i] == pytest.approx(b, abs=1e-13)
            if n == 2:  # exact: the same rationals, digit for digit
                assert solve_exact(chain, Fraction(1, 10)) == recursive_probabilities(sc, r.policy(sc), fuel=20,
                                                                                      p=Fraction(1, 10))
            checked += 1
    assert checked == 6


def test_configuration_0_hand_checked():
    """N = 2, configuration 0: the LoS witness of SPEC §10 is aircraft 1 late at t = 0, so
    P_LoS ≥ p(1-p) (aircraft 1 late, aircraft 0 not, in the first step).  At p = 0 the run is
    the undisturbed one (safe); at p = 1 nothing moves and the fuel emergency is certain."""
    sc = Scenario.of(LATTICE, space(2).unrank(0))
    chain = compiled_chain(sc, make_resolver("implicit"), fuel=20)
    los, fe = solve_floats(chain, [0.05, 0.0, 1.0])
    assert los[0] >= 0.05 * 0.95 and los[0] == pytest.approx(0.047619047619, abs=1e-9)
    assert (los[1], fe[1]) == (0.0, 0.0)
    assert (los[2], fe[2]) == (0.0, 1.0)
    assert chain.states == 344 and chain.branches == 1152
    # the first step: 4 branches (none, 0, 1, both late); only "1 late" loses separation
    assert chain.child[:4].tolist()[2] == -1 and -1 not in chain.child[:4].tolist()[:2]


# -- engines against each other -----------------------------------------------------
def test_exact_rationals_equal_the_floats_on_every_two_aircraft_configuration():
    got = records("exact", request(2, ["1/10", "1/3"], exact=True))
    assert len(got) == 1050
    worst = max(abs(float(r.exact_los[i]) - r.p_los[i]) + abs(float(r.exact_fe[i]) - r.p_fe[i])
                for r in got for i in range(2))
    assert worst < 1e-12
    assert sum(1 for r in got if r.exact_los[0] > 0) > 500


def test_exact_and_storm_agree_on_every_two_aircraft_configuration():
    pytest.importorskip("stormpy")
    req = request(2, ["0.05", "1/5"])
    ours, storm = records("exact", req), records("storm", req)
    assert [r.index for r in storm] == list(range(1050)) and all(r.decided for r in storm)
    diff = max(abs(a.p_los[i] - b.p_los[i]) + abs(a.p_fe[i] - b.p_fe[i]) for a, b in zip(ours, storm) for i in range(2))
    assert diff < 1e-9
    assert sum(1 for r in storm if r.p_los[0] > 1e-6) > 500  # not a comparison of zeros


def _agree_n3(indices, resolver="implicit"):
    pytest.importorskip("stormpy")
    req = request(3, ["0.05"], indices=indices, resolver=resolver)
    ours, storm = records("exact", req), records("storm", req)
    assert len(storm) == len(indices) and all(r.decided for r in storm)
    for a, b in zip(ours, storm):
        assert a.index == b.index
        assert abs(a.p_los[0] - b.p_los[0]) < 1e-9 and abs(a.p_fe[0] - b.p_fe[0]) < 1e-9, a.index
    return len(storm)


def test_exact_and_storm_agree_on_a_seeded_three_aircraft_sample():
    assert _agree_n3(space(3).sample_indices(60, 20)) == 60
    assert _agree_n3(space(3).sample_indices(20, 21), resolver="collaborative") == 20


@pytest.mark.slow
def test_exact_and_storm_agree_on_every_three_aircraft_configuration():
    assert _agree_n3(range(13840)) == 13840


def test_storm_exact_mode_gives_the_same_rationals():
    pytest.importorskip("stormpy")
    req = request(2, ["1/10"], indices=[0, 7, 525], exact=True)
    ours, storm = records("exact", req), records("storm", req)
    assert [a.exact_los for a in ours] == [b.exact_los for b in storm]
    assert [a.exact_fe for a in ours] == [b.exact_fe for b in storm]


def test_monte_carlo_interval_covers_the_exact_value():
    indices = [0, 7, 525, 1049]
    req = request(2, ["0.05", "0.2"], indices=indices, options={})
    exact = records("exact", req)
    sim_req = request(2, ["0.05", "0.2"], indices=indices, options={"runs": 400, "seed": 5, "confidence": 0.99})
    sim = records("simulate", sim_req)
    covered = 0
    for a, b in zip(exact, sim):
        for i in range(2):
            lo, hi = b.interval_los[i]
            assert lo <= a.p_los[i] <= hi, (a.index, i, a.p_los[i], (lo, hi))
            assert hi - lo < 0.2
            covered += 1
    assert covered == 8
    # the scenario's pooled interval covers the scenario's exact mean
    rep = run_probabilities(engine_named("simulate", sim_req), sim_req)
    from checkers.probability.base import wilson_interval

    for i in range(2):
        lo, hi = wilson_interval(rep.hits_los[i], rep.runs, 0.99)
        assert lo <= sum(r.p_los[i] for r in exact) / 4 <= hi


# -- edge cases ------------------------------------------------------------------------
def test_p_zero_equals_check_safety_and_p_one_is_a_certain_fuel_emergency(capsys):
    """p = 0 is the undisturbed run: the mean P(LoS), P(FE) are check-safety's fractions (a rule
    set that both loses separation and livelocks); p = 1: nothing ever moves, the state repeats
    until F, every configuration ends in a fuel emergency."""
    from checkers.cli import check_safety

    argv = ["--n", "3", "--rules", ALL_GIVE_WAY, "--sample", "400", "--seed", "3", "--json", "--no-progress"]
    assert check_safety.main(argv + ["--engine", "simulate"]) == 1
    safety = json.loads(capsys.readouterr().out)
    code, out, _ = run_cli(capsys, *argv, "--p-delay", "0,1")
    assert code == 0
    p0, p1 = json.loads(out)
    assert safety["outcomes"]["loss_of_separation"] > 0 and safety["outcomes"]["fuel_emergency"] > 0
    assert p0["configurations"] == safety["configurations"] == 400
    assert p0["p_loss_of_separation"] == pytest.approx(safety["p_loss_of_separation"], abs=1e-12)
    assert p0["p_fuel_emergency"] == pytest.approx(safety["p_fuel_emergency"], abs=1e-12)
    assert (p1["p_loss_of_separation"], p1["p_fuel_emergency"]) == (0.0, 1.0)


def test_p_one_every_configuration_and_resolver():
    checked = 0
    for resolver in ("implicit", "collaborative"):
        for r in records("exact", request(2, ["1"], resolver=resolver, exact=True)):
            assert (r.exact_los[0], r.exact_fe[0]) == (0, 1)
            checked += 1
    assert checked == 2100


def test_a_non_compiled_resolver_goes_through_the_reference_path():
    req = request(2, ["0.1"], indices=[3, 400], resolver="collaborative-dynamic")
    engine = engine_named("exact", req)
    got = list(engine.results(req))
    assert engine.stats()["path"] == "reference"
    r = make_resolver("collaborative-dynamic")
    for rec in got:
        sc = Scenario.of(LATTICE, space(2).unrank(rec.index))
        a, b = recursive_probabilities(sc, r.policy(sc), fuel=20, p=0.1)
        assert rec.p_los[0] == pytest.approx(a, abs=1e-13) and rec.p_fe[0] == pytest.approx(b, abs=1e-13)


# -- the command -------------------------------------------------------------------------
def test_parse_probabilities_reads_decimals_and_fractions_exactly():
    assert parse_probabilities("0.1,1/3,0,1") == (Fraction(1, 10), Fraction(1, 3), Fraction(0), Fraction(1))
    assert parse_probabilities("5e-2") == (Fraction(1, 20),)


@pytest.mark.parametrize("argv, words", [
    (["--p-delay", "1.5"], "outside [0, 1]"),
    (["--p-delay", "-0.1"], "outside [0, 1]"),
    (["--p-delay", "nan"], "not a probability"),
    (["--p-delay", "inf"], "not a probability"),
    (["--p-delay", "1/x"], "not a probability"),
    (["--p-delay", "1/0"], "zero denominator"),
    (["--p-delay", ""], "empty list"),
    (["--p-delay", "0.1,"], "empty probability"),
    (["--p-delay", "0.1,1/10"], "twice"),
    (["--p-delay", "0.1", "--exact", "--engine", "simulate"], "no exact rationals"),
    (["--p-delay", "0.1", "--engine", "nope"], "unknown probability engine"),
    (["--p-delay", "0.1", "--scheduler", "tcp://127.0.0.1:8786"], "no --scheduler"),
    (["--p-delay", "0.1", "--engine", "storm", "--workers", "2"], "one configuration at a time"),
    (["--p-delay", "0.1", "--max-p", "2"], "outside [0, 1]"),
    (["--p-delay", "0.1", "--runs", "5"], "takes no option 'runs'"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, words):
    if "storm" in argv:
        pytest.importorskip("stormpy")
    code, out, err = run_cli(capsys, "--n", "2", *argv)
    assert code == 2, err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err and out == ""


def test_storm_missing_says_how_to_install(capsys, monkeypatch):
    import sys

    from checkers.probability import storm

    monkeypatch.setitem(sys.modules, "stormpy", None)  # import stormpy now raises ImportError
    assert "pip install 'aam-verify[storm]'" in storm.StormEngine().unavailable()
    code, _, err = run_cli(capsys, "--n", "2", "--p-delay", "0.1", "--engine", "storm")
    assert code == 2 and "pip install 'aam-verify[storm]'" in err


def test_results_json_and_max_p(capsys, tmp_path):
    out_file = tmp_path / "r.jsonl"
    code, out, _ = run_cli(capsys, "--n", "2", "--p-delay", "1/10,0.2", "--exact", "--sample", "25", "--seed", "4",
                           "--results", str(out_file), "--json", "--max-p", "0.01")
    assert code == 1  # the scenario's P(LoS) exceeds 0.01
    docs = json.loads(out)
    assert [d["p_delay_exact"] for d in docs] == ["1/10", "1/5"] and all(d["verdict"] == "exceeds" for d in docs)
    for d in docs:
        for key in ("n", "p_delay", "configurations", "p_loss_of_separation", "p_fuel_emergency", "engine"):
            assert key in d
        assert d["configurations"] == 25 and d["engine"] == "exact"
        assert float(Fraction(d["p_loss_of_separation_exact"])) == pytest.approx(d["p_loss_of_separation"], abs=1e-12)
    lines = [json.loads(x) for x in out_file.read_text().splitlines()]
    assert len(lines) == 50
    assert {k for k in lines[0]} >= {"index", "aircraft", "p_loss_of_separation", "p_fuel_emergency",
                                     "p_loss_of_separation_exact"}
    assert sorted({x["index"] for x in lines}) == space(2).sample_indices(25, 4)
    for x in lines:
        num, den = map(int, x["p_loss_of_separation_exact"].split("/"))
        assert num / den == pytest.approx(x["p_loss_of_separation"], abs=1e-12)
    mean = sum(x["p_loss_of_separation"] for x in lines if x["p_delay_exact"] == "1/10") / 25
    assert mean == pytest.approx(docs[0]["p_loss_of_separation"], abs=1e-12)
    code, out, _ = run_cli(capsys, "--n", "2", "--p-delay", "0.1", "--sample", "25", "--seed", "4", "--max-p", "0.5")
    assert code == 0 and "WITHIN" in out
    code, out, _ = run_cli(capsys, "--n", "2", "--p-delay", "0.1", "--sample", "25", "--seed", "4")
    assert code == 0 and "WITHIN" not in out and "EXCEEDS" not in out


def test_interrupt_keeps_the_records_and_exits_130(capsys, tmp_path, monkeypatch):
    from .helpers import interrupt_exact_engine_after

    interrupt_exact_engine_after(monkeypatch, 3)
    out_file = tmp_path / "r.jsonl"
    code, out, err = run_cli(capsys, "--n", "2", "--p-delay", "0.1", "--results", str(out_file), "--json")
    assert code == 130 and "interrupted after 3 of 1,050" in err
    doc = json.loads(out)
    assert doc["complete"] is False and doc["configurations"] == 3
    assert len(out_file.read_text().splitlines()) == 3


def test_workers_threads_give_the_same_figures():
    one = records("exact", request(3, ["0.05"], indices=range(600)))
    two = records("exact", request(3, ["0.05"], indices=range(600), workers=2))
    assert [r.index for r in two] == list(range(600))
    assert [r.p_los for r in one] == [r.p_los for r in two]


# -- the PRISM export ----------------------------------------------------------------------
@pytest.mark.parametrize("n, index, p, resolver", [(2, 0, "1/20", "implicit"), (2, 611, "0.3", "collaborative"),
                                                    (2, 5, "1", "implicit"), (2, 7, "0.2", "strategic")])
def test_prism_export_round_trips_through_stormpy(tmp_path, capsys, n, index, p, resolver):
    stormpy = pytest.importorskip("stormpy")
    from checkers.cli import export_model

    path = tmp_path / "c.prism"
    assert export_model.main(["--format", "prism", "--n", str(n), "--index", str(index), "--p-delay", p,
                              "--resolver", resolver, "-o", str(path)]) == 0
    capsys.readouterr()
    text = path.read_text()
    assert 'label "los"' in text and 'label "fuel"' in text and "decides" in text
    program = stormpy.parse_prism_program(str(path))  # Storm's own PRISM parser
    assert not program.has_undefined_constants
    props = stormpy.parse_properties('P=? [F "los"]; P=? [F "fuel"]', program)
    model = stormpy.build_model(program, props)  # Storm's default settings
    assert len(model.initial_states) == 1
    got = [stormpy.model_checking(model, prop).get_value(model.initial_states[0]) for prop in props]
    ours = records("exact", request(n, [p], indices=[index], resolver=resolver))[0]
    assert got[0] == pytest.approx(ours.p_los[0], abs=1e-9) and got[1] == pytest.approx(ours.p_fe[0], abs=1e-9)
    if p != "1" and resolver != "strategic":
        sc = Scenario.of(LATTICE, space(n).unrank(index))
        assert model.nr_states == compiled_chain(sc, make_resolver(resolver), fuel=20).states + 3
    if resolver == "strategic":
        assert "c1 : [0..20] init 0;" in text  # plan-following: the progress is state
    assert got[0] > 0 or p == "1"


def test_prism_export_refuses_what_it_cannot_write(capsys):
    from checkers.cli import export_model

    for argv, words in ((["--n", "2", "--p-delay", "0.1"], "--index"), (["--n", "2", "--index", "0"], "--p-delay"),
                        (["--n", "2", "--index", "0", "--p-delay", "nan"], "not a probability"),
                        (["--n", "2", "--index", "1050", "--p-delay", "0.1"], "1,050 configurations")):
        assert export_model.main(["--format", "prism", *argv]) == 2
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1


def test_plan_following_strategic_chain_equals_the_recursion_and_storm():
    """The strategic resolver under delays follows its plan by each aircraft's progress
    (SPEC §10): its chain carries the progress, and agrees with the plain recursion and Storm."""
    req = request(2, ["0.1"], indices=[0, 7], resolver="strategic")
    r = make_resolver("strategic", fuel=20)
    got = records("exact", req)
    for rec in got:
        sc = Scenario.of(LATTICE, space(2).unrank(rec.index))
        policy = r.disturbed_policy(sc)
        a, b = recursive_probabilities(sc, policy, fuel=20, p=0.1)
        assert rec.p_los[0] == pytest.approx(a, abs=1e-13) and rec.p_fe[0] == pytest.approx(b, abs=1e-13)
        assert reference_chain(sc, policy, fuel=20).progress is not None
    assert got[0].p_los[0] > 0.05
    if __import__("importlib").util.find_spec("stormpy") is not None:
        storm = records("storm", req)
        assert all(abs(a.p_los[0] - b.p_los[0]) < 1e-9 for a, b in zip(got, storm))


def test_compare_resolvers_probability_section(tmp_path):
    """compare-resolvers --p-delay: the figure, the JSON and the section, per resolver (the
    strategic one on its small sample), with the figures check-probability gives."""
    from checkers.report.compare import probability_section

    index = tmp_path / "index.md"
    index.write_text("# report\n")
    curves = probability_section(tmp_path, index, LATTICE, ns=[2], ps=parse_probabilities("0,0.1"), fuel=20,
                                 min_len=4, sample=20, seed=2, strategic_sample=3)
    assert [(c["resolver"], c["configurations"]) for c in curves] == [("implicit", 20), ("collaborative", 20),
                                                                      ("strategic", 3)]
    assert (tmp_path / "fig_probability.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "probability.json").read_text())[0]["p_loss_of_separation"][0] == 0.0
    text = index.read_text()
    assert text.startswith("# report\n") and "## Random delays" in text and "| strategic | 2 | 3 (sample, seed 2)" in text
    ours = run_probabilities(engine_named("exact", req := request(2, ["0.1"], indices=space(2).sample_indices(20, 2))),
                             req)
    assert curves[0]["p_loss_of_separation"][1] == pytest.approx(ours.mean_los(0), abs=1e-15)
    # the implicit and collaborative curves are the exact polynomials of the same 20 configurations
    from checkers.probability.curves import polynomial_curve
    from checkers.probability.polynomial import evaluate

    drawn = [c for c in curves if "p_loss_of_separation_polynomial" in c]
    assert [c["resolver"] for c in drawn] == ["implicit", "collaborative"]
    for c in drawn:
        poly = [Fraction(x) for x in c["p_loss_of_separation_polynomial"]]
        assert float(evaluate(poly, Fraction(1, 10))) == pytest.approx(c["p_loss_of_separation"][1], rel=1e-12)
        assert evaluate(poly, 0) == Fraction(c["p_loss_of_separation"][0])
        assert set(c["p_star"]) == {"1/100", "1/1000", "1/10000"}
        xs, ys = polynomial_curve(c["p_loss_of_separation_polynomial"], 0.0, 0.1, points=11)
        assert xs[0] == 0.0 and xs[-1] == 0.1 and len(ys) == 11 and ys[-1] == pytest.approx(float(evaluate(poly, Fraction(1, 10))))
    assert "p*(R = 0.01)" in text and "| implicit | the paper's | 2 | 20 (sample, seed 2)" in text


def test_an_engine_that_cannot_decide_exits_3(capsys, monkeypatch):
    """Storm without an answer for a configuration: the means leave it out, exit 3 (inconclusive)."""
    pytest.importorskip("stormpy")
    from checkers.probability import storm
    from checkers.probability.base import Undecided

    real = storm.check_chain

    def flaky(chain, p, **kw):
        if chain.scenario.configuration == space(2).unrank(530):
            raise Undecided("Storm's bounds [0, 1] are wider than 1e-09")
        return real(chain, p, **kw)

    monkeypatch.setattr(storm, "check_chain", flaky)
    code, out, err = run_cli(capsys, "--n", "2", "--p-delay", "0.1", "--engine", "storm", "--sample", "6",
                             "--seed", "0", "--json")
    doc = json.loads(out)
    assert 530 in space(2).sample_indices(6, 0)
    assert code == 3 and doc["undecided"] == 1 and doc["decided"] == 5 and "configuration 530" in err


def test_simulate_max_p_uses_the_interval(capsys):
    base = ["--n", "2", "--p-delay", "0.2", "--engine", "simulate", "--sample", "3", "--seed", "1", "--runs", "300",
            "--json"]
    code, out, _ = run_cli(capsys, *base, "--max-p", "0.9")
    assert code == 0 and json.loads(out)["verdict"] == "within"
    lo, hi = json.loads(out)["interval_loss_of_separation"]
    code, out, _ = run_cli(capsys, *base, "--max-p", str((lo + hi) / 2))
    assert code == 3 and json.loads(out)["verdict"] == "undecided"
    if lo > 0.001:
        code, out, _ = run_cli(capsys, *base, "--max-p", "0.0001")
        assert code == 1 and json.loads(out)["verdict"] == "exceeds"


def test_lookahead_two_rules_go_through_the_reference_path():
    """The kernel flies look-ahead 2 tables, the compiled chain does not: such rules must
    not be decided with lookahead 1 in native code (they take the reference path)."""
    from dataclasses import replace as dc_replace

    from resolvers.implicit import ImplicitResolver
    from resolvers.rules import DEFAULT_RULES

    rules = dc_replace(DEFAULT_RULES, name="lookahead-2", lookahead=2)
    resolver = ImplicitResolver(rules=rules)
    sp = space(3)
    req = ProbabilityRequest(lattice=LATTICE, space=sp, resolver=resolver, resolver_name="implicit", fuel=20,
                             min_len=4, p_delay=(Fraction(1, 10),), indices=list(range(0, len(sp), 2999)))
    engine = engine_named("exact", req)
    got = list(engine.results(req))
    assert engine.stats()["path"] == "reference" and len(got) == len(req.indices) >= 4
    differs = False  # look-ahead 2 changes some probabilities: the check above could fail
    base = ImplicitResolver(rules=DEFAULT_RULES)
    for rec in got:
        sc = Scenario.of(LATTICE, sp.unrank(rec.index))
        a, b = recursive_probabilities(sc, resolver.policy(sc), fuel=20, p=0.1)
        assert rec.p_los[0] == pytest.approx(a, abs=1e-13) and rec.p_fe[0] == pytest.approx(b, abs=1e-13)
        # one configuration where the tables differ is enough (each costs the recursion again)
        differs = differs or recursive_probabilities(sc, base.policy(sc), fuel=20, p=0.1)[0] != pytest.approx(a, abs=1e-13)
    assert differs


@pytest.mark.parametrize("resolver, loaded", [("implicit", True), ("strategic", False)])
def test_the_kernel_is_loaded_before_the_progress_bar_starts(monkeypatch, resolver, loaded):
    """A bar on the screen means the work has begun (its rate is the work's, and the Ctrl-C
    test of the compiled loop relies on it); a resolver the kernel does not run loads nothing."""
    import checkers.progress as progress
    from checkers.probability import exact

    events = []
    real_bar = progress.progress_bar

    def bar(**kwargs):
        events.append("bar")
        return real_bar(**kwargs)

    def load(**kwargs):
        events.append("kernel")
        return 0.0

    monkeypatch.setattr(progress, "progress_bar", bar)
    monkeypatch.setattr(exact, "ensure_probability_compiled", load)
    req = request(2, ["1/10"], indices=[0, 1], resolver=resolver)
    report = run_probabilities(engine_named("exact", req), req)
    assert report.complete and events[:2] == (["kernel", "bar"] if loaded else ["bar"])
