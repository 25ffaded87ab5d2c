"""The holds section of compare-resolvers (SPEC §11): the paper's claim about holds, in the report.

The exhaustive N = 2 figures below were measured with :func:`checkers.report.holds.holds_row`
(and agree with check-safety, ``--delays 1`` and check-probability on the same rows).
"""

from __future__ import annotations

import json
from fractions import Fraction

import pytest

from models.lattice import hex_lattice

from checkers.cli.compare_resolvers import main as compare
from checkers.report.holds import HOLD_VARIANTS, holds_row

HEX2 = hex_lattice(2)


def test_compare_resolvers_holds_section(tmp_path):
    out = tmp_path / "holds"
    args = ["--n", "2", "--slow-sample", "5", "--no-oracle", "--mip-sample", "0", "--no-variants", "--no-fuel-curve",
            "--workers", "1", "--no-progress", "--holds", "--holds-sample", "12", "-o", str(out)]
    assert compare(args) == 0
    rows = json.loads((out / "holds.json").read_text())
    assert [(r["label"], r["n"], r["configurations"]) for r in rows] == [(v[0], 2, 12) for v in HOLD_VARIANTS]
    for r in rows:
        assert r["loss_of_separation"] == 0 and r["delay_not_robust"] <= 12 and 0 <= r["p_loss_of_separation"] < 1
    index = (out / "index.md").read_text()
    assert "## Holds (SPEC §11): the paper's claim that holds made the results worse" in index
    section = index[index.index("## Holds (SPEC §11)"):]
    assert section.count("| 2 | ") == len(HOLD_VARIANTS)


def test_a_bad_holds_probability_is_one_line_exit_2(tmp_path, capsys):
    assert compare(["--n", "2", "--holds", "--holds-p", "2", "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--holds-p" in err[0] and not (tmp_path / "x").exists()


@pytest.mark.slow
@pytest.mark.parametrize("variant, figures", [
    (0, (0, 0, 1.0396, 525, 0.02801)),   # the paper's table
    (1, (0, 0, 1.0396, 525, 0.02801)),   # hold = fallback: the paper's figures
    (2, (0, 0, 1.0661, 624, 0.03076)),   # hold = give_way: safe, slower, less robust
    # collaborative with and without --holds: (0, 0, 1.0250, 516, 0.02546) both, measured the same
    # way; left out here (the Python Markov chain of --holds takes minutes on the shared machine)
])
def test_exhaustive_n2_holds_rows(variant, figures):
    label, resolver, rules, holds = HOLD_VARIANTS[variant]
    r = holds_row(HEX2, label, resolver, rules, holds, 2, fuel=20, min_len=4, sample=None, seed=0,
                  p=Fraction(1, 20), p_sample=None)
    got = (r.loss_of_separation, r.fuel_emergency, round(r.inefficiency, 4), r.delay_not_robust,
           round(r.p_loss_of_separation, 5))
    assert r.configurations == 1050 and got == figures
