import json
import random
import re
import subprocess
import sys

import pytest

from checkers.cli.check_safety import main
from checkers.traces.format import load_trace, replay

SUMMARY_KEYS = {
    "lattice", "n", "resolver", "fuel", "min_len", "configurations", "outcomes",
    "p_loss_of_separation", "p_fuel_emergency", "inefficiency", "compute_seconds_mean", "elapsed_seconds",
}

ALL_STAND_ON = '[angles]\n60 = "stand_on"\n120 = "stand_on"\n180 = "stand_on"\n'


def run_json(capsys, *argv):
    code = main(["--json", "--no-progress", *argv])
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_n2_holds_with_exact_summary(capsys):
    code, s = run_json(capsys, "--n", "2")
    assert code == 0
    assert SUMMARY_KEYS <= set(s)
    assert (s["lattice"], s["n"], s["resolver"], s["fuel"], s["min_len"]) == ("hex:2", 2, "implicit", 20, 4)
    assert s["configurations"] == 1_050
    assert s["outcomes"] == {"safe": 1_050, "loss_of_separation": 0, "fuel_emergency": 0, "livelock": 0, "late": 0}
    assert s["p_loss_of_separation"] == 0.0 and s["p_fuel_emergency"] == 0.0
    assert 1.0 < s["inefficiency"] < 1.1


def test_violation_exit_1_with_results_and_replayable_traces(tmp_path, capsys):
    rules = tmp_path / "stand-on.toml"
    rules.write_text(ALL_STAND_ON)
    results, traces = tmp_path / "r.jsonl", tmp_path / "traces"
    code, s = run_json(
        capsys, "--n", "2", "--rules", str(rules), "--results", str(results), "--traces", str(traces), "--max-traces", "2"
    )
    assert code == 1
    o = s["outcomes"]
    assert o["loss_of_separation"] > 0
    assert o["safe"] + o["loss_of_separation"] + o["fuel_emergency"] == s["configurations"] == 1_050
    assert o["livelock"] + o["late"] == o["fuel_emergency"]
    assert s["p_loss_of_separation"] == pytest.approx(o["loss_of_separation"] / 1_050)
    records = [json.loads(line) for line in results.read_text().splitlines()]
    assert [r["index"] for r in records] == list(range(1_050))
    losses = [r for r in records if r["outcome"] == "loss_of_separation"]
    assert len(losses) == o["loss_of_separation"]
    first = losses[0]
    assert first["los"]["kind"] in ("vertex", "edge") and len(first["los"]["aircraft"]) == 2
    assert set(first) == {"index", "aircraft", "outcome", "subkind", "flown", "los"}
    files = sorted(traces.iterdir())
    assert len(files) == 2 and files[0].name == f"loss_of_separation-{first['index']:08d}.json"
    for f in files:
        trace = load_trace(f)
        assert trace.document["rules"]["name"] == "stand-on"
        assert trace.document["violation"]["kind"] == "loss_of_separation"
        assert replay(trace) == []


def test_sample_keeps_canonical_indices(tmp_path, capsys):
    results = tmp_path / "r.jsonl"
    code, s = run_json(capsys, "--n", "4", "--sample", "40", "--seed", "3", "--results", str(results))
    assert s["configurations"] == 40 and s["sample"] == {"k": 40, "seed": 3}
    idx = [json.loads(line)["index"] for line in results.read_text().splitlines()]
    assert idx == sorted(random.Random(3).sample(range(122_415), 40))


