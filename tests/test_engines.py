"""Engines behind one interface: every engine agrees with the reference simulator, byte for byte.

``check-safety --n 4 --results`` must stay byte-identical across refactorings; these tests
pin the cheaper equivalent at N = 3 (every engine's ``--results`` file equal to the
``simulate`` engine's) and check that the registry takes new engines of both shapes — a
preferred tally engine (the compiled kernel) and a verdict-only engine asked for by name
(SPIN) — with no change to the command-line code.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from models.errors import ConfigurationError, OptionError
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver
from resolvers.registry import make_resolver
from resolvers.rules import load_rules

from checkers.cli import FLAGS
from checkers.cli.check_safety import main
from checkers.engines import base
from checkers.engines.base import (
    HOLDS,
    VIOLATION,
    Engine,
    ReadyTrace,
    Recorder,
    Report,
    Request,
    choose,
    engine_named,
    load_builtin,
    register,
)
from checkers.progress import show_progress
from checkers.results import Tally, run_configuration
from checkers.traces.format import load_trace, replay, run_to_trace
from checkers.traces.writer import TraceWriter, traces_folder

ALL_STAND_ON = '[angles]\n60 = "stand_on"\n120 = "stand_on"\n180 = "stand_on"\n'
N3 = 13_840  # configurations of N = 3 on hex:2, min plan length 4 (SPEC §2; tests/test_cli.py)


@pytest.fixture(scope="module")
def stand_on(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rules") / "stand-on.toml"
    path.write_text(ALL_STAND_ON)
    return path


def _run(capsys, *argv) -> tuple[int, dict, str]:
    code = main(["--json", "--no-progress", *argv])
    captured = capsys.readouterr()
    return code, json.loads(captured.out), captured.err


@pytest.fixture(scope="module")
def simulated(tmp_path_factory, stand_on) -> tuple[dict, bytes, Path]:
    """The simulate engine's summary, --results file and traces at N = 3 under the all-stand-on rules."""
    folder = tmp_path_factory.mktemp("simulate")
    out = folder / "r.jsonl"
    argv = ["--json", "--no-progress", "--n", "3", "--rules", str(stand_on), "--engine", "simulate",
            "--results", str(out), "--traces", str(folder / "traces"), "--max-traces", "2"]
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main(argv) == 1
    return json.loads(buffer.getvalue()), out.read_bytes(), folder / "traces"


@pytest.fixture(scope="module")
def reference(simulated) -> bytes:
    return simulated[1]


def test_the_reference_has_violations_to_compare(reference):
    lines = reference.decode().splitlines()
    records = [json.loads(line) for line in lines]
    assert len(records) == N3 and [r["index"] for r in records] == list(range(N3))
    # the rule set loses separation often: records with a los block are compared too
    assert sum(r["outcome"] == "loss_of_separation" for r in records) > 1000
    assert sum(r["los"] is not None for r in records) > 1000


@pytest.mark.parametrize("engine", ["explicit", "auto"])
def test_every_record_engine_writes_the_simulators_results_byte_for_byte(tmp_path, capsys, stand_on, reference,
                                                                        engine):
    out = tmp_path / "r.jsonl"
    code, s, err = _run(capsys, "--n", "3", "--rules", str(stand_on), "--engine", engine, "--results", str(out))
    assert code == 1 and s["configurations"] == N3
    assert s["engine"] == "explicit"  # auto takes the explorer when records are asked for
    assert out.read_bytes() == reference


def test_campaign_paths_give_the_same_records_on_a_sample(tmp_path, capsys, stand_on, reference):
    # explicit through campaign chunks (--store) and simulate on worker processes: the
    # records of a sample are the reference's lines at those indices, byte for byte.
    by_index = reference.decode().splitlines()
    seen = 0
    for extra, engine in ((["--store", str(tmp_path / "s.sqlite")], "explicit"), (["--workers", "2"], "simulate")):
        out = tmp_path / f"{engine}.jsonl"
        code, s, _ = _run(capsys, "--n", "3", "--rules", str(stand_on), "--sample", "3500", "--seed", "7",
                          "--engine", engine, "--results", str(out), *extra)
        lines = out.read_text().splitlines()
        assert code == 1 and len(lines) == 3500 and s["engine"] == engine
        assert lines == [by_index[json.loads(line)["index"]] for line in lines]
        seen += len(lines)
    assert seen == 7000


