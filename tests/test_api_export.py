"""export_model, export_scenario, replay_bluesky and show_trace: the commands' one door (issue 32).

Each command is parse -> one :mod:`checkers.api` call -> print, so its ``--json`` is the
report's ``to_dict()``; an option the function refuses names the parameter, and the
command prints the flag (exit 2, one line, no file changed).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from models.errors import OptionError

from checkers.cli import export_model as export_model_cli
from checkers.cli import export_scenario as export_scenario_cli
from checkers.cli import replay_bluesky as replay_bluesky_cli
from checkers.cli import show_trace as show_trace_cli

ROOT = Path(__file__).resolve().parents[1]
T7961 = ROOT / "docs" / "traces" / "loss_of_separation-n4-00007961.json"
LIVELOCK = ROOT / "docs" / "traces" / "livelock-all-give-way-n3-00000533.json"
#: A cheap prism / promela base: two aircraft on the 2×2 parallelogram.
SMALL = ["--n", "2", "--lattice", "para:2x2", "--min-len", "1"]


def _json_of(main, argv: list[str], capsys) -> dict:
    """``main(argv + --json)`` in-process: exit 0, its stdout parsed, nothing on stderr."""
    assert main([*argv, "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    return json.loads(out)


def _refused(main, argv: list[str], capsys) -> str:
    """``main(argv)`` refuses: exit 2 and one line on stderr, returned."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_the_four_functions_are_exported_from_checkers():
    import checkers
    from checkers import export_model, export_scenario, replay_bluesky, show_trace

    names = ("export_model", "export_scenario", "replay_bluesky", "show_trace", "ExportReport", "ScenarioReport",
             "ReplayReport", "ShowTraceReport")
    assert set(names) <= set(checkers.__all__) and all(callable(getattr(checkers, name)) for name in names)
    assert [f.__module__ for f in (export_model, export_scenario, replay_bluesky, show_trace)] == [
        "checkers.api.export", "checkers.api.bluesky", "checkers.api.bluesky", "checkers.api.traces"]


# -- export_model -----------------------------------------------------------------------------
def test_export_model_prism_to_dict_is_the_json(capsys):
    from checkers import export_model

    argv = ["--format", "prism", *SMALL, "--index", "0", "--p-delay", "1/20"]
    printed = _json_of(export_model_cli.main, argv, capsys)
    report = export_model(format="prism", n=2, lattice="para:2x2", min_len=1, index=0, p_delay="1/20",
                          command="export-model " + " ".join([*argv, "--json"]))
    assert printed == report.to_dict()
    # configuration 0 of para:2x2: one configuration, the chain's states plus the three ends
    assert (report.configurations, report.states, report.lines) == (1, 61, 402)
    assert report.model.count("\n") == 402 and report.model == printed["model"]
    assert report.p_delay == "1/20" and report.resolver == "implicit" and report.output is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.lines = 0  # type: ignore[misc]
    assert "<table" in report._repr_html_() and "dtmc" not in report._repr_html_()  # the figures, not the model
    assert "dtmc" in report.model
    # the same probability given exactly as a Fraction or a float is the same model
    from fractions import Fraction

    for p in (Fraction(1, 20), 0.05):
        again = export_model(format="prism", n=2, lattice="para:2x2", min_len=1, index=0, p_delay=p,
                             command="export-model " + " ".join([*argv, "--json"]))
        assert again.model == report.model


def test_export_model_promela_writes_the_file_it_reports(tmp_path, capsys):
    from checkers import export_model

    out = tmp_path / "m.pml"
    printed = _json_of(export_model_cli.main, ["--format", "promela", *SMALL, "-o", str(out)], capsys)
    text = out.read_text()
    assert printed["model"] is None and printed["output"] == str(out)
    assert printed["lines"] == text.count("\n") > 0
    again = export_model(format="promela", n=2, lattice="para:2x2", min_len=1)
    # 12 plans each (4·3 ordered pairs of distinct vertices), distinct origins, one order of the two: 12·9/2
    assert again.configurations == printed["configurations"] == 54
    # the text is the command's but for the header line that says how it was made
    differs = [a for a, b in zip(text.splitlines(), again.model.splitlines()) if a != b]
    assert len(differs) == 1 and "Made by: export-model" in differs[0]


def test_export_model_refuses_naming_the_parameter(tmp_path, capsys):
    from checkers import export_model

    with pytest.raises(OptionError, match=r"^p_delay '2' is outside \[0, 1\]$"):
        export_model(format="prism", n=2, index=0, p_delay="2")
    keep = tmp_path / "keep.prism"
    keep.write_text("before")
    line = _refused(export_model_cli.main, ["--format", "prism", *SMALL, "--index", "0", "--p-delay", "2",
                                            "-o", str(keep)], capsys)
    assert line == "export-model: error: --p-delay '2' is outside [0, 1]"
    assert keep.read_text() == "before"
    with pytest.raises(OptionError, match=r"^p_delay, p_lost, equipped, parametric and resolver are for format prism"):
        export_model(format="promela", n=2, p_delay="0.1")
    assert _refused(export_model_cli.main, ["--format", "promela", "--n", "2", "--p-delay", "0.1"], capsys).startswith(
        "export-model: error: --p-delay, --p-lost, --equipped, --parametric and --resolver are for --format prism")
    with pytest.raises(OptionError, match=r"^format prism writes one configuration: give index I$"):
        export_model(format="prism", n=2, p_delay="0.1")
    with pytest.raises(OptionError, match="export_model"):
        export_model(format="promela", n=2, bogus=1)  # an unknown keyword is the toolkit's error, not TypeError


