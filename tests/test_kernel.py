"""The compiled kernel agrees with the reference simulator, configuration by configuration.

Every comparison is on (outcome, subkind, flown, los) against
:func:`checkers.results.run_configuration` (one :func:`models.dynamics.simulate` each), and
every test counts what it compared so that an empty loop fails.  Bigger sweeps are
``@pytest.mark.slow``.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("numba")

from models.dynamics import simulate  # noqa: E402
from models.lattice import hex_lattice, parse_lattice  # noqa: E402
from models.state import Scenario  # noqa: E402
from models.traffic import ConfigurationSpace  # noqa: E402
from resolvers.implicit import ImplicitResolver  # noqa: E402
from resolvers.registry import make_resolver  # noqa: E402
from resolvers.rules import DEFAULT_RULES, load_rules  # noqa: E402

from checkers.explore import kernel  # noqa: E402
from checkers.explore.kernel import tables as kernel_tables  # noqa: E402
from checkers.results import Tally, run_configuration  # noqa: E402
from checkers.testing.strategies import configurations, lattices, rule_tables  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: The documented variant with livelocks, vertex and edge losses at N = 3 on hex:2.
ALL_GIVE_WAY = load_rules(ROOT / "docs" / "traces" / "rules-all-give-way.toml")
HEX2 = hex_lattice(2)
IMPLICIT = ImplicitResolver()


def _key(r):
    return (r.outcome, r.subkind, r.flown, r.los)


def _compare(space, resolver, indices, *, fuel=20, workers=1):
    """Kernel and simulator results of ``indices``; returns the reference keys compared."""
    got = list(kernel.results(space, resolver, fuel=fuel, indices=indices, workers=workers))
    assert [r.index for r in got] == list(indices)
    ref = [run_configuration(space.lattice, space.unrank(i), resolver, fuel=fuel) for i in indices]
    for g, r in zip(got, ref):
        assert g.configuration == r.configuration
        assert _key(g) == _key(r), f"configuration {r.index}"
    return [_key(r) for r in ref]


def _kind(key) -> str:
    outcome, subkind, _, los = key
    if outcome == "loss_of_separation":
        return f"los-{los.kind}"
    return subkind or outcome


@pytest.mark.parametrize("n", range(2, 13))
def test_agrees_with_the_simulator_on_a_sample_at_every_n(n):
    space = ConfigurationSpace(HEX2, n)
    k = 60 if n <= 6 else 40
    keys = _compare(space, IMPLICIT, space.sample_indices(min(k, len(space)), seed=n))
    assert len(keys) == min(k, len(space))
    if n >= 7:  # P(loss) is over 9 % from N = 7: the sample must exercise losses
        assert any(key[0] == "loss_of_separation" for key in keys)


def test_hex3_sample_and_its_first_losses_agree():
    # hex:3, N = 3: 753 of 26,373,480 lose separation (bench/bench_kernel.py hex3); the
    # first five are 838888, 838965, 882596, 882673, 883460
    space = ConfigurationSpace(hex_lattice(3), 3)
    firsts = [838888, 838965, 882596, 882673, 883460]
    keys = _compare(space, IMPLICIT, sorted(set(space.sample_indices(150, seed=3)) | set(firsts)))
    assert len(keys) == 155
    assert sum(k[0] == "loss_of_separation" for k in keys) >= 5
    s = kernel.summarise(space, IMPLICIT, fuel=20, indices=range(838_000, 883_461), workers=1)
    assert s.violations["loss_of_separation"] == firsts


def test_rule_variants_reach_every_outcome_kind_and_agree():
    space = ConfigurationSpace(HEX2, 3)
    kinds = Counter()
    for rules, fuel in ((ALL_GIVE_WAY, 6), (ALL_GIVE_WAY, 20), (DEFAULT_RULES.with_(head_on_reference="heading"), 20)):
        kinds.update(_kind(k) for k in _compare(space, ImplicitResolver(rules=rules), range(0, len(space), 5), fuel=fuel))
    # vertex and edge losses, livelock, late and safe all compared
    assert {"safe", "los-vertex", "los-edge", "livelock", "late"} <= set(kinds), kinds
    assert sum(kinds.values()) == 3 * len(range(0, len(space), 5))


def test_para_lattice_and_a_lattice_with_obstacles(tmp_path):
    holes = {(0, 0), (1, -1), (-1, 1)}
    path = tmp_path / "holes.json"
    path.write_text(json.dumps({"vertices": [list(c) for c in HEX2.coords if c not in holes]}))
    compared = Counter()
    for spec, n, min_len, rules, fuel in (
        ("para:5x4", 3, 3, ALL_GIVE_WAY, 8),
        ("para:5x4", 4, 3, DEFAULT_RULES, 20),
        (str(path), 3, 4, DEFAULT_RULES, 20),
        (str(path), 3, 3, ALL_GIVE_WAY, 7),
    ):
        lat = parse_lattice(spec)
        space = ConfigurationSpace(lat, n, min_len=min_len)
        for key in _compare(space, ImplicitResolver(rules=rules), space.sample_indices(min(400, len(space)), seed=3),
                            fuel=fuel):
            compared[_kind(key)] += 1
    assert sum(compared.values()) == 1600
    assert compared["safe"] and compared["los-vertex"] + compared["los-edge"] and compared["late"], compared


@pytest.mark.parametrize("holds,examples", [(False, 60), (True, 40)])
def test_any_lattice_any_rules_agree_through_the_chunk_engine(holds, examples):
    # holds=True: tables with every hold option of SPEC §11 (never, fallback, give_way)
    @settings(max_examples=examples, deadline=None, derandomize=True, database=None)
    @given(data=st.data(), rules=rule_tables(holds=holds), fuel=st.integers(2, 20), n=st.integers(1, 5))
    def agree(data, rules, fuel, n):
        _agree_through_the_chunk_engine(data, rules, fuel, n)

    agree()


def _agree_through_the_chunk_engine(data, rules, fuel, n):
    lat = data.draw(lattices(max_radius=2, max_side=5, max_obstacles=3, min_len=2, min_origins=n))
    confs = data.draw(st.lists(configurations(lat, n, min_len=2), min_size=1, max_size=6))
    resolver = ImplicitResolver(rules=rules)
    got = list(kernel.kernel_engine(lattice=lat, configurations=confs, resolver=resolver, fuel=fuel))
    assert len(got) == len(confs)
    for g, c in zip(got, confs):
        assert g.configuration == c
        assert _key(g) == _key(run_configuration(lat, c, resolver, fuel=fuel))


def test_every_chunk_is_flown():
    space = ConfigurationSpace(HEX2, 4)
    confs = list(space.sample(25, seed=4))
    got = list(kernel.fly_configurations(HEX2, iter(confs), IMPLICIT, fuel=20, chunk=7))
    assert [g.configuration for g in got] == confs
    assert [_key(g) for g in got] == [_key(r) for r in kernel.results(space, IMPLICIT, fuel=20,
                                                                      indices=[c.index for c in confs], chunk=6)]


def test_summary_is_the_tally_of_the_reference_results():
    space = ConfigurationSpace(HEX2, 3)
    resolver = ImplicitResolver(rules=ALL_GIVE_WAY)
    indices = list(range(0, len(space), 3))
    ref = Tally(HEX2)
    firsts: dict[str, list[int]] = {}
    for i in indices:
        r = run_configuration(HEX2, space.unrank(i), resolver, fuel=6)
        ref.add(r)
        if r.violation:
            firsts.setdefault(r.violation, []).append(i)
    got = kernel.summarise(space, resolver, fuel=6, indices=indices, workers=1, max_violations=4, chunk=1000)
    m, e = got.tally.metrics(), ref.metrics()
    assert m["outcomes"] == e["outcomes"] and m["inefficiency"] == e["inefficiency"]
    assert m["configurations"] == len(indices)
    assert {k: v for k, v in got.violations.items() if v} == {k: v[:4] for k, v in firsts.items()}
    assert set(firsts) == {"loss_of_separation", "livelock", "fuel_emergency"}


def test_chunks_and_threads_do_not_change_the_summary():
    space = ConfigurationSpace(HEX2, 5)
    indices = space.sample_indices(20_000, seed=5)
    one = kernel.summarise(space, IMPLICIT, fuel=20, indices=indices, workers=1)
    many = kernel.summarise(space, IMPLICIT, fuel=20, indices=indices, workers=2, chunk=3001)
    assert one.tally.metrics()["outcomes"] == many.tally.metrics()["outcomes"]
    assert one.tally.inefficiency == many.tally.inefficiency
    assert one.violations == many.violations and one.violations["loss_of_separation"]
    assert one.tally.configurations == 20_000


def test_exhaustive_n4_finds_the_known_losses():
    # 130 losses of separation, the first at configuration 7961 (README, docs/traces)
    s = kernel.summarise(ConfigurationSpace(HEX2, 4), IMPLICIT, fuel=20, workers=1)
    assert s.tally.outcomes == {"safe": 122_285, "loss_of_separation": 130, "fuel_emergency": 0, "livelock": 0,
                                "late": 0}
    assert s.first_violation == 7961
    assert round(s.tally.inefficiency, 4) == 1.1137


def test_other_priority_orders_agree():
    space = ConfigurationSpace(HEX2, 4)
    # Priorities rarely change a run (1 configuration in ~300); these are some where the
    # reversed order flies differently from the canonical one, plus a random sample.
    differ = [1343, 2058, 4858, 5302, 5418, 5442, 5466, 5712, 6791, 7148, 10291, 10292]
    checked = changed = 0
    for prio in ((3, 2, 1, 0), (1, 3, 0, 2)):
        indices = sorted(set(space.sample_indices(60, seed=sum(prio))) | set(differ))
        canonical = {r.index: _key(r) for r in kernel.results(space, IMPLICIT, fuel=20, indices=indices)}
        for g in kernel.results(space, IMPLICIT, fuel=20, indices=indices, priorities=prio):
            scenario = Scenario.of(HEX2, space.unrank(g.index), prio)
            run = simulate(scenario, IMPLICIT.policy(scenario), fuel=20)
            assert _key(g) == (run.outcome, run.subkind, run.flown, run.los)
            changed += _key(g) != canonical[g.index]
            checked += 1
    assert checked >= 2 * 60 and changed >= 12


def test_runs_too_long_for_the_history_go_to_the_simulator(monkeypatch):
    monkeypatch.setattr(kernel_tables, "MAX_STEPS", 3)
    space = ConfigurationSpace(HEX2, 3)
    resolver = ImplicitResolver(rules=ALL_GIVE_WAY)
    indices = list(range(0, len(space), 40))
    keys = _compare(space, resolver, indices, fuel=6)
    s = kernel.summarise(space, resolver, fuel=6, indices=indices)
    assert s.overflow > 0 and s.tally.configurations == len(keys)
    ref = Tally(HEX2)
    for i in indices:
        ref.add(run_configuration(HEX2, space.unrank(i), resolver, fuel=6))
    assert s.tally.metrics()["outcomes"] == ref.metrics()["outcomes"] and s.tally.inefficiency == ref.inefficiency


def test_refusals_name_the_reason():
    assert kernel.refuses(resolver=IMPLICIT, lattice=HEX2, n=4) is None
    # lookahead = 2 is compiled (tests/test_kernel_lookahead.py)
    assert kernel.refuses(resolver=ImplicitResolver(rules=DEFAULT_RULES.with_(lookahead=2)), lattice=HEX2, n=4) is None
    assert kernel.refuses(resolver=make_resolver("collaborative"), lattice=HEX2, n=4) is None
    why = kernel.refuses(resolver=make_resolver("collaborative-dynamic"), lattice=HEX2, n=4)
    assert "implicit and collaborative resolvers only, not collaborative-dynamic" in why
    # issue 34: a space of any size is flown (indices beyond int64 are unranked in Python);
    # the bounds are the kernel's data types (lattice, N, fuel)
    assert kernel.refuses(resolver=IMPLICIT, lattice=HEX2, n=4, space_size=1 << 63) is None
    assert "32767" in kernel.refuses(resolver=IMPLICIT, lattice=HEX2, n=4, fuel=kernel.MAX_FUEL + 1)
    assert "255 aircraft" in kernel.refuses(resolver=IMPLICIT, lattice=HEX2, n=kernel.MAX_AIRCRAFT + 1)


def test_chunk_engine_hands_what_it_refuses_to_the_simulator():
    collab = make_resolver("collaborative-dynamic")
    confs = list(ConfigurationSpace(HEX2, 3).sample(5, seed=1))
    got = list(kernel.kernel_engine(lattice=HEX2, configurations=confs, resolver=collab, fuel=20))
    assert [_key(g) for g in got] == [_key(run_configuration(HEX2, c, collab, fuel=20)) for c in confs]
    assert len(got) == 5


@pytest.mark.slow
@pytest.mark.parametrize("n", range(2, 13))
def test_agrees_on_a_large_sample_at_every_n(n):
    space = ConfigurationSpace(HEX2, n)
    k = min(len(space), 3000)
    assert len(_compare(space, IMPLICIT, space.sample_indices(k, seed=100 + n))) == k


@pytest.mark.slow
def test_agrees_exhaustively_at_n3_under_the_all_give_way_variant():
    space = ConfigurationSpace(HEX2, 3)
    keys = _compare(space, ImplicitResolver(rules=ALL_GIVE_WAY), range(len(space)), fuel=20)
    assert sum(1 for k in keys if k[1] == "livelock") == 30  # README: 30 livelocks at N = 3


def test_slices_merge_into_the_whole_summary():
    space = ConfigurationSpace(HEX2, 4)
    whole = kernel.summarise(space, IMPLICIT, fuel=20, indices=range(0, 30_000), workers=1)
    parts = [kernel.summarise_slice(vertices=HEX2.coords, lattice_spec=HEX2.spec, n=4, min_len=4, fuel=20,
                                    resolver=IMPLICIT, start=a, stop=min(a + 7_000, 30_000))
             for a in range(0, 30_000, 7_000)]
    merged = kernel.merge_slices(HEX2, reversed(parts))
    assert len(parts) == 5 and merged.tally.configurations == 30_000
    assert merged.tally.outcomes == whole.tally.outcomes and merged.tally.inefficiency == whole.tally.inefficiency
    assert merged.violations == whole.violations and whole.violations["loss_of_separation"]


# -- the collaborative round, compiled ---------------------------------------------------------
@pytest.mark.parametrize("name, losses, inefficiency", [("collaborative", 0, 1.0862),
                                                         ("collaborative-greedy", 210, 1.0861)])
def test_collaborative_exhaustive_n4_counts(name, losses, inefficiency):
    # README: with backtracking never a loss at N = 4; without, 210 (first 5466)
    s = kernel.summarise(ConfigurationSpace(HEX2, 4), make_resolver(name), fuel=20, workers=1)
    assert s.tally.configurations == 122_415 and s.tally.outcomes["loss_of_separation"] == losses
    assert round(s.tally.inefficiency, 4) == inefficiency
    assert s.first_violation == (5466 if losses else None)


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(data=st.data(), name=st.sampled_from(["collaborative", "collaborative-greedy"]), fuel=st.integers(2, 20),
       n=st.integers(1, 6))
def test_collaborative_round_agrees_on_any_lattice_and_priority_order(data, name, fuel, n):
    lat = data.draw(lattices(max_radius=2, max_side=5, max_obstacles=3, min_len=2, min_origins=n))
    confs = data.draw(st.lists(configurations(lat, n, min_len=2), min_size=1, max_size=5))
    prio = data.draw(st.permutations(range(n)).map(tuple))
    resolver = make_resolver(name)
    got = list(kernel.fly_configurations(lat, confs, resolver, fuel=fuel, priorities=prio))
    assert len(got) == len(confs)
    for g, c in zip(got, confs):
        scenario = Scenario.of(lat, c, prio)
        run = simulate(scenario, resolver.policy(scenario), fuel=fuel)
        assert _key(g) == (run.outcome, run.subkind, run.flown, run.los)


@pytest.mark.parametrize("name", ["collaborative", "collaborative-greedy"])
def test_collaborative_samples_agree_at_large_n(name):
    resolver = make_resolver(name)
    checked = 0
    for n in (6, 9, 12):
        space = ConfigurationSpace(HEX2, n)
        checked += len(_compare(space, resolver, space.sample_indices(30, seed=n)))
    assert checked == 90