def test_other_lattice_fuel_and_min_len(capsys):
    import networkx as nx

    from models.dynamics import simulate
    from models.lattice import parse_lattice
    from models.state import Scenario
    from models.traffic import ConfigurationSpace
    from resolvers.implicit import ImplicitResolver

    code, s = run_json(capsys, "--n", "2", "--lattice", "para:4x3", "--fuel", "6", "--min-len", "3")
    assert s["lattice"] == "para:4x3" and s["fuel"] == 6 and s["min_len"] == 3 and s["vertices"] == 12
    # The count, from the lattice graph alone: 36 plans of length >= 3 on the 4x3
    # parallelogram; pairs of them with distinct origins, unordered.
    lat = parse_lattice("para:4x3")
    dist = dict(nx.all_pairs_shortest_path_length(lat.to_networkx()))
    plans = [(o, d) for o in dist for d in dist if dist[o][d] >= 3]
    per_origin = [sum(1 for o, _ in plans if o == v) for v in dist]
    assert len(plans) == 36 and s["configurations"] == (36 ** 2 - sum(c * c for c in per_origin)) // 2 == 576
    # The outcomes and inefficiency, from the reference simulator flown configuration by
    # configuration (SPEC §8: pooled over aircraft of flown / dist): every one lands safe.
    space, resolver = ConfigurationSpace(lat, 2, min_len=3), ImplicitResolver()
    ratios, outcomes = [], {}
    for i in range(len(space)):
        conf = space.unrank(i)
        sc = Scenario.of(lat, conf)
        run = simulate(sc, resolver.policy(sc), fuel=6)
        outcomes[run.outcome] = outcomes.get(run.outcome, 0) + 1
        ratios += [f / dist[p.origin][p.destination] for f, p in zip(run.flown, conf.plans)]
    assert outcomes == {"safe": 576} and len(ratios) == 1152
    assert s["outcomes"] == {"safe": 576, "loss_of_separation": 0, "fuel_emergency": 0, "livelock": 0, "late": 0}
    assert s["inefficiency"] == pytest.approx(sum(ratios) / len(ratios), rel=1e-12)
    assert s["inefficiency"] == pytest.approx(1.0255353009259258, rel=1e-12)
    assert code == 0 and s["verdict"] == "holds"