# -- export_scenario --------------------------------------------------------------------------
def test_export_scenario_to_dict_is_the_json(capsys):
    from checkers import export_scenario

    argv = ["--n", "3", "--index", "0", "--spacing", "500", "--pz", "100"]
    printed = _json_of(export_scenario_cli.main, argv, capsys)
    report = export_scenario(n=3, index=0, spacing=500, pz=100)
    assert printed == report.to_dict()
    assert report.aircraft == 3 and report.scenario.count(">CRE ") == 3
    assert "CRE" not in report._repr_html_() and "<table" in report._repr_html_()
    assert report.source == "configuration 0 of N=3 on hex:2 (implicit)"
    assert (report.spacing_m, report.step_seconds, report.pz_m) == (500, 60, 100)
    # the text the command prints without --json is the scenario
    assert export_scenario_cli.main(argv) == 0
    assert capsys.readouterr().out == report.scenario


def test_export_scenario_of_a_trace_file_and_a_document(tmp_path, capsys):
    from checkers import export_scenario

    out = tmp_path / "s.scn"
    printed = _json_of(export_scenario_cli.main, [str(T7961), "-o", str(out)], capsys)
    report = export_scenario(T7961)
    assert {**printed, "output": None, "scenario": out.read_text()} == report.to_dict()
    # the LoS at t = 4 ends the trace: four steps of 60 s
    assert (report.aircraft, report.flight_seconds) == (4, 240.0)
    from_doc = export_scenario(json.loads(T7961.read_text()))
    assert from_doc.scenario.splitlines()[1:] == report.scenario.splitlines()[1:]  # but the source line


def test_export_scenario_refuses_naming_the_parameter(tmp_path, capsys):
    from checkers import export_scenario

    with pytest.raises(OptionError, match=r"^pz=1500 m must be smaller than the lattice spacing 1000 m"):
        export_scenario(T7961, pz=1500)
    keep = tmp_path / "keep.scn"
    keep.write_text("before")
    line = _refused(export_scenario_cli.main, [str(T7961), "--pz", "1500", "-o", str(keep)], capsys)
    assert line.startswith("export-scenario: error: --pz 1500 m must be smaller than the lattice spacing 1000 m")
    assert keep.read_text() == "before"
    with pytest.raises(OptionError, match=r"^give a TRACE or n/index, not both \(n\)$"):
        export_scenario(T7961, n=3)
    assert _refused(export_scenario_cli.main, [str(T7961), "--n", "3"], capsys) == (
        "export-scenario: error: give a TRACE or --n/--index, not both (--n)")
    with pytest.raises(OptionError, match=r"^index=99999 is outside the 13,840 configurations"):
        export_scenario(n=3, index=99999)
    with pytest.raises(OptionError, match=r"^min_len must be a whole number of at least 1, not 0$"):
        export_scenario(n=3, index=0, min_len=0)


# -- replay_bluesky ---------------------------------------------------------------------------
def _fake_bluesky(monkeypatch) -> list[dict]:
    """BlueSky replaced by a canned run (aircraft 1 and 3 in loss of separation); the calls it got."""
    from checkers.bluesky import replay as flown

    calls: list[dict] = []

    def replay(lines, *, n, end_time, dt, reference, verbose):
        calls.append({"n": n, "end_time": end_time, "dt": dt, "commands": len(lines)})
        pairs = {(1, 3): flown.PairReport((1, 3), 12.5, 210.0, [150.0, 240.0], [200.0, 240.0]),
                 (0, 1): flown.PairReport((0, 1), 900.0, 60.0)}
        return flown.Replay(pairs=pairs, end_time=end_time, dt=dt, steps=int(end_time / dt))

    monkeypatch.setattr(flown, "unavailable", lambda: None)
    monkeypatch.setattr(flown, "replay", replay)
    return calls


def test_replay_bluesky_to_dict_is_the_json(monkeypatch, capsys):
    from checkers import replay_bluesky

    calls = _fake_bluesky(monkeypatch)
    assert replay_bluesky_cli.main([str(T7961), "--dt", "1", "--json"]) == 1  # BlueSky saw a loss of separation
    printed = json.loads(capsys.readouterr().out)
    report = replay_bluesky(T7961, dt=1)
    assert printed == report.to_dict()
    assert calls == [{"n": 4, "end_time": 240.0, "dt": 1, "commands": calls[0]["commands"]}] * 2
    assert report.verdict == printed["verdict"] == "loss_of_separation"
    assert report.bluesky_los_pairs == ((1, 3),) and report.bluesky_conflict_pairs == ((1, 3),)
    assert report.trace_violation is not None and report.trace_violation["aircraft"] == [1, 3]
    row = next(r for r in report.pairs if r["aircraft"] == [1, 3])
    assert row["ours_edges"] == 0.0 and row["min_distance_m"] == 12.5  # ours beside the (canned) BlueSky's
    # the text the command prints without --json is the report's
    assert replay_bluesky_cli.main([str(T7961), "--dt", "1"]) == 1
    assert capsys.readouterr().out.rstrip("\n") == report.text()
    assert report.text().splitlines()[-1] == "LOSS OF SEPARATION in BlueSky: 1-3"


