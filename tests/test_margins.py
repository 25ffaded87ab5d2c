"""Continuous separation margins: geometry, the proved margin, every engine's min_distance, --min-distance."""

from __future__ import annotations

import json
import math
import random
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.dynamics import simulate
from models.errors import OptionError
from models.geometry import (
    min_sq_arrays,
    min_sq_fraction,
    min_sq_parts,
    pair_min_sq,
    parse_min_distance,
    step_min_sq,
)
from models.lattice import hex_lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.cli.check_safety import main as check_safety
from checkers.cli.check_trace import main as check_trace
from checkers.results import run_configuration

HEX2 = hex_lattice(2)


# -- geometry: hand-checked one-step cases (axial coordinates) ------------------------------
@pytest.mark.parametrize("a0, a1, b0, b1, expected", [
    ((0, 0), (1, 0), (0, 1), (0, 0), Fraction(1, 4)),   # following, headings 120° apart: half an edge at mid-step
    ((0, 0), (1, 0), (1, -1), (0, 0), Fraction(1, 4)),  # the mirror image
    ((0, 0), (1, 0), (-1, 1), (0, 0), Fraction(3, 4)),  # following, headings 60° apart: √3/2
    ((0, 0), (1, 0), (-1, 0), (0, 0), Fraction(1)),     # straight following: one edge all along
    ((0, 0), (1, 0), (1, 0), (0, 0), Fraction(0)),      # a swap: they meet mid-edge
    ((0, 0), (1, 0), (2, 0), (1, 0), Fraction(0)),      # a vertex conflict at t+1
    ((0, 0), (0, 0), (1, 0), (0, 1), Fraction(3, 4)),   # a delayed aircraft, the other flies past it
    ((0, 0), (0, 0), (2, -1), (2, -1), Fraction(3)),    # both stay put: |(2, -1)|² = 4 - 2 + 1
    ((0, 0), (1, 0), (0, 1), (1, 1), Fraction(1)),      # parallel flight
])
def test_pair_min_sq_hand_checked(a0, a1, b0, b1, expected):
    assert pair_min_sq(a0, a1, b0, b1) == expected
    assert pair_min_sq(b0, b1, a0, a1) == expected  # symmetric


def _f(dq, dr, wq, wr, s: Fraction) -> Fraction:
    q, r = dq + s * wq, dr + s * wr
    return q * q + q * r + r * r


@settings(max_examples=300, deadline=None)
@given(st.integers(-6, 6), st.integers(-6, 6), st.integers(-4, 4), st.integers(-4, 4))
def test_min_sq_is_the_exact_minimum_over_the_step(dq, dr, wq, wr):
    got = min_sq_fraction(dq, dr, wq, wr)
    grid = [_f(dq, dr, wq, wr, Fraction(k, 64)) for k in range(65)]
    assert got <= min(grid)  # never above any point of the segment ...
    a = wq * wq + wq * wr + wr * wr
    b = 2 * dq * wq + dq * wr + dr * wq + 2 * dr * wr
    s_star = Fraction(0) if a == 0 else min(max(Fraction(-b, 2 * a), Fraction(0)), Fraction(1))
    assert got == _f(dq, dr, wq, wr, s_star)  # ... and reached at s* clamped to [0, 1]


def test_min_sq_arrays_equal_the_scalar_form_bit_for_bit():
    rng = np.random.default_rng(3)
    dq, dr, wq, wr = (rng.integers(-5, 6, size=4000) for _ in range(4))
    got = min_sq_arrays(dq, dr, wq, wr)
    want = [num / den for num, den in (min_sq_parts(*map(int, x)) for x in zip(dq, dr, wq, wr))]
    assert got.tolist() == want
    assert len(want) == 4000


def test_step_min_sq_picks_the_closest_pair_and_skips_landed_aircraft():
    coords = ((0, 0), (1, 0), (0, 1), (-1, 0), (2, 0))
    # 0: 0 → 1 (E); 1: 2 → 0 (following at 120°); 2: landed; 3: 4 stays
    got = step_min_sq(coords, (0, 2, None, 4), (1, 0, None, 4))
    assert got == (Fraction(1, 4), (0, 1))
    assert step_min_sq(coords, (0, None), (1, None)) is None


