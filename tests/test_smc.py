"""Issue 34: sampling in spaces of any size, and ``check-safety --smc`` (docs/smc.md).

Exact figures come from docs/findings.md (exhaustive runs), never recomputed here:
hex:2 N = 4: 130 / 122,415 lose separation; N = 5: 7,802 / 765,408; N = 6: 134,319 /
3,468,844; hex:3 N = 3: 753 / 26,373,480; no fuel emergency in any of them.
"""

from __future__ import annotations

import json
import math
import random

import pytest

from models.lattice import parse_lattice
from models.traffic import SAMPLE_RANGE_LIMIT, ConfigurationSpace, FlightPlan
from resolvers.implicit import ImplicitResolver

from checkers import check_safety
from checkers.cli.check_safety import main
from checkers.results import run_configuration
from checkers.smc import stats
from checkers.smc.sampler import CHUNK, chunk_indices

EXACT = {  # (lattice, N) -> (loss of separation, configurations), docs/findings.md
    ("hex:2", 4): (130, 122_415),
    ("hex:2", 5): (7_802, 765_408),
    ("hex:2", 6): (134_319, 3_468_844),
    ("hex:3", 3): (753, 26_373_480),
}


def _plans(space, lattice, record) -> list[FlightPlan]:
    return [FlightPlan(lattice.vertex(*a["origin"]), lattice.vertex(*a["destination"])) for a in record["aircraft"]]


# -- sampling beyond 2**63 -----------------------------------------------------------------
def test_below_the_limit_the_sample_is_spec_2s_rule():
    space = ConfigurationSpace(parse_lattice("hex:2"), 4)
    assert space.sample_indices(50, 7) == sorted(random.Random(7).sample(range(122_415), 50))


def test_beyond_the_limit_the_sample_is_the_first_distinct_randrange_draws():
    space = ConfigurationSpace(parse_lattice("hex:4"), 8)
    assert space.count == 8_000_068_979_581_601_494_281 > SAMPLE_RANGE_LIMIT
    rng, seen = random.Random(1), []
    while len(set(seen)) < 300:
        seen.append(rng.randrange(space.count))
    assert space.sample_indices(300, 1) == sorted(set(seen))
    for i in space.sample_indices(300, 1)[:40]:  # unrank and rank are inverse with exact integers
        conf = space.unrank(i)
        assert space.rank(conf.plans) == i and list(conf.plans) == sorted(conf.plans)


def test_the_issue_command_runs_with_exact_indices_and_canonical_order(tmp_path):
    out = tmp_path / "r.jsonl"
    code = main(["--lattice", "hex:4", "--n", "8", "--sample", "2000", "--seed", "1", "--no-progress",
                 "--results", str(out)])
    assert code in (0, 1)
    lattice = parse_lattice("hex:4")
    space = ConfigurationSpace(lattice, 8)
    records = [json.loads(line) for line in out.open()]
    assert [r["index"] for r in records] == space.sample_indices(2000, 1)
    for r in records[:200]:
        plans = _plans(space, lattice, r)
        assert plans == sorted(plans) and [a["priority"] for a in r["aircraft"]] == list(range(8))
        assert space.rank(plans) == r["index"]
    assert code == (1 if any(r["outcome"] != "safe" for r in records) else 0)


# -- the statistics --------------------------------------------------------------------------
def test_okamoto_size_and_clopper_pearson_edges():
    assert stats.okamoto_samples(epsilon=0.01, confidence=0.99) == math.ceil(math.log(200) / 2e-4) == 26_492
    lo, hi = stats.clopper_pearson(successes=0, samples=100, delta=0.05)
    assert lo == 0 and hi == pytest.approx(1 - 0.025 ** (1 / 100))
    lo, hi = stats.clopper_pearson(successes=100, samples=100, delta=0.05)
    assert hi == 1 and lo == pytest.approx(0.025 ** (1 / 100))