def test_readable_summary(capsys):
    assert main(["--n", "1", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"configurations +48 +\(exhaustive\)", out) and "HOLDS" in out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--lattice", "hexagon:2"], "unknown lattice"),
        (["--n", "0"], "must be ≥ 1"),
        (["--n", "13"], "larger than lattice hex:2 allows"),
        (["--fuel", "0"], "must be ≥ 1"),
        (["--fuel", "-3"], "must be ≥ 1"),
        (["--min-len", "0"], "must be ≥ 1"),
        (["--resolver", "telepathic"], "unknown resolver 'telepathic'"),
        (["--engine", "quantum"], "unknown engine 'quantum'"),
        (["--n", "2", "--sample", "5000"], "sample size must be in 1..1050"),
        (["--n", "two"], "not an integer"),
        (["--rules", "/no/such/file.toml"], "cannot read rules file"),
        (["--results", "/no/such/dir/r.jsonl"], "cannot write --results"),
        (["--bogus"], "unrecognized arguments"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, words):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert words in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_malformed_rules_file_via_the_installed_command(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[angles]\n60 = "swerve"\n')
    proc = subprocess.run(
        [sys.executable, "-m", "checkers", "--rules", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "swerve" in proc.stderr
    assert proc.stdout == ""


def test_help_explains(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "exit status" in out and "--sample" in out and "--traces" in out


def test_rules_only_for_resolvers_that_read_them(tmp_path, capsys):
    rules = tmp_path / "r.toml"
    rules.write_text(ALL_STAND_ON)
    assert main(["--resolver", "collaborative", "--rules", str(rules)]) == 2
    err = capsys.readouterr().err
    assert "does not take the option 'rules'" in err and len(err.strip().splitlines()) == 1


def test_progress_bar_on_stderr_for_the_explorer_and_not_on_stdout(capsys):
    assert main(["--n", "3", "--progress", "--json"]) == 0
    captured = capsys.readouterr()
    assert "13840/13840" in captured.err and "cfg/s" in captured.err
    assert json.loads(captured.out)["engine"] == "summary"


def test_auto_engine_leaves_spaces_too_big_for_memory_to_the_simulator(monkeypatch, capsys):
    import checkers.engines.base as engines

    assert run_json(capsys, "--n", "3")[1]["engine"] == "summary"
    monkeypatch.setattr(engines, "EXPLORER_MAX_CONFIGURATIONS", 10_000)
    code, s = run_json(capsys, "--n", "3")
    assert (code, s["engine"], s["configurations"]) == (0, "simulate", 13_840)
    assert [k["engine"] for k in s["engine_choice"]["skipped"]] == ["kernel", "summary", "explicit"]
    assert all("13,840 configurations > 10,000" in k["reason"] for k in s["engine_choice"]["skipped"][1:])
    assert run_json(capsys, "--n", "3", "--sample", "500")[1]["engine"] == "summary"


# -- issue 32: check-safety is parse -> one API call -> print -------------------------------
def test_check_safety_modules_import_nothing_below_the_api():
    import ast
    from pathlib import Path

    import checkers.cli

    allowed = ("checkers.api", "checkers.cli", "checkers.vocabulary", "checkers.limits", "models.errors")
    folder = Path(checkers.cli.__file__).parent
    seen = []
    for name in ("check_safety.py", "safety_text.py", "all_priorities.py", "__init__.py"):
        for node in ast.walk(ast.parse((folder / name).read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules = [node.module]
            elif isinstance(node, ast.Import):
                modules = [a.name for a in node.names]
            else:
                continue
            for module in modules:
                if module.split(".")[0] in ("checkers", "models", "resolvers", "proofs"):
                    assert any(module == a or module.startswith(a + ".") for a in allowed), (name, module)
                    seen.append(module)
    assert "checkers.api" in seen and len(seen) >= 6  # the walk found the imports it vets


def test_options_are_resolved_once_per_check(monkeypatch, capsys):
    import checkers.api.safety as safety

    calls = []
    real = safety.disturbance_from
    monkeypatch.setattr(safety, "disturbance_from", lambda *a, **k: calls.append(a) or real(*a, **k))
    resolved = []
    real_resolve = safety.resolve_safety
    monkeypatch.setattr(safety, "resolve_safety", lambda o: resolved.append(o.n) or real_resolve(o))
    assert main(["--n", "2", "--delays", "1", "--engine", "explicit", "--json", "--no-progress"]) == 1
    assert json.loads(capsys.readouterr().out)["robustness"]["loss_of_separation"] == 525
    assert (len(calls), resolved) == (1, [2])  # the disturbance is built once, by the one resolution
    calls.clear()
    assert main(["--n", "1-2", "--delays", "1", "--engine", "explicit", "--json", "--no-progress"]) == 1
    assert [s["n"] for s in json.loads(capsys.readouterr().out)] == [1, 2]
    assert (len(calls), resolved) == (2, [2, 1, 2])  # once per N, every N before the first runs


@pytest.mark.parametrize("options, named, flags", [
    (dict(workers=2, scheduler="tcp://127.0.0.1:1"), "workers and scheduler are exclusive",
     "--workers and --scheduler are exclusive"),
    (dict(scheduler="nonsense"), "scheduler 'nonsense': expected tcp://", "--scheduler 'nonsense': expected tcp://"),
    (dict(seed=3), "seed is the seed of sample: give sample=K too", "--seed is the seed of --sample: give --sample K too"),
    (dict(fuel=40_000), "fuel 40000 is too large", "argument --fuel: 40000 is too large"),
    (dict(engine="summary", results="{tmp}/r.jsonl"), "engine summary: summary only: no per-configuration records "
     "(records)", "--engine summary: summary only: no per-configuration records (--results, --oracle)"),
    (dict(smc=True, sample=5), "smc draws its own independent samples: it takes no sample",
     "--smc draws its own independent samples: it takes no --sample"),
])
def test_an_api_error_names_the_parameter_and_the_command_its_flag(tmp_path, capsys, options, named, flags):
    from models.errors import AAMError

    from checkers.api import check_safety

    options = {k: v.format(tmp=tmp_path) if isinstance(v, str) else v for k, v in options.items()}
    with pytest.raises(AAMError) as caught:
        check_safety(n=2, **options)
    assert named in str(caught.value) and "--" not in str(caught.value)
    argv = ["--n", "2"]
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        argv += [flag] if value is True else [flag, str(value)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flags in err[0], err
    assert not (tmp_path / "r.jsonl").exists()


def test_a_list_of_n_is_refused_whole_before_any_n_runs(tmp_path, capsys):
    traces = tmp_path / "traces"
    # N = 3 has 13,840 configurations, N = 2 only 1,050: the sample fails at the second N, before the first runs
    assert main(["--n", "3,2", "--sample", "2000", "--traces", str(traces), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["check-safety: error: N=2: sample size must be in 1..1050, got 2000"]
    assert not traces.exists()  # nothing ran, nothing was written
    from checkers.api import SafetyOptions, run_safety_series

    reports = run_safety_series(SafetyOptions(engine="summary"), [2, 3])
    assert [(r.options.n, r.configurations, r.verdict) for r in reports] == [(2, 1050, "holds"), (3, 13840, "holds")]