@pytest.mark.slow  # BlueSky's start-up and two flights: about 15 s here; the fake above covers the plumbing
def test_replay_bluesky_flies_in_bluesky_as_the_command_does(capsys):
    pytest.importorskip("bluesky")
    from checkers import replay_bluesky

    argv = ["--n", "2", "--index", "0", "--lattice", "para:2x2", "--min-len", "1", "--pz", "200"]
    assert replay_bluesky_cli.main([*argv, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    report = replay_bluesky(n=2, index=0, lattice="para:2x2", min_len=1, pz=200)
    assert printed == report.to_dict() and report.verdict == "no_loss_of_separation"
    assert len(report.pairs) == 1 and report.aircraft == 2


def test_replay_bluesky_refuses_naming_the_parameter_before_bluesky(monkeypatch, capsys):
    from checkers import replay_bluesky
    from checkers.bluesky import replay as flown

    monkeypatch.setattr(flown, "replay", lambda *a, **k: pytest.fail("flown despite a bad option"))
    with pytest.raises(OptionError, match=r"^spacing must be a positive number, got -1$"):
        replay_bluesky(T7961, spacing=-1)
    assert _refused(replay_bluesky_cli.main, [str(T7961), "--spacing", "-1"], capsys) == (
        "replay-bluesky: error: --spacing must be a positive number, got -1.0")
    with pytest.raises(OptionError, match=r"^dt must be > 0 and finite, got 0$"):
        replay_bluesky(T7961, dt=0)
    monkeypatch.setattr(flown, "unavailable", lambda: "BlueSky is not installed (pip install 'aam-verify[bluesky]')")
    assert _refused(replay_bluesky_cli.main, [str(T7961)], capsys).endswith("pip install 'aam-verify[bluesky]')")


# -- show_trace -------------------------------------------------------------------------------
def test_show_trace_to_dict_is_the_json(tmp_path, capsys):
    from checkers import show_trace

    printed = _json_of(show_trace_cli.main, [str(LIVELOCK)], capsys)
    report = show_trace(LIVELOCK)
    assert printed == report.to_dict()
    assert report.table is not None and report.table.splitlines()[-1].startswith("LIVELOCK: the state at t=8")
    assert report.explanation is None and report.html is None
    # --explain and the viewer: no table, the explanation, the page written
    page = tmp_path / "v.html"
    printed = _json_of(show_trace_cli.main, [str(T7961), "--explain", "--html", str(page)], capsys)
    assert page.read_text().startswith("<!doctype html>")
    page.unlink()
    report = show_trace(T7961, explain=True, html=page)
    assert printed == report.to_dict() and page.read_text().startswith("<!doctype html>")
    assert report.table is None and report.explanation is not None and report.html == str(page)
    # the text the command prints without --json: the explanation, then what it wrote
    assert show_trace_cli.main([str(T7961), "--explain", "--html", str(page)]) == 0
    assert capsys.readouterr().out.splitlines() == [*report.explanation.splitlines(), f"show-trace: wrote {page}"]


def test_show_trace_refuses_naming_the_parameter(tmp_path, capsys):
    from checkers import show_trace

    results = tmp_path / "r.jsonl"
    results.write_text("")
    with pytest.raises(OptionError, match=r"^max must be a whole number of at least 1, not 0$"):
        show_trace(html=tmp_path / "x.html", results=results, max=0)
    line = _refused(show_trace_cli.main, ["--html", str(tmp_path / "x.html"), "--results", str(results), "--max", "0"],
                    capsys)
    assert line == "show-trace: error: --max must be a whole number of at least 1, not 0"
    with pytest.raises(OptionError, match=r"^results goes with html OUT.html only \(no trace file\)$"):
        show_trace(T7961, html=tmp_path / "x.html", results=results)
    assert not (tmp_path / "x.html").exists()
    with pytest.raises(OptionError, match="show_trace"):
        show_trace(T7961, bogus=True)


def test_show_trace_renames_no_file_into_place_until_every_picture_is_drawn(tmp_path, monkeypatch):
    from checkers import show_trace
    from checkers.traces import draw

    page, gif = tmp_path / "v.html", tmp_path / "a.gif"
    page.write_text("before")

    def broken(doc, path):
        raise RuntimeError("the animation failed half-way")

    monkeypatch.setattr(draw, "animate_gif", broken)
    with pytest.raises(RuntimeError, match="half-way"):
        show_trace(T7961, html=page, animate=gif)
    assert page.read_text() == "before" and not gif.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.html"]  # no staged file left behind