def test_sprt_thresholds_are_walds():
    s = stats.Sprt(0.009, 0.011, 0.05, 0.05)
    assert s.upper == pytest.approx(math.log(0.95 / 0.05)) and s.lower == pytest.approx(math.log(0.05 / 0.95))
    steps = 0
    while s.add(False) == stats.UNDECIDED:
        steps += 1
    assert s.decision == stats.ACCEPT and s.samples == steps + 1
    assert s.samples == math.ceil(s.lower / math.log(0.989 / 0.991))


def test_chunks_are_seeded_by_their_number_only():
    a = chunk_indices(10**30, seed=5, chunk=3)
    assert a == chunk_indices(10**30, seed=5, chunk=3) and len(a) == CHUNK
    assert a != chunk_indices(10**30, seed=5, chunk=4) and a != chunk_indices(10**30, seed=6, chunk=3)


# -- --smc --epsilon: the intervals contain the exact values -----------------------------------
@pytest.mark.parametrize("lattice,n", [("hex:2", 5), ("hex:2", 6), ("hex:3", 3)])
def test_epsilon_intervals_contain_the_exact_values(lattice, n):
    los, count = EXACT[lattice, n]
    r = check_safety(n, lattice=lattice, smc=True, epsilon=0.01, confidence=0.95, seed=11)
    e = r.to_dict()["estimate"]
    assert e["samples"] == stats.okamoto_samples(epsilon=0.01, confidence=0.95) == r.configurations
    assert e["interval"][0] <= los / count <= e["interval"][1]
    assert e["interval_fe"][0] <= 0 <= e["interval_fe"][1]
    assert e["interval"][1] - e["interval"][0] <= 0.02 + 1e-12
    assert r.to_dict()["space"] == count


def test_coverage_over_many_seeds_counts_the_misses():
    """The interval's coverage, measured: 120 seeds at hex:2 N = 5, ε = 0.03, C = 0.8.

    Okamoto's bound holds for every p, so the misses are at most 1 − C = 20 % whatever the
    seeds; the binomial tail puts 120 independent runs above 36 misses with probability < 1 %.
    """
    los, count = EXACT["hex:2", 5]
    p = los / count
    misses = runs = 0
    for seed in range(120):
        e = check_safety(5, smc=True, epsilon=0.03, confidence=0.8, seed=seed).to_dict()["estimate"]
        runs += 1
        misses += not e["interval"][0] <= p <= e["interval"][1]
    assert runs == 120 and misses <= 36


# -- --max-p-los: the SPRT -------------------------------------------------------------------
def test_sprt_accepts_at_n3_and_rejects_at_n6(capsys):
    assert main(["--n", "3", "--smc", "--max-p-los", "0.01", "--no-progress", "--json"]) == 0
    e = json.loads(capsys.readouterr().out)["estimate"]
    assert e["test"]["decision"] == "accept" and e["p_loss_of_separation"] == 0
    assert main(["--n", "6", "--smc", "--max-p-los", "0.01", "--no-progress", "--json"]) == 1
    e = json.loads(capsys.readouterr().out)["estimate"]
    assert e["test"]["decision"] == "reject" and e["test"]["llr"] >= e["test"]["reject_above"]


def test_sprt_budget_ends_undecided_with_exit_3(capsys):
    # p = 0.0102 at N = 5 sits inside the indifference region [0.009, 0.011]: 100 samples decide nothing
    assert main(["--n", "5", "--smc", "--max-p-los", "0.01", "--max-samples", "100", "--no-progress", "--json"]) == 3
    e = json.loads(capsys.readouterr().out)["estimate"]
    assert e["test"]["decision"] == "undecided" and e["samples"] == 100


# -- --relative-error ------------------------------------------------------------------------
def test_relative_error_interval_is_relative_and_contains_the_exact_value():
    los, count = EXACT["hex:2", 5]
    e = check_safety(5, smc=True, relative_error=0.25, confidence=0.9, seed=2).to_dict()["estimate"]
    assert e["reached"] and e["samples"] % CHUNK == 0
    lo, hi = e["interval"]
    assert hi - lo <= 2 * 0.25 * e["p_loss_of_separation"]
    assert lo <= los / count <= hi


