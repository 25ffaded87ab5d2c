"""design-rules --mixing: tables ranked by the configurations failing under some mix (SPEC §13)."""

from __future__ import annotations

import json

from models.lattice import hex_lattice

from checkers.api import check_safety
from checkers.cli.design_rules import main
from checkers.design.evaluate import evaluate_mixing, refuses_mixing
from checkers.design.space import builtin_space

HEX2 = hex_lattice(2)

# The paper's table and three re-choice orders: the pairwise proof (angle actions only) prunes none.
ORDERS = """\
name = "orders"

[[block]]
name = "orders"
[block.manoeuvre]
rechoice = [[-120, 60, 120], [60, -120, 120], [120, 60, -120], [60, 120, -120]]
"""


def _records(out) -> list[dict]:
    return [json.loads(line) for line in (out / "candidates.jsonl").read_text().splitlines()]


def test_mixing_ranks_the_tables_by_their_mixed_failures(tmp_path, capsys):
    out, spec = tmp_path / "out", tmp_path / "orders.toml"
    spec.write_text(ORDERS)
    assert main(["--n", "2", "--space", str(spec), "--mixing", "-o", str(out), "--quiet"]) in (0, 1)
    records = _records(out)
    measured = [r for r in records if r.get("mixing")]
    assert len(measured) == len(records) == 4
    # The paper's table fails mixed exactly as often as check-safety --equipped mixed says.
    report = check_safety(2, equipped="mixed")
    failing = report.configurations - report.robustness["robust"]
    assert failing == 210  # the figure of docs/mixed.md at N = 2
    paper = next(r for r in measured if r["name"] == "paper-default")
    assert paper["mixing"]["2"]["fails"] == failing
    assert paper["mixing"]["2"]["configurations"] == report.configurations
    # index.md has its own section, ranked by that count (fewest first).
    index = (out / "index.md").read_text()
    assert "## Mixing with the collaborative round (SPEC §13)" in index
    section = index.split("## Mixing with the collaborative round (SPEC §13)")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    assert len(rows) == len(measured)
    by_name = {r["name"]: r["mixing"]["2"]["fails"] for r in measured}
    shown = [by_name[row.split("`")[1]] for row in rows]
    assert shown == sorted(shown) and sorted(shown) == sorted(by_name.values())
    assert "best mixing:" in capsys.readouterr().out


def test_without_mixing_the_records_are_unchanged(tmp_path):
    out = tmp_path / "out"
    main(["--n", "2", "--limit", "2", "-o", str(out), "--quiet"])
    assert all("mixing" not in r for r in _records(out))
    assert "Mixing with the collaborative round" not in (out / "index.md").read_text()


def test_a_table_the_kernel_does_not_fly_is_not_evaluated_with_the_reason(tmp_path):
    no_following = [c for c in builtin_space("robustness").candidates() if c.rules.following == "give_way"]
    assert no_following
    why = refuses_mixing(no_following[0].rules, lattice=HEX2, n=2)
    assert why is not None and "following" in why
    try:
        evaluate_mixing(no_following[0].rules, lattice=HEX2, n=2)
    except ValueError as exc:
        assert str(exc) == why
    else:
        raise AssertionError("evaluate_mixing flew a no-following table")
    # Through the search: recorded, not a crash.
    from checkers.design.output import write_outputs
    from checkers.design.search import run_search
    from checkers.design.space import LimitedSpace

    space = LimitedSpace(builtin_space("robustness"), no_following[:1])
    res = run_search(space, lattice=HEX2, ns=[2], mixing=True)
    (r,) = res.ranked
    assert not r.pruned and 2 in r.evaluations  # it reached the mixing stage
    assert r.mixing_refused == {2: why} and not r.mixing
    write_outputs(res, tmp_path / "out")
    index = (tmp_path / "out" / "index.md").read_text()
    assert f"1 table(s) not evaluated at N = 2 ({why})" in index
    assert json.loads((tmp_path / "out" / "candidates.jsonl").read_text())["mixing_not_evaluated"] == {"2": why}


def test_the_ranking_follows_the_count_at_the_largest_n(tmp_path):
    # At N = 2 the four orders tie (210 each); at N = 3 they differ, and the section follows N = 3.
    out, spec = tmp_path / "out", tmp_path / "orders.toml"
    spec.write_text(ORDERS)
    main(["--n", "2", "3", "--space", str(spec), "--mixing", "-o", str(out), "--quiet"])
    fails = {r["name"]: (r["mixing"]["2"]["fails"], r["mixing"]["3"]["fails"]) for r in _records(out)}
    assert len(fails) == 4 and {f[0] for f in fails.values()} == {210}
    assert len({f[1] for f in fails.values()}) > 1  # the order below is not a tie
    report = check_safety(3, equipped="mixed")
    assert fails["paper-default"][1] == report.configurations - report.robustness["robust"]
    section = (out / "index.md").read_text().split("## Mixing with the collaborative round (SPEC §13)")[1]
    names = [row.split("`")[1] for row in section.split("\n## ")[0].splitlines() if row.startswith("| `")]
    assert sorted(names) == sorted(fails)
    assert [fails[n][1] for n in names] == sorted(f[1] for f in fails.values())