@pytest.mark.parametrize("text", ["0", "1.0001", "nan", "inf", "-0.5", "half", ""])
def test_parse_min_distance_refuses_out_of_range(text):
    with pytest.raises(OptionError):
        parse_min_distance(text)


def test_parse_min_distance_accepts_the_range():
    assert parse_min_distance("1") == 1.0
    assert parse_min_distance("0.5") == 0.5


# -- the proved margin ---------------------------------------------------------------------
def test_prove_margin_half_an_edge_tight_only_when_following_at_120_degrees():
    pytest.importorskip("z3")
    from proofs.margin import MARGIN_SQ, prove

    proof = prove(z3=True)
    assert proof.proved
    assert proof.margin_sq == MARGIN_SQ == Fraction(1, 4)
    assert proof.checked == 1716 and proof.z3_checked == 1716  # 36 positions × 49 move pairs, less 48 losses
    assert len(proof.tight) == 24  # 6 leaving headings × 2 sides, × 2 roles (who leaves)
    assert {c.name for c in proof.tight} == {"following, headings 120° apart"}
    assert sorted(proof.levels)[:2] == [Fraction(1, 4), Fraction(3, 4)]


def test_prove_margin_cli(capsys):
    from checkers.cli.prove_margin import main

    assert main(["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["proved"] and doc["margin"] == 0.5


# -- engines: min_distance and the min-distance rule, pinned to the reference ---------------
def _key(r):
    return (r.outcome, r.subkind, r.flown, r.los, r.min_distance)


@pytest.mark.parametrize("rule", [None, 0.6, 0.87])
def test_kernel_min_distance_equals_the_reference(rule):
    pytest.importorskip("numba")
    from checkers.explore import kernel

    resolver = make_resolver("implicit")
    checked = 0
    for n, sample in ((2, None), (3, 400)):
        space = ConfigurationSpace(HEX2, n, min_len=4)
        idx = list(range(len(space))) if sample is None else sorted(random.Random(n).sample(range(len(space)), sample))
        got = list(kernel.results(space, resolver, fuel=20, indices=idx, margins=kernel.Margins(True, rule)))
        for i, k in zip(idx, got):
            want = run_configuration(HEX2, space.unrank(i), resolver, fuel=20, min_distance=rule, margins=True)
            assert _key(k) == _key(want), i
            checked += 1
    assert checked == 1050 + 400


def test_kernel_without_margins_leaves_min_distance_out():
    pytest.importorskip("numba")
    from checkers.explore import kernel

    space = ConfigurationSpace(HEX2, 2, min_len=4)
    got = list(kernel.results(space, make_resolver("implicit"), fuel=20, indices=range(20)))
    assert len(got) == 20 and all(r.min_distance is None for r in got)


@pytest.mark.parametrize("resolver_name", ["implicit", "collaborative"])  # vectorised and generic explorer paths
@pytest.mark.parametrize("rule", [None, 0.6])
def test_explorer_min_distance_equals_the_reference(resolver_name, rule):
    from checkers.explore.scenarios import explicit_engine

    resolver = make_resolver(resolver_name)
    space = ConfigurationSpace(HEX2, 3, min_len=4)
    idx = sorted(random.Random(7).sample(range(len(space)), 300))
    confs = [space.unrank(i) for i in idx]
    got = list(explicit_engine(lattice=HEX2, configurations=confs, resolver=resolver, fuel=20, min_distance=rule,
                               margins=True))
    assert len(got) == 300
    for conf, e in zip(confs, got):
        assert _key(e) == _key(run_configuration(HEX2, conf, resolver, fuel=20, min_distance=rule, margins=True))
    plain = explicit_engine(lattice=HEX2, configurations=confs[:20], resolver=resolver, fuel=20, min_distance=rule)
    assert [_key(e) for e in plain] == [_key(run_configuration(HEX2, c, resolver, fuel=20, min_distance=rule))
                                        for c in confs[:20]]  # without margins: None, like the reference


def test_min_distance_counts_only_steps_within_the_fuel():
    resolver = make_resolver("implicit")
    space = ConfigurationSpace(HEX2, 2, min_len=4)
    conf = space.unrank(0)  # SPEC §10's configuration 0: following at 120° in the first step
    sc = Scenario.of(HEX2, conf)
    assert simulate(sc, resolver.policy(sc), fuel=20).min_sq == Fraction(1, 4)
    late = simulate(sc, resolver.policy(sc), fuel=20)
    # with fuel 1 only the first step counts: the same closest approach, at t = 0 → 1
    assert simulate(sc, resolver.policy(sc), fuel=1).min_sq == late.min_sq


@pytest.mark.parametrize("engine", ["kernel", "summary", "explicit", "simulate"])
def test_every_engine_gives_the_same_margin_summary(engine, capsys):
    if engine == "kernel":
        pytest.importorskip("numba")
    code = check_safety(["--n", "2", "--margins", "--json", "--engine", engine, "--no-progress"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0
    # hex:2, N = 2: every configuration is safe; 405 of them come within half an edge (the proved margin)
    assert (doc["min_distance"], doc["min_distance_count"]) == (0.5, 405)
    assert doc["outcomes"]["safe"] == 1050


@pytest.mark.parametrize("engine", ["kernel", "summary", "explicit", "simulate"])
def test_min_distance_rule_in_every_engine(engine, capsys):
    if engine == "kernel":
        pytest.importorskip("numba")
    code = check_safety(["--n", "2", "--min-distance", "0.6", "--json", "--engine", engine, "--no-progress"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 1
    assert doc["outcomes"]["loss_of_separation"] == 405  # exactly those that come within half an edge
    assert doc["min_distance_rule"] == 0.6 and "min_distance" not in doc  # no --margins: not measured


def test_records_carry_min_distance_with_margins(tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    assert check_safety(["--n", "2", "--margins", "--results", str(out), "--engine", "explicit",
                         "--no-progress", "--json"]) == 0
    capsys.readouterr()
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(rows) == 1050
    assert min(r["min_distance"] for r in rows) == 0.5
    assert sum(r["min_distance"] == 0.5 for r in rows) == 405
    assert rows[0]["min_distance"] == 0.5  # configuration 0: following at 120° (SPEC §10)


def test_store_keeps_min_distance_and_distance_losses(tmp_path, capsys):
    store, first, again = tmp_path / "s.sqlite", tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    args = ["--n", "2", "--sample", "60", "--margins", "--min-distance", "0.6", "--engine", "simulate",
            "--store", str(store), "--no-progress", "--json"]
    assert check_safety(args + ["--results", str(first)]) == 1
    assert check_safety(args + ["--results", str(again)]) == 1  # read back from the store
    capsys.readouterr()
    rows = first.read_text().splitlines()
    assert len(rows) == 60 and rows == again.read_text().splitlines()
    assert any(json.loads(r)["los"] and json.loads(r)["los"]["kind"] == "distance" for r in rows)


@pytest.mark.parametrize("value", ["0", "1.5", "nan", "text", "-1"])
def test_bad_min_distance_is_one_line_exit_2(value, capsys):
    assert check_safety(["--n", "2", f"--min-distance={value}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--min-distance" in err[0]


@pytest.mark.parametrize("engine, option", [("smt", "--min-distance=0.6"), ("spin", "--margins"),
                                            ("smt", "--margins"), ("spin", "--min-distance=0.6")])
def test_model_checkers_refuse_margins(engine, option, capsys):
    import shutil

    if engine == "spin" and shutil.which("spin") is None:
        pytest.skip("spin is not installed: the engine refuses for that first (apt-get install spin)")
    assert check_safety(["--n", "2", "--engine", engine, option]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ("--min-distance" in err[0] or "--margins" in err[0])


def test_distance_loss_trace_replays_and_tampering_is_caught(tmp_path, capsys):
    assert check_safety(["--n", "2", "--min-distance", "0.6", "--traces", str(tmp_path), "--max-traces", "1",
                         "--no-progress", "--json"]) == 1
    capsys.readouterr()
    path = tmp_path / "loss_of_separation-00000000.json"
    doc = json.loads(path.read_text())
    v = doc["violation"]
    assert doc["separation"] == {"min_distance": 0.6}
    assert (v["conflict"], v["t"], v["aircraft"], v["distance"]) == ("distance", 1, [0, 1], 0.5)
    assert v["segments"] == [[[0, -2], [1, -2]], [[1, -2], [0, -1]]]
    assert check_trace([str(path)]) == 0
    from checkers.cli.show_trace import main as show_trace

    assert show_trace([str(path), "--explain"]) == 0
    assert "come 0.500 edge apart, closer than the rule's 0.6" in capsys.readouterr().out
    assert show_trace([str(path), "-o", str(tmp_path / "p.png")]) == 0 and (tmp_path / "p.png").stat().st_size > 0
    assert show_trace([str(path), "--html", str(tmp_path / "p.html")]) == 0
    capsys.readouterr()
    doc["separation"] = {"min_distance": 0.4}  # under a looser rule the run goes on: not this trace
    path.write_text(json.dumps(doc))
    assert check_trace([str(path)]) == 1
    doc["separation"] = {"min_distance": 2}
    path.write_text(json.dumps(doc))
    assert check_trace([str(path)]) == 2
    assert math.isfinite(v["distance"])


def test_n3_histogram_and_the_rule_agree(tmp_path, capsys):
    """N = 3 on hex:2: the full histogram of min_distance (docs/margins.md), and --min-distance D
    loses separation in exactly the safe configurations below D."""
    out = tmp_path / "n3.jsonl"
    assert check_safety(["--n", "3", "--margins", "--results", str(out), "--engine", "explicit", "--no-progress",
                         "--json"]) == 0
    capsys.readouterr()
    hist: dict[float, int] = {}
    for line in out.read_text().splitlines():
        r = json.loads(line)
        assert r["outcome"] == "safe"
        hist[round(r["min_distance"], 4)] = hist.get(round(r["min_distance"], 4), 0) + 1
    assert hist == {0.5: 10081, 0.866: 3221, 1.0: 318, 1.5: 140, 1.7321: 66, 2.0: 12, 3.0: 2}
    for rule, lost in (("0.6", 10081), ("0.87", 10081 + 3221), ("1", 10081 + 3221)):
        assert check_safety(["--n", "3", "--min-distance", rule, "--engine", "summary", "--json",
                             "--no-progress"]) == 1
        assert json.loads(capsys.readouterr().out)["outcomes"]["loss_of_separation"] == lost


@pytest.mark.parametrize("rule", [None, 0.6])
def test_kernel_and_explorer_agree_on_every_n3_configuration(rule):
    """N = 3 exhaustive (13,840): the kernel's records equal the vectorised explorer's, which the
    test above pins to the reference on a sample."""
    pytest.importorskip("numba")
    from checkers.explore import kernel
    from checkers.explore.scenarios import explicit_engine

    resolver = make_resolver("implicit")
    space = ConfigurationSpace(HEX2, 3, min_len=4)
    ours = list(kernel.results(space, resolver, fuel=20, margins=kernel.Margins(True, rule)))
    theirs = list(explicit_engine(lattice=HEX2, configurations=iter(space), resolver=resolver, fuel=20,
                                  min_distance=rule, margins=True))
    assert len(ours) == len(theirs) == 13840
    assert [_key(r) for r in ours] == [_key(r) for r in theirs]


def test_kernel_slices_merge_the_margin():
    """The Dask path's summary tasks carry min_distance and merge to the whole space's."""
    pytest.importorskip("numba")
    from checkers.explore import kernel

    resolver = make_resolver("implicit")
    common = dict(vertices=HEX2.coords, lattice_spec=HEX2.spec, n=3, min_len=4, fuel=20, resolver=resolver,
                  margins=True)
    parts = [kernel.summarise_slice(**common, start=a, stop=b) for a, b in ((0, 5000), (5000, 13840))]
    merged = kernel.merge_slices(HEX2, parts)
    assert (merged.tally.min_distance, merged.tally.min_distance_count) == (0.5, 10081)
    assert merged.tally.configurations == 13840