def test_summary_engine_tally_and_traces_equal_the_simulators(tmp_path, capsys, stand_on, simulated):
    b, _, simulated_traces = simulated
    code, a, _ = _run(capsys, "--n", "3", "--rules", str(stand_on), "--engine", "summary",
                      "--traces", str(tmp_path), "--max-traces", "2")
    assert code == 1
    for key in ("configurations", "outcomes", "inefficiency", "first_violation", "p_loss_of_separation"):
        assert a[key] == b[key], key
    names = [Path(p).name for p in a["traces"]]
    assert names == [Path(p).name for p in b["traces"]] and len(names) >= 2
    for name in names:
        assert (tmp_path / name).read_bytes() == (simulated_traces / name).read_bytes()
        assert replay(load_trace(tmp_path / name)) == []


def test_auto_explains_its_choice_on_stderr_and_in_json(tmp_path, capsys):
    code, s, err = _run(capsys, "--n", "2", "--results", str(tmp_path / "r.jsonl"))
    assert code == 0
    from checkers.explore import kernel as compiled

    kernel = s["engine_choice"]["skipped"][0]
    # The compiled kernel leaves small spaces to the explorer; without numba it says it is
    # missing instead.  Either way the exact reason (this passed on both before).
    assert kernel == {"engine": "kernel", "reason": compiled.unavailable() or (
        "1,050 configurations: the vectorised explorer finishes first (the kernel's fixed cost is loading numba, "
        "about 0.8 s of CPU)")}
    line = f"check-safety: auto: chose explicit (skipped kernel: {kernel['reason']}; summary: summary only: " \
           "no per-configuration records (--results, --oracle))"
    assert err.strip() == line
    assert s["engine_choice"] == {"engine": "explicit", "auto": True, "skipped": [kernel,
        {"engine": "summary", "reason": "summary only: no per-configuration records (--results, --oracle)"}]}
    code, s, err = _run(capsys, "--n", "2", "--resolver", "collaborative-dynamic", "--sample", "50")
    assert code == 0 and s["engine"] == "simulate"
    assert [k["engine"] for k in s["engine_choice"]["skipped"]] == ["kernel", "summary", "explicit"]
    assert "no vectorised step for the collaborative-dynamic resolver" in err
    code, s, err = _run(capsys, "--n", "2", "--engine", "summary")
    assert err == "" and s["engine_choice"] == {"engine": "summary", "auto": False, "skipped": []}