# -- big lattices and fleets ---------------------------------------------------------------------
def test_hex8_n40_fuel60_completes_and_its_records_replay_in_python(tmp_path):
    out = tmp_path / "h8.jsonl"
    code = main(["--lattice", "hex:8", "--n", "40", "--fuel", "60", "--smc", "--epsilon", "0.25", "--seed", "4",
                 "--no-progress", "--results", str(out), "--json"])
    lattice = parse_lattice("hex:8")
    space = ConfigurationSpace(lattice, 40)
    records = [json.loads(line) for line in out.open()]
    assert len(records) == stats.okamoto_samples(epsilon=0.25, confidence=0.95) == 30
    assert [r["index"] for r in records] == chunk_indices(space.count, seed=4, chunk=0)[:30]
    resolver = ImplicitResolver()
    for r in records:
        conf = space.unrank(r["index"])
        assert _plans(space, lattice, r) == list(conf.plans)
        ref = run_configuration(lattice, conf, resolver, fuel=60)  # the plain Python simulator
        assert (ref.outcome, list(ref.flown)) == (r["outcome"], r["flown"])
    assert code == (1 if any(r["outcome"] != "safe" for r in records) else 0)


# -- Dask and the store -------------------------------------------------------------------------
def test_dask_equals_local_for_the_same_seed(tmp_path):
    distributed = pytest.importorskip("distributed")
    common = dict(n=4, smc=True, max_p_los=0.002, seed=3, max_samples=3 * CHUNK)
    local = check_safety(**common, workers=1).to_dict()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        remote = check_safety(**common, scheduler=cluster.scheduler_address).to_dict()
    for key in ("estimate", "outcomes", "configurations", "first_violation"):
        assert remote[key] == local[key]
    assert local["smc"]["chunks_flown"] >= 1


def test_store_resumes_without_flying_again(tmp_path):
    store = tmp_path / "smc.sqlite"
    first = check_safety(4, smc=True, epsilon=0.01, seed=5, store=store).to_dict()
    again = check_safety(4, smc=True, epsilon=0.01, seed=5, store=store).to_dict()
    whole = first["estimate"]["samples"] // CHUNK
    assert first["smc"]["chunks_stored"] == 0 and again["smc"]["chunks_stored"] == whole >= 4
    assert again["estimate"] == first["estimate"] and again["outcomes"] == first["outcomes"]


