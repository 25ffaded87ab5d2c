"""The vectorised summary equals the per-configuration path (same counts, same floats)."""

import json
from pathlib import Path

import numpy as np
import pytest

from models.dynamics import LossOfSeparation, classify
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace

from checkers.cli.check_safety import main
from checkers.explore.vector_summary import classify_arrays

# has livelocks and losses at N = 3
ALL_GIVE_WAY = str(Path(__file__).resolve().parents[1] / "docs" / "traces" / "rules-all-give-way.toml")
TIMING = {"elapsed_seconds", "compute_seconds_mean", "explorer", "traces", "traces_dir"}


def summary(capsys, *argv):
    code = main(["--json", "--no-progress", *argv])
    return code, {k: v for k, v in json.loads(capsys.readouterr().out).items() if k not in TIMING}


@pytest.mark.parametrize(
    "argv",
    [
        ["--n", "3"],
        ["--n", "3", "--rules", ALL_GIVE_WAY],
        ["--n", "3", "--rules", ALL_GIVE_WAY, "--fuel", "6"],
        ["--n", "4", "--sample", "3000", "--seed", "2"],
        ["--n", "2", "--lattice", "para:4x4", "--min-len", "2", "--fuel", "5"],
    ],
)
def test_fast_summary_equals_per_configuration_results(tmp_path, capsys, argv):
    fast = summary(capsys, *argv, "--engine", "explicit", "--traces", str(tmp_path / "fast"))
    # --results forces the per-configuration path of the same engine
    slow = summary(capsys, *argv, "--engine", "explicit", "--results", str(tmp_path / "r.jsonl"),
                   "--traces", str(tmp_path / "slow"))
    ref = summary(capsys, *argv, "--engine", "simulate")
    assert fast == slow
    assert fast[1]["outcomes"] == ref[1]["outcomes"] and fast[1]["inefficiency"] == ref[1]["inefficiency"]
    assert fast[1]["first_violation"] == ref[1]["first_violation"]
    fast_traces = sorted(p.name for p in (tmp_path / "fast").iterdir())  # --traces creates the folder
    assert fast_traces == sorted(p.name for p in (tmp_path / "slow").iterdir())
    # Agreeing on "no traces" checks nothing: a run with violations must have written some.
    violated = fast[1]["outcomes"]["safe"] < fast[1]["configurations"]
    assert bool(fast_traces) == violated
    for name in fast_traces:
        assert (tmp_path / "fast" / name).read_text() == (tmp_path / "slow" / name).read_text()


def test_variant_has_every_kind_so_the_comparison_means_something(capsys):
    _, s = summary(capsys, "--n", "3", "--rules", ALL_GIVE_WAY, "--fuel", "6")
    o = s["outcomes"]
    assert o["loss_of_separation"] and o["livelock"] and o["late"] and o["safe"]


def test_classify_arrays_is_classify():
    rng = np.random.default_rng(1)
    C, N, fuel = 4000, 3, 8
    landed = rng.integers(-1, 12, size=(C, N))
    los_t = np.where(rng.random(C) < 0.3, rng.integers(1, 12, size=C), -1)
    cycle = np.where((los_t < 0) & (rng.random(C) < 0.3), rng.integers(0, 5, size=C), -1)
    loss, safe, livelock, flown = classify_arrays(landed, los_t, cycle, fuel=fuel)
    for c in range(C):
        los = LossOfSeparation(int(los_t[c]), (0, 1), "vertex", vertex=0) if los_t[c] >= 0 else None
        outcome, subkind, fl = classify(
            landed_at=[None if x < 0 else int(x) for x in landed[c]], los=los,
            cycle_start=None if cycle[c] < 0 else int(cycle[c]), fuel=fuel,
        )
        got = "loss_of_separation" if loss[c] else "safe" if safe[c] else "fuel_emergency"
        assert got == outcome
        assert (subkind == "livelock") == bool(livelock[c])
        assert tuple(flown[c].tolist()) == fl


def test_space_arrays_are_the_canonical_enumeration():
    lat = parse_lattice("hex:2")
    for n in (1, 2, 3):
        space = ConfigurationSpace(lat, n)
        o, d = space.arrays()
        assert [(tuple(a), tuple(b)) for a, b in zip(o.tolist(), d.tolist())] == [
            (c.origins, c.destinations) for c in space
        ]
    space = ConfigurationSpace(lat, 4)
    o, d = space.arrays([0, 7961, 122414])
    assert [tuple(r) for r in o.tolist()] == [space.unrank(i).origins for i in (0, 7961, 122414)]