@pytest.mark.parametrize("argv, words", [
    (["--engine", "summary", "--results", "{tmp}/r.jsonl"], "--engine summary: summary only"),
    (["--engine", "summary", "--store", "{tmp}/s.sqlite"], "--engine summary: runs in this process"),
    (["--engine", "summary", "--resolver", "collaborative"], "no vectorised step for the collaborative"),
    (["--engine", "smt", "--results", "{tmp}/r.jsonl"], "--engine smt: answers whether"),
    (["--engine", "simulate", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "exclusive"),
    (["--smt-search", "symbolic"], "--smt-search is an option of --engine smt"),
    (["--engine", "explicit", "--depth", "3"], "--depth is an option of --engine smt"),
])
def test_an_engine_that_cannot_run_the_check_says_why_in_one_line(tmp_path, capsys, argv, words):
    argv = [a.format(tmp=tmp_path) for a in argv]
    assert main(["--n", "2", *argv]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # refused before any file was created


# -- new engines plug in: one module, one registry entry, no CLI change --------------------
class FakeSpin(Engine):
    """Shaped like the SPIN engine: verdict only, its own trace documents, its own counts."""

    name = "fake-spin"
    description = "a verdict engine for tests"
    automatic = False

    def run(self, request, *, on_result=None):
        conf = request.space.unrank(0)
        run = run_configuration(request.lattice, conf, request.resolver, fuel=request.fuel).run
        doc = run_to_trace(run, resolver=request.resolver_name, rules=request.resolver.describe(),
                           min_len=request.min_len)
        return Report(None, verdict=VIOLATION, traces=[ReadyTrace("livelock", doc, 0), ReadyTrace("livelock", doc, 1)],
                      stats={"fake": {"states_stored": 1234, "depth_reached": 56}})


class FakeKernel(Engine):
    """Shaped like the compiled kernel: preferred by auto when installed; streams records."""

    name = "fake-kernel"
    description = "a preferred tally engine for tests"
    installed = True

    def unavailable(self):
        return None if self.installed else "needs the Python package numba"

    def run(self, request, *, on_result=None):
        recorder = Recorder(request, on_result)
        for i in request.indices:
            recorder.add(run_configuration(request.lattice, request.space.unrank(i), request.resolver,
                                           fuel=request.fuel))
        return recorder.report(stats={"fake_kernel": {"compiled": True}})


@pytest.fixture
def registry(monkeypatch):
    load_builtin()
    monkeypatch.setattr(base, "ENGINES", dict(base.ENGINES))
    return base.ENGINES


def test_a_verdict_only_engine_runs_through_the_same_command(registry, tmp_path, capsys):
    register(FakeSpin())
    code, s, err = _run(capsys, "--n", "2", "--engine", "fake-spin", "--traces", str(tmp_path), "--max-traces", "1")
    assert code == 1 and err == ""
    assert (s["engine"], s["verdict"], s["fake"]) == ("fake-spin", VIOLATION, {"states_stored": 1234, "depth_reached": 56})
    assert "outcomes" not in s  # no tally, no made-up counts
    assert [Path(p).name for p in s["traces"]] == ["livelock-00000000.json"]  # --max-traces applies
    assert main(["--no-progress", "--n", "2", "--engine", "fake-spin"]) == 1
    text = capsys.readouterr().out
    # numbers, not text: the command formats the verdict; figures it does not know stay in --json
    assert text.strip().endswith("VIOLATION (fake-spin)") and "1,234" not in text
    # asked for by name only
    code, s, _ = _run(capsys, "--n", "2")
    assert s["engine"] == "summary" and "fake-spin" not in [k["engine"] for k in s["engine_choice"]["skipped"]]


class TalkingSpin(FakeSpin):
    """FakeSpin with its own output: the figures' lines and the verdict line are the engine's."""

    name = "talking-spin"

    def stats_lines(self, request, report):
        return [f"  fake states          {report.stats['fake']['states_stored']:>10,}  of {request.space.count:,}"]

    def headline(self, request, report):
        return f"VIOLATION (talking-spin, depth {report.stats['fake']['depth_reached']})"


def test_a_new_engine_renders_its_own_lines_which_the_command_prints_unknowing(registry, capsys):
    register(TalkingSpin())
    assert main(["--no-progress", "--n", "2", "--engine", "talking-spin"]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert "  fake states               1,234  of 1,050" in lines
    assert lines[-1] == "VIOLATION (talking-spin, depth 56)"
    from checkers.api import check_safety

    report = check_safety(n=2, engine="talking-spin")  # the API gives the same lines
    assert report.engine_lines() == ["  fake states               1,234  of 1,050"]
    assert report.engine_headline() == "VIOLATION (talking-spin, depth 56)"


def test_a_preferred_engine_takes_auto_and_is_skipped_with_its_reason_when_missing(registry, tmp_path, capsys):
    registry.pop("kernel", None)  # the real compiled kernel would decline this small space first
    kernel = register(FakeKernel(), before="summary")
    assert list(registry)[:2] == ["fake-kernel", "summary"]
    out = tmp_path / "k.jsonl"
    code, s, err = _run(capsys, "--n", "2", "--results", str(out))
    assert code == 0 and s["engine"] == "fake-kernel" and s["fake_kernel"] == {"compiled": True}
    assert err.strip() == "check-safety: auto: chose fake-kernel"
    assert len(out.read_text().splitlines()) == s["configurations"] == 1_050
    kernel.installed = False
    code, s, err = _run(capsys, "--n", "2")
    assert s["engine"] == "summary"
    assert err.strip() == "check-safety: auto: chose summary (skipped fake-kernel: needs the Python package numba)"
    assert main(["--n", "2", "--engine", "fake-kernel"]) == 2
    assert "--engine fake-kernel: needs the Python package numba" in capsys.readouterr().err


def test_registry_names_engines_and_refuses_unknown_ones():
    load_builtin()
    assert list(base.ENGINES)[:5] == ["kernel", "summary", "explicit", "simulate", "smt"]
    assert list(base.BUILTIN) == ["kernel", "summary", "explicit", "simulate", "smt", "spin"]
    with pytest.raises(OptionError, match="unknown engine 'warp' \\(available: auto, kernel, summary, explicit, simulate, smt"):
        engine_named("warp")


def _request(**changes) -> Request:
    lattice = parse_lattice("hex:2")
    space = ConfigurationSpace(lattice, 3, min_len=4)
    fields = dict(space=space, resolver=ImplicitResolver(), fuel=20)
    return Request(**{**fields, **changes})


def test_choose_walks_the_preference_order_with_reasons():
    collaborative = dict(resolver=make_resolver("collaborative-dynamic"))
    picks = {
        "summary": _request(),
        "explicit": _request(records=True),
        "kernel": _request(records=True, workers=2),  # the compiled kernel on 2 threads
        "simulate": _request(records=True, workers=2, **collaborative),
    }
    for expected, request in picks.items():
        assert choose(request).engine.name == expected
    assert choose(_request(store="x.sqlite")).engine.name == "kernel"  # as campaign chunks
    passed = choose(_request(store="x.sqlite", **collaborative)).passed_over
    assert [name for name, _ in passed] == ["kernel", "summary", "explicit"]
    assert passed[1][1] == "runs in this process: no {store} or {scheduler}"  # options named, not flags
    assert base.spell(passed[1][1]) == "runs in this process: no store or scheduler"
    assert base.spell(passed[1][1], FLAGS) == "runs in this process: no --store or --scheduler"


def test_reasons_name_options_and_the_command_spells_them():
    assert base.spell("{sample:K} and {records}") == "sample=K and records"
    assert base.spell("{sample:K} and {records}", FLAGS) == "--sample K and --results, --oracle"
    assert base.spell("{smt_search} of {engine}", FLAGS) == "--smt-search of --engine"
    # braces that name no option (a rules name, say) are left alone
    assert base.spell("rules '{x}' and {depth_of}", FLAGS) == "rules '{x}' and {depth_of}"
    for engine in (e for e in base.ENGINES.values() if e.name in base.BUILTIN):
        for request in (_request(records=True), _request(store="x.sqlite"), _request(workers=2, scheduler="tcp://h:1")):
            why = engine.refusal(request) or ""
            assert "--" not in why, (engine.name, why)  # no flag spelling left in an engine


def test_a_request_takes_its_fields_from_space_and_resolver_and_is_checked():
    r = _request()
    assert (r.lattice, r.n, r.min_len, r.resolver_name) == (r.space.lattice, 3, 4, "implicit")
    assert r.exhaustive and r.indices == range(N3) and r.total == N3
    assert not _request(indices=[0, 5]).exhaustive and not _request(indices=range(1, N3)).exhaustive
    assert _request(indices=range(N3)).exhaustive
    for bad in (dict(indices=[0, N3]), dict(indices=[-1]), dict(indices=range(N3 + 1))):
        with pytest.raises(ConfigurationError):  # its indices are what an engine unranks
            _request(**bad)
    # Its options are checked once, before a request is built (resolve_safety), not again here.
    from checkers.api import SafetyOptions, resolve_safety

    checked = 0
    for bad, words in ((dict(fuel=0), "fuel must be"), (dict(max_traces=-1, traces="t"), "max_traces must be"),
                       (dict(workers=0), "workers must be")):
        with pytest.raises(OptionError, match=words):
            resolve_safety(SafetyOptions(**bad))
        checked += 1
    assert checked == 3
    import dataclasses

    assert {f.name for f in dataclasses.fields(Request)}.isdisjoint({"lattice", "min_len", "resolver_name", "exhaustive"})


def test_report_verdict_follows_the_tally_and_is_checked():
    lattice = parse_lattice("hex:2")
    assert Report(Tally(lattice)).verdict == HOLDS
    with pytest.raises(ValueError, match="verdict must be"):
        Report(None, verdict="maybe")
    with pytest.raises(ValueError, match="verdict must be"):
        Report(None)  # a verdict engine must say what it found


# -- the one trace writer and the one progress rule ---------------------------------------
def test_trace_writer_keeps_the_limit_per_kind_and_resimulates(tmp_path):
    lattice = parse_lattice("hex:2")
    space = ConfigurationSpace(lattice, 3, min_len=4)
    resolver = ImplicitResolver(rules=load_rules(None).with_(actions=((60, "stand_on"), (120, "stand_on"),
                                                                      (180, "stand_on")), name="stand-on"))
    writer = TraceWriter(tmp_path, lattice=lattice, resolver=resolver, resolver_name="implicit", fuel=20, min_len=4,
                         max_per_kind=2)
    bad = [i for i in range(2000) if run_configuration(lattice, space.unrank(i), resolver, fuel=20).violation]
    assert len(bad) >= 3
    written = [writer.add("loss_of_separation", space.unrank(i)) for i in bad[:3]]
    assert written[2] is None and len(writer.written) == 2 and not writer.wants("loss_of_separation")
    for path in writer.written:
        trace = load_trace(path)
        assert trace.document["violation"]["kind"] == "loss_of_separation" and replay(trace) == []
    nowhere = TraceWriter(None, lattice=lattice, resolver=resolver, resolver_name="implicit", fuel=20, min_len=4,
                          max_per_kind=5)
    assert nowhere.add("loss_of_separation", space.unrank(bad[0])) is None and nowhere.written == []


def test_traces_folder_is_created_or_named_in_one_line(tmp_path):
    assert traces_folder(None) is None
    assert traces_folder(tmp_path / "a" / "b").is_dir()
    (tmp_path / "file").write_text("")
    with pytest.raises(OptionError, match="cannot create traces directory") as caught:
        traces_folder(tmp_path / "file" / "sub")
    from checkers.cli import FLAGS

    assert caught.value.spelled(FLAGS).startswith("cannot create --traces directory")  # the command's reading


def test_one_progress_rule(monkeypatch):
    import sys

    class Tty:
        def __init__(self, tty):
            self.tty = tty

        def isatty(self):
            return self.tty

        def write(self, _):
            pass

    cases = 0
    for err_tty in (True, False):
        for out_tty in (True, False):
            monkeypatch.setattr(sys, "stderr", Tty(err_tty))
            monkeypatch.setattr(sys, "stdout", Tty(out_tty))
            assert show_progress(True) and not show_progress(False)
            assert show_progress(None) == err_tty
            assert show_progress(None, json_output=True) == (err_tty and out_tty)
            cases += 1
    assert cases == 4


@pytest.mark.slow
def test_n4_results_are_the_pinned_bytes(tmp_path, capsys):
    # Regression pin: the md5 of `check-safety --n 4 --results` before the engine registry
    # (the explorer streaming records); the N = 3 tests above derive equality independently.
    out = tmp_path / "n4.jsonl"
    assert main(["--n", "4", "--no-progress", "--json", "--results", str(out)]) == 1
    capsys.readouterr()
    assert hashlib.md5(out.read_bytes()).hexdigest() == "4c9cf2125cfded4e0b4260c6b0bfae3f"


def test_the_explicit_engine_runs_its_own_explorer_never_another_engine(monkeypatch, capsys):
    from checkers.engines import summary

    def no(*_a, **_k):
        raise AssertionError("the explicit engine handed the request to the summary engine")

    monkeypatch.setattr(summary.SummaryEngine, "run", no)
    code, s, _ = _run(capsys, "--n", "2", "--engine", "explicit")
    assert code == 0 and s["engine"] == "explicit" and s["outcomes"]["safe"] == s["configurations"] == 1_050
    assert s["explorer"]["path"] == "vectorised" and s["explorer"]["states_generated"] > 1_050


def test_the_explicit_engine_without_records_tallies_its_explorer_arrays(monkeypatch, capsys, stand_on, tmp_path):
    """No record asked for: no ConfigResult is built per configuration, and the figures (tally,
    first violations, the explorer's counters) are those of the streamed records, at N = 3
    under rules that lose separation often."""
    from checkers.explore import scenarios

    code, streamed, _ = _run(capsys, "--n", "3", "--rules", str(stand_on), "--engine", "explicit",
                              "--results", str(tmp_path / "r.jsonl"))
    assert code == 1 and streamed["outcomes"]["loss_of_separation"] > 1000

    def no(*_a, **_k):
        raise AssertionError("records were built although none was asked for")

    monkeypatch.setattr(scenarios, "explicit_engine", no)
    code, tallied, _ = _run(capsys, "--n", "3", "--rules", str(stand_on), "--engine", "explicit")
    assert code == 1 and tallied["engine"] == "explicit"
    keys = ("configurations", "outcomes", "inefficiency", "first_violation", "verdict")
    assert {k: tallied[k] for k in keys} == {k: streamed[k] for k in keys}
    counters = ("states_generated", "distinct_states", "path")
    assert {k: tallied["explorer"][k] for k in counters} == {k: streamed["explorer"][k] for k in counters}


def test_help_reads_autos_thresholds_from_the_engines(monkeypatch):
    from checkers.cli.check_safety import build_parser
    from checkers.engines import kernel

    text = " ".join(build_parser().format_help().split())
    assert f"from {kernel.SMALL:,} configurations" in text
    assert f"up to {base.EXPLORER_MAX_CONFIGURATIONS:,} configurations" in text
    monkeypatch.setattr(kernel, "SMALL", 12_345)
    monkeypatch.setattr(base, "EXPLORER_MAX_CONFIGURATIONS", 67_890)
    text = " ".join(build_parser().format_help().split())
    assert "from 12,345 configurations" in text and "up to 67,890 configurations" in text


def test_no_private_attribute_is_reached_across_modules():
    # `x._name` where no code in the same module defines `_name` (a def, a class, an
    # assignment): a private attribute of another module's object (kernel._threads,
    # executor._client were).  Third-party internals we read on purpose are listed with why.
    import ast

    allowed = {
        ("checkers/explore/kernel/__init__.py", "_cache"),  # numba's cache path, guarded by try
        ("checkers/campaigns/executors.py", "_exit"),  # os._exit in forked pool workers
    }
    root = Path(__file__).resolve().parent.parent
    found, modules = [], 0
    for path in sorted((root / "checkers").rglob("*.py")):
        tree = ast.parse(path.read_text())
        modules += 1
        defined = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                defined.add(node.name)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                defined.add(node.id)
            elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
                defined.add(node.attr)
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                defined.add(node.target.id)
        rel = str(path.relative_to(root))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and node.attr not in defined and (rel, node.attr) not in allowed):
                found.append(f"{rel}:{node.lineno}: .{node.attr}")
    assert modules > 50
    assert found == []


_HELD = """
import signal, sys, time
from checkers.engines import base
from checkers.interrupts import deferred_interrupts
before = signal.getsignal(signal.SIGINT)
with base.ChunkInterrupts() as held:
    print("ready 1", flush=True)
    deadline = time.monotonic() + 30
    while not held.pending and time.monotonic() < deadline:
        time.sleep(0.001)
    print("held" if held.pending else "not held", flush=True)  # held, not raised mid-chunk
    try:
        held.check()
        print("check passed")
    except KeyboardInterrupt:
        print("check raised", flush=True)
    try:
        print("ready 2", flush=True)
        time.sleep(30)
        print("second not raised")
    except KeyboardInterrupt:
        print("second raised", flush=True)  # the user insists: at once
print("restored" if signal.getsignal(signal.SIGINT) is before else "not restored", flush=True)
try:
    with deferred_interrupts():  # inside a compile: every signal held to the end of the block
        print("ready 3", flush=True)
        time.sleep(1.0)
        print("ready 4", flush=True)
        time.sleep(1.0)
        print("block ended", flush=True)
    print("deferred not raised")
except KeyboardInterrupt:
    print("deferred raised", flush=True)
"""


def test_chunk_interrupts_hold_a_signal_to_the_next_check_and_a_second_one_raises():
    """In a child process (no test sends a signal to its own process: issue 27): the first
    SIGINT is held to the next check, a second raises at once; under ``deferred_interrupts``
    two signals are both held to the end of the block, then raise once."""
    import os
    import signal
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": str(root) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-c", _HELD], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines = []
    try:
        for line in proc.stdout:
            lines.append(line.strip())
            if line.startswith("ready"):
                proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert lines == ["ready 1", "held", "check raised", "ready 2", "second raised", "restored", "ready 3", "ready 4",
                     "block ended", "deferred raised"], (lines, proc.stderr.read())
    assert proc.returncode == 0


def test_chunk_interrupts_check_nothing_pending():
    with base.ChunkInterrupts() as quiet:
        quiet.check()  # nothing pending: no exception