# -- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize("argv,words", [
    (["--smc", "--epsilon", "0"], "--epsilon 0"),
    (["--smc", "--epsilon", "0.1", "--confidence", "1"], "--confidence 1"),
    (["--smc", "--epsilon", "0.1", "--sample", "5"], "--sample"),
    (["--smc", "--max-p-los", "2"], "--max-p-los 2"),
    (["--smc", "--epsilon", "0.1", "--relative-error", "0.1"], "exactly one"),
    (["--epsilon", "0.1"], "--smc"),
    (["--lattice", "hex:40"], "too large"),
    (["--n", "13"], "N=13"),
    (["--lattice", "hex:9", "--n", "256", "--engine", "kernel", "--sample", "3"], "255 aircraft"),
])
def test_bad_input_is_one_line_exit_2(argv, words, capsys):
    assert main([*argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


# -- the importance sampler of --relative-error ------------------------------------------------
def test_conflict_weight_is_the_sum_of_conflicting_pairs_over_every_configuration():
    from checkers.smc.conflicts import conflicting_pairs, pair_sampler

    space = ConfigurationSpace(parse_lattice("hex:2"), 3)
    sampler = pair_sampler(space, ImplicitResolver())
    total = checked = 0
    for conf in space:
        total += conflicting_pairs(sampler, space.plan_ids(conf.index))
        checked += 1
    assert checked == 13_840 and total == sampler.total > 0
    rng = random.Random(3)
    for _ in range(200):  # every draw is a configuration with a conflict, ranked exactly
        ids, m = sampler.draw(rng)
        assert m >= 1 and space.plan_ids(space.index_of(ids)) == ids


@pytest.mark.parametrize("rules", ["default", "lookahead", "no-following"])
def test_every_loss_of_separation_has_a_conflicting_nominal_pair(rules):
    from pathlib import Path

    from resolvers.rules import DEFAULT_RULES, load_rules

    from checkers.explore.chunks import CHUNK_ENGINES
    from checkers.smc.conflicts import conflicting_pairs, pair_sampler

    table = {"default": DEFAULT_RULES, "lookahead": DEFAULT_RULES.with_(lookahead=2),
             "no-following": load_rules(str(Path(__file__).parent.parent / "docs/design-robustness/most-robust.toml"))}
    resolver = ImplicitResolver(rules=table[rules])
    space = ConfigurationSpace(parse_lattice("hex:2"), 4)
    sampler = pair_sampler(space, resolver)
    # the kernel flies the first two; it hands the no-following table to the reference simulator
    confs = [space.unrank(i) for i in space.sample_indices(2000 if rules == "no-following" else 15_000, 8)]
    losses = 0
    engine = CHUNK_ENGINES["kernel"][0]
    for r in engine(lattice=space.lattice, configurations=confs, resolver=resolver, fuel=20):
        if r.outcome == "loss_of_separation":
            losses += 1
            assert conflicting_pairs(sampler, space.plan_ids(r.index)) >= 1
    assert losses >= 3  # 15,000 samples: about 16 (paper), 4 (lookahead 2); 2,000: about 100 (no following)


@pytest.mark.slow
def test_importance_sampled_interval_contains_the_exact_value_at_hex3_n3():
    los, count = EXACT["hex:3", 3]
    d = check_safety(3, lattice="hex:3", smc=True, relative_error=0.9, confidence=0.8, seed=1).to_dict()
    e = d["estimate"]
    assert e["variance_reduction"]["mean_conflicting_pairs"] < 1 and e["reached"]
    lo, hi = e["interval"]
    assert lo <= los / count <= hi and hi - lo <= 2 * 0.9 * e["p_loss_of_separation"] + 1e-15
    assert e["samples"] <= e["plain_samples"]  # the same sequential rule without the sampler


# -- disturbances, traces ---------------------------------------------------------------------
def test_smc_under_one_delay_estimates_p_not_robust():
    # docs/findings.md: 12,189 of hex:2's 13,840 configurations of N = 3 are not robust to one
    # delay (all by a loss of separation, none by a fuel emergency)
    d = check_safety(3, smc=True, epsilon=0.05, delays=1, seed=1).to_dict()
    e = d["estimate"]
    assert e["samples"] == stats.okamoto_samples(epsilon=0.05, confidence=0.95) == d["robustness"]["configurations"]
    assert e["interval"][0] <= 12_189 / 13_840 <= e["interval"][1] and e["interval_fe"][0] == 0
    assert d["robustness"]["loss_of_separation"] == round(e["p_loss_of_separation"] * e["samples"])


def test_smc_writes_records_in_draw_order_and_traces(tmp_path, capsys):
    out, traces = tmp_path / "r.jsonl", tmp_path / "traces"
    assert main(["--n", "6", "--smc", "--epsilon", "0.1", "--seed", "2", "--results", str(out), "--traces",
                 str(traces), "--no-progress"]) == 1
    space = ConfigurationSpace(parse_lattice("hex:2"), 6)
    records = [json.loads(line) for line in out.open()]
    k = stats.okamoto_samples(epsilon=0.1, confidence=0.95)
    assert [r["index"] for r in records] == chunk_indices(space.count, seed=2, chunk=0)[:k]
    written = sorted(p.name for p in traces.iterdir())
    assert 1 <= len(written) <= 5 and all(p.startswith("loss_of_separation") for p in written)
    assert "P(LoS)" in capsys.readouterr().out


def test_store_beyond_64_bit_indices_is_refused_without_a_file(tmp_path, capsys):
    store = tmp_path / "h4.sqlite"
    assert main(["--lattice", "hex:4", "--n", "8", "--sample", "5", "--store", str(store), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "64-bit" in err[0] and not store.exists()
