"""The committed findings: hex:3 with four aircraft, checked to the end (docs/findings/hex3-n4.json).

The exhaustive run took about an hour on this machine's two cores (``check-safety --n 4
--lattice hex:3 --store FILE --json``, killed and resumed once); it is not repeated here.
These tests pin what can be checked in seconds: the summary is a whole, complete run of the
right space; its first violation is a loss of separation in the reference simulator; and it
is consistent with the seeded sample of 1,000,000 configurations that the projection was
based on — the sample's violations are among the run's (so its first violation comes no
earlier, and it finds no more fuel emergencies), and its rates lie within five standard
errors of the run's. The record-by-record agreement of the kernel with the simulator on a
1,000-configuration sample (seed 5) is ``tests/test_store.py``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from models.dynamics import LOSS_OF_SEPARATION
from models.lattice import hex_lattice
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver

from checkers.results import run_configuration

ROOT = Path(__file__).resolve().parents[1]
RUN = json.loads((ROOT / "docs" / "findings" / "hex3-n4.json").read_text())


def test_the_run_is_the_whole_space_of_hex3_with_four_aircraft():
    space = ConfigurationSpace(hex_lattice(3), 4)
    assert (RUN["lattice"], RUN["n"], RUN["fuel"], RUN["min_len"], RUN["resolver"]) == ("hex:3", 4, 20, 4, "implicit")
    assert RUN["configurations"] == len(space) == 3_344_895_249 and RUN["sample"] is None and RUN["complete"]
    o = RUN["outcomes"]
    assert o["safe"] + o["loss_of_separation"] + o["fuel_emergency"] == RUN["configurations"]
    assert o["fuel_emergency"] == o["livelock"] + o["late"]
    assert RUN["verdict"] == "violation" and o["loss_of_separation"] > 0
    assert RUN["store"]["chunks"] == 3345 and RUN["store"]["chunks_resumed"] > 0  # it was killed and resumed
    assert RUN["store"]["violations_stored"] == o["loss_of_separation"] + o["fuel_emergency"]


def test_its_first_violation_loses_separation_in_the_reference_simulator():
    lattice = hex_lattice(3)
    space = ConfigurationSpace(lattice, 4)
    result = run_configuration(lattice, space.unrank(RUN["first_violation"]), ImplicitResolver(), fuel=20)
    assert result.outcome == LOSS_OF_SEPARATION


def test_it_is_consistent_with_the_sample_of_a_million():
    pytest.importorskip("numba")
    from checkers import check_safety

    sample = check_safety(n=4, lattice="hex:3", sample=1_000_000, seed=4)
    assert sample.configurations == 1_000_000 and sample.outcomes["loss_of_separation"] == 161
    # a subset of the space: its violations are among the run's
    assert sample.first_violation >= RUN["first_violation"]
    assert sample.outcomes["fuel_emergency"] <= RUN["outcomes"]["fuel_emergency"]
    p = RUN["outcomes"]["loss_of_separation"] / RUN["configurations"]
    se = math.sqrt(p * (1 - p) / 1_000_000)
    assert abs(161 / 1_000_000 - p) <= 5 * se, (p, se)
    assert abs(sample.to_dict()["inefficiency"] - RUN["inefficiency"]) < 1e-3
