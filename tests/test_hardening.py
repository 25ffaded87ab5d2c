"""Regression tests for issue 11: every bad input one line and exit 2, nothing on disk
destroyed, no masked verdict, no orphan process, one writer per store, interrupts 130.

One test per case of the issue, and per defect found the same way since.  Most run the
command in-process (``main(argv)``); pipes, signals and process trees need a subprocess.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from models.errors import OptionError

from checkers.campaigns.executors import parse_scheduler_address
from checkers.campaigns.store import ResultStore
from checkers.cli.check_safety import main as check_safety
from checkers.cli.check_trace import main as check_trace
from checkers.cli.common import AtomicText, entry_point
from checkers.cli.compare_resolvers import main as compare_resolvers
from checkers.cli.prove_pairwise import main as prove_pairwise
from checkers.cli.show_trace import main as show_trace

ROOT = Path(__file__).resolve().parent.parent
LOS = ROOT / "docs" / "traces" / "loss_of_separation-n4-00007961.json"
WEAK = ROOT / "examples" / "weak-rules.toml"
ENV = dict(os.environ)  # conftest has put this checkout first on PYTHONPATH


def one_line_error(capsys, words: str = "") -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert words in lines[0], lines[0]
    return lines[0]


def _fingerprint(*paths: Path) -> list[bytes | None]:
    return [p.read_bytes() if p.exists() else None for p in paths]


def _command(module: str, *args: str) -> list[str]:
    return [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())", *args]


def _popen(argv: list[str], **kw) -> subprocess.Popen:
    # SIGINT back to its default in the child: a shell that started pytest in the
    # background leaves it ignored, and Python would then never raise KeyboardInterrupt.
    return subprocess.Popen(argv, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kw)


# -- malformed --scheduler addresses ------------------------------------------------------
@pytest.mark.parametrize("address", ["garbage", "tcp://", "http://127.0.0.1:8786", "tcp://127.0.0.1:abc",
                                     "tcp://127.0.0.1:70000", "tcp://:8786", ""])
def test_a_malformed_scheduler_address_is_one_line(address, capsys):
    assert check_safety(["--n", "2", "--scheduler", address]) == 2
    one_line_error(capsys, "--scheduler")
    with pytest.raises(OptionError):
        parse_scheduler_address(address)


def test_a_wellformed_scheduler_address_passes():
    assert parse_scheduler_address(" tcp://127.0.0.1:8786 ") == "tcp://127.0.0.1:8786"
    assert parse_scheduler_address("tls://[::1]:8786") == "tls://[::1]:8786"


# -- output paths refused before any work -------------------------------------------------
@pytest.mark.parametrize("argv", [["-o", "/proc/aam-x.png"], ["-o", "/nonexistent/x.png"], ["--animate", "/proc/x.gif"],
                                  ["-o", "{dir}/sub/x.svg"], ["-o", "{dir}"]])
def test_show_trace_refuses_an_unwritable_output(argv, tmp_path, capsys):
    (tmp_path / "x.png").mkdir()
    argv = [a.replace("{dir}", str(tmp_path)) if a != "{dir}" else str(tmp_path / "x.png") for a in argv]
    assert show_trace([str(LOS), *argv]) == 2
    one_line_error(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png"]


def test_show_trace_writes_its_picture_whole(tmp_path, capsys):
    out = tmp_path / "pic.svg"
    out.write_text("old")
    assert show_trace([str(LOS), "-o", str(out)]) == 0
    assert out.read_text().lstrip().startswith("<?xml") and [p.name for p in tmp_path.iterdir()] == ["pic.svg"]


def test_prove_pairwise_refuses_its_trace_output_before_the_proof(capsys):
    started = time.perf_counter()
    assert prove_pairwise(["--rules", str(WEAK), "--trace-out", "/nonexistent/x.json"]) == 2
    one_line_error(capsys, "--trace-out")
    assert time.perf_counter() - started < 5  # refused up front, not after Z3


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "-1", "0", "x"])
def test_prove_pairwise_timeout_must_be_a_finite_positive_number(value, capsys):
    assert prove_pairwise(["--timeout", value]) == 2
    one_line_error(capsys, "--timeout")


def test_prove_pairwise_does_not_overwrite_its_rules(tmp_path, capsys):
    rules = tmp_path / "r.toml"
    rules.write_bytes(WEAK.read_bytes())
    assert prove_pairwise(["--rules", str(rules), "--trace-out", str(rules)]) == 2
    one_line_error(capsys, "--rules")
    assert rules.read_bytes() == WEAK.read_bytes()


# -- traces that are valid JSON with a wrong field ----------------------------------------
@pytest.mark.parametrize("edit", [
    lambda d: d["aircraft"][0].__setitem__("priority", "high"),
    lambda d: d["aircraft"][1].__setitem__("priority", None),
    lambda d: d["aircraft"][0].pop("id"),
    lambda d: d["steps"][0]["positions"].__setitem__(0, "high"),
    lambda d: d["steps"][1]["headings"].__setitem__(0, 7),
    lambda d: d["steps"][2].__setitem__("t", "two"),
    lambda d: d["steps"][0]["positions"].__setitem__(0, [9, 9]),
    lambda d: d["violation"].pop("kind"),
    lambda d: d["violation"].__setitem__("aircraft", [1, 99]),
    lambda d: d.__setitem__("violation", "boom"),
    lambda d: d.__setitem__("vertices", 7),
    lambda d: d.__setitem__("fuel", True),
    lambda d: d.__setitem__("index", -4),
])
def test_a_trace_with_a_wrong_field_is_one_line_for_both_commands(edit, tmp_path, capsys):
    doc = json.loads(LOS.read_text())
    edit(doc)
    path = tmp_path / "t.json"
    path.write_text(json.dumps(doc))
    for command in (check_trace, show_trace):
        assert command([str(path)]) == 2
        one_line_error(capsys, "t.json")


def test_check_trace_of_an_endless_file_is_refused(capsys):
    assert check_trace(["/dev/zero"]) == 2
    one_line_error(capsys, "larger than")


@pytest.mark.parametrize("option, suffix", [("--rules", ".json"), ("--lattice", ".json")])
def test_deeply_nested_input_is_one_line(option, suffix, tmp_path, capsys):
    path = tmp_path / f"deep{suffix}"
    path.write_text("[" * 100_000)
    assert check_safety(["--n", "2", option, str(path)]) == 2
    one_line_error(capsys, "nested too deeply")


def test_rules_from_an_endless_device_are_refused(capsys):
    assert check_safety(["--n", "2", "--rules", "/dev/zero"]) == 2
    one_line_error(capsys, "larger than")


# -- data loss ------------------------------------------------------------------------------
def test_a_refused_store_leaves_the_results_file_alone(tmp_path, capsys):
    keep, store = tmp_path / "keep.jsonl", tmp_path / "not-a-store.txt"
    keep.write_text("precious\n")
    store.write_text("not a store\n")
    assert check_safety(["--n", "2", "--results", str(keep), "--store", str(store)]) == 2
    one_line_error(capsys, "--store")
    assert keep.read_text() == "precious\n" and store.read_text() == "not a store\n"


def test_results_and_store_cannot_be_one_file(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    assert check_safety(["--n", "2", "--store", str(store), "--no-progress"]) == 0
    capsys.readouterr()
    before = store.read_bytes()
    assert check_safety(["--n", "2", "--store", str(store), "--results", str(store)]) == 2
    one_line_error(capsys, "same file")
    assert store.read_bytes() == before


def test_results_cannot_overwrite_the_rules(tmp_path, capsys):
    rules = tmp_path / "r.toml"
    rules.write_bytes(WEAK.read_bytes())
    assert check_safety(["--n", "2", "--rules", str(rules), "--results", str(rules)]) == 2
    one_line_error(capsys, "--rules")
    assert rules.read_bytes() == WEAK.read_bytes()


def test_a_failed_run_leaves_an_old_results_file_as_it_was(tmp_path, capsys):
    results = tmp_path / "r.jsonl"
    results.write_text("old\n")
    assert check_safety(["--n", "2", "--results", str(results), "--traces", "/proc/aam-t"]) == 2
    one_line_error(capsys, "--traces")
    assert results.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["r.jsonl"]


def test_a_refused_run_creates_no_traces_directory(tmp_path, capsys):
    traces = tmp_path / "new" / "traces"
    assert check_safety(["--n", "2", "--traces", str(traces), "--store", str(tmp_path / "dir-missing" / "s")]) == 2
    one_line_error(capsys)
    assert list(tmp_path.iterdir()) == []


def test_a_results_file_is_replaced_whole(tmp_path, capsys):
    results = tmp_path / "r.jsonl"
    results.write_text("old\n")
    assert check_safety(["--n", "2", "--results", str(results), "--no-progress"]) == 0
    lines = results.read_text().splitlines()
    assert len(lines) == 1050 and json.loads(lines[0])["index"] == 0
    assert [p.name for p in tmp_path.iterdir()] == ["r.jsonl"]  # no temporary file left


def test_compare_resolvers_refused_creates_nothing(tmp_path, capsys):
    foreign = tmp_path / "f.sqlite"
    foreign.write_text("text")
    assert compare_resolvers(["--n", "2", "-o", str(tmp_path / "report"), "--store", str(foreign)]) == 2
    one_line_error(capsys, "--store")
    assert [p.name for p in tmp_path.iterdir()] == ["f.sqlite"]


# -- masked verdicts --------------------------------------------------------------------
@pytest.mark.parametrize("engine", ["kernel", "explicit"])
def test_a_closed_pipe_does_not_turn_a_violation_into_0(engine):
    # The pipeline's status is head's; ask bash for check-safety's own. N = 3 under the weak
    # rules (561 losses, 13,840 records of ~2 MB: far past the pipe's buffer) for both
    # engines that write records, rather than N = 4 (122,415 records, 12.8 s against 3.5 and
    # 1.9 s here; issue 32).
    proc = subprocess.run(["bash", "-c", f"{sys.executable} -m checkers --n 3 --rules {WEAK} --engine {engine} "
                           "--results /dev/stdout --no-progress | head -1 > /dev/null; echo ${PIPESTATUS[0]}"],
                          env=ENV, capture_output=True, text=True, timeout=300)
    assert proc.stdout.strip() == "1", proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_crash_is_inconclusive_not_a_violation(capsys):
    def boom(argv):
        raise RuntimeError("a bug")

    assert entry_point("demo", boom)([]) == 3
    err = capsys.readouterr().err
    assert "RuntimeError: a bug" in err and err.strip().splitlines()[-1].startswith("demo: internal error")


def test_a_broken_pipe_before_the_verdict_is_inconclusive(capsys):
    def closed(argv):
        raise BrokenPipeError

    assert entry_point("demo", closed)([]) == 3


def test_an_interrupt_anywhere_is_130_in_one_line(capsys):
    def interrupted(argv):
        raise KeyboardInterrupt

    assert entry_point("demo", interrupted)([]) == 130
    assert capsys.readouterr().err == "demo: interrupted\n"


def test_atomic_text_keeps_the_old_file_until_commit(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    out = AtomicText(target, option="--out")
    out.write("new")
    assert target.read_text() == "old"
    out.discard()
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["out.txt"]
    with AtomicText(target, option="--out") as out:
        out.write("new")
    assert target.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["out.txt"]


# -- options a mode cannot honour --------------------------------------------------------
@pytest.mark.parametrize("extra", [["--results", "{tmp}/r.jsonl"], ["--store", "{tmp}/s.sqlite"], ["--oracle"],
                                   ["--scheduler", "tcp://127.0.0.1:8786"], ["--workers", "2"]])
def test_all_priorities_refuses_what_it_cannot_honour(extra, tmp_path, capsys):
    extra = [e.replace("{tmp}", str(tmp_path)) for e in extra]
    assert check_safety(["--n", "2", "--all-priorities", *extra]) == 2
    one_line_error(capsys, "--all-priorities")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra", [["--results", "{tmp}/r.jsonl"], ["--store", "{tmp}/s.sqlite"], ["--oracle"],
                                   ["--scheduler", "tcp://127.0.0.1:8786"], ["--workers", "2"]])
def test_smt_refuses_what_it_cannot_honour(extra, tmp_path, capsys):
    extra = [e.replace("{tmp}", str(tmp_path)) for e in extra]
    assert check_safety(["--n", "2", "--engine", "smt", "--depth", "1", *extra]) == 2
    one_line_error(capsys, "--engine smt")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, words", [
    (["--seed", "3"], "--sample"),
    (["--max-traces", "3"], "--traces"),
    (["--time-limit", "5"], "strategic"),
    (["--solver", "highs"], "strategic"),
    (["--engine", "summary", "--workers", "2"], "--workers"),
    (["--workers", "100000"], "at most"),
])
def test_an_option_that_would_be_ignored_is_refused(argv, words, capsys):
    assert check_safety(["--n", "2", *argv]) == 2
    one_line_error(capsys, words)


# -- stores ------------------------------------------------------------------------------
def test_a_foreign_sqlite_file_is_refused_and_left_byte_for_byte(tmp_path, capsys):
    foreign = tmp_path / "app.sqlite"
    db = sqlite3.connect(foreign)
    db.execute("CREATE TABLE users (name TEXT)")
    db.execute("INSERT INTO users VALUES ('ann')")
    db.commit()
    db.close()
    before = foreign.read_bytes()
    assert check_safety(["--n", "2", "--store", str(foreign)]) == 2
    one_line_error(capsys, "not a results store")
    assert foreign.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["app.sqlite"]


def test_one_writer_per_store(tmp_path, capsys):
    path = tmp_path / "s.sqlite"
    with ResultStore(path):
        assert check_safety(["--n", "2", "--store", str(path)]) == 2
        one_line_error(capsys, "in use")
    assert check_safety(["--n", "2", "--store", str(path), "--no-progress"]) == 0  # free again once closed


def test_two_processes_on_one_store(tmp_path):
    path = tmp_path / "s.sqlite"
    args = ["--n", "4", "--sample", "12000", "--seed", "5", "--resolver", "collaborative", "--engine", "simulate",
            "--workers", "1", "--no-progress", "--store", str(path)]
    first = _popen([sys.executable, "-m", "checkers", *args])
    try:
        deadline = time.monotonic() + 60
        while not path.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        assert first.poll() is None, "the first run ended before the second started"
        second = subprocess.run([sys.executable, "-m", "checkers", *args], env=ENV, capture_output=True, text=True,
                                timeout=120)
        assert second.returncode == 2 and "in use" in second.stderr and "Traceback" not in second.stderr
        assert len(second.stderr.strip().splitlines()) == 1
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=120)
    assert first.returncode == 130


# -- processes die with their parent -----------------------------------------------------
def _children(pid: int) -> set[int]:
    kids = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.add(int(entry))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_of_the_parent_leaves_no_pool_worker():
    proc = subprocess.Popen([sys.executable, "-m", "checkers", "--n", "4", "--sample", "20000", "--resolver",
                             "collaborative", "--engine", "simulate", "--workers", "2", "--no-progress"],
                            env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        workers: set[int] = set()
        while len(workers) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, "the run ended before it could be killed"
            workers = _children(proc.pid)
            time.sleep(0.05)
        assert len(workers) >= 2
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 10
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = [w for w in workers if _alive(w)]
    for w in left:  # do not leave them behind if the test fails
        os.kill(w, signal.SIGKILL)
    assert not left, f"workers {left} outlived their parent"


# -- interrupts --------------------------------------------------------------------------
def _interrupt_when(proc: subprocess.Popen, ready, timeout: float = 60) -> tuple[str, str]:
    """Send SIGINT once ``ready()`` (or the stderr's first bytes) says the run is under way."""
    deadline = time.monotonic() + timeout
    while not ready() and time.monotonic() < deadline:
        assert proc.poll() is None, "the run ended before it could be interrupted"
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    return proc.communicate(timeout=120)


def _after(seconds: float):
    start = time.monotonic()
    return lambda: time.monotonic() - start >= seconds


def _z3_loaded(pid: int) -> bool:
    try:
        return "libz3" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _interrupt_once_running(argv: list[str], delay: float, *, bar: bool, timeout: float = 120) -> tuple[int, str, str]:
    """Run ``argv`` and send SIGINT ``delay`` seconds after it is under way: its first
    progress bar on stderr (``bar``: it runs with ``--progress``), else Z3's library mapped
    into the process.  A fixed delay from the start once landed in the module loading on a
    loaded machine, before any summary existed."""
    proc = _popen([*argv, "--progress"] if bar else argv)
    err: list[str] = []
    first = threading.Event()

    def read() -> None:
        chunk = os.read(proc.stderr.fileno(), 1).decode()  # the first byte of the first bar (or the end)
        first.set()
        err.append(chunk + proc.stderr.read())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout
    while not (first.is_set() if bar else _z3_loaded(proc.pid)) and time.monotonic() < deadline:
        assert proc.poll() is None, "the run ended before it could be interrupted"
        time.sleep(0.05)
    time.sleep(delay)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out = proc.stdout.read()
    proc.wait(timeout=timeout)
    reader.join(timeout)
    return proc.returncode, out, "".join(err)


@pytest.mark.parametrize("extra", [[], ["--smt-search", "symbolic", "--depth", "6"]], ids=["configurations", "symbolic"])
def test_ctrl_c_during_smt_is_130_with_a_partial_summary(extra):
    argv = [sys.executable, "-m", "checkers", "--n", "3", "--engine", "smt", *extra]
    code, out, err = _interrupt_once_running(argv, 2.0, bar=not extra)  # inside the encoding or a query
    assert code == 130, (out, err)
    # no "Exception ignored ... Traceback" either: an interrupt landing in a Z3 __del__ is
    # taken by the run's unraisable hook (checkers/interrupts.py)
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert "INTERRUPTED" in out and "HOLDS" not in out and "UNKNOWN" not in out


def test_an_early_ctrl_c_never_says_holds():
    proc = _popen([sys.executable, "-m", "checkers", "--n", "5", "--engine", "explicit", "--results", "/dev/null",
                   "--no-progress"])
    out, err = _interrupt_when(proc, _after(3))
    assert proc.returncode == 130 and "Traceback" not in err
    assert "HOLDS" not in out and "INTERRUPTED" in out


def test_an_interrupt_before_any_configuration_is_checked_is_not_holds(monkeypatch, capsys):
    import checkers.explore.vector_summary as vector_summary

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(vector_summary, "summarise", interrupted)
    assert check_safety(["--n", "3", "--no-progress"]) == 130
    out = capsys.readouterr().out
    assert "HOLDS" not in out and "INTERRUPTED" in out and "0 configurations checked" in out
    assert check_safety(["--n", "3", "--no-progress", "--json"]) == 130
    summary = json.loads(capsys.readouterr().out)
    assert summary["verdict"] == "interrupted" and summary["complete"] is False


def test_ctrl_c_during_prove_pairwise_is_130_not_unknown():
    # hex:10 takes ~25 s of solver time: interrupted inside a Z3 query (Z3 catches the
    # signal itself and used to answer "unknown"; the next obligation then ran on).
    proc = _popen(_command("checkers.cli.prove_pairwise", "--lattice", "hex:10", "--timeout", "600"))
    started = time.monotonic()
    out, err = _interrupt_when(proc, _after(4))
    assert proc.returncode == 130, (out, err)
    assert "Traceback" not in err and "unknown" not in out and "interrupted" in out and "not proved" in out
    assert time.monotonic() - started < 15  # stopped, not run to the end


# The pigeonhole principle for 16 pigeons in 15 holes, as clauses: unsatisfiable, and every
# resolution proof of it (what a CDCL solver's run amounts to) has exponential size, so the
# query runs for hours whatever Z3's heuristics (11 pigeons: 8 s, each more about 4x).  The
# bit-vector factoring query used before was solved in 0.6 s by Z3 5.5.0 on a quiet machine,
# before the signal came.
_HARD_QUERY = """
import itertools, sys, z3
from checkers.cli.common import entry_point, guard_z3_interrupts
guard_z3_interrupts()
def hard_query(argv):
    pigeons, holes = 16, 15
    p = [[z3.Bool(f"p{i}_{j}") for j in range(holes)] for i in range(pigeons)]
    solver = z3.Solver()
    solver.add([z3.Or(*row) for row in p])
    solver.add([z3.Or(z3.Not(p[a][j]), z3.Not(p[b][j]))
                for j in range(holes) for a, b in itertools.combinations(range(pigeons), 2)])
    print("querying", file=sys.stderr, flush=True)
    print(solver.check())
    return 0
sys.exit(entry_point("demo", hard_query)([]))
"""


def test_ctrl_c_inside_a_z3_query_interrupts_it():
    """Z3 used to catch the signal itself and answer "unknown"; now the query stops and the
    command exits 130 (the watcher thread interrupts Z3, the main thread raises).  The
    signal goes to a child process, never to the test's own (issue 27)."""
    pytest.importorskip("z3")
    proc = _popen([sys.executable, "-c", _HARD_QUERY])
    started = time.monotonic()
    assert proc.stderr.readline() == "querying\n"  # in the query (it takes minutes)
    time.sleep(0.5)
    assert proc.poll() is None, "the query ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and time.monotonic() - started < 30, (out, err)
    assert err == "demo: interrupted\n" and out == "", (out, err)


def test_sigterm_is_an_interrupt_too():
    proc = _popen([sys.executable, "-m", "checkers", "--n", "4", "--engine", "simulate", "--workers", "1",
                   "--resolver", "collaborative", "--no-progress"])
    time.sleep(3)
    assert proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err and "HOLDS" not in out


def test_ctrl_c_to_the_whole_group_during_the_oracle_pool_is_one_clean_130(tmp_path):
    """A terminal's Ctrl-C reaches every process of its group: the pool workers (which
    inherit the command's SIGTERM handler) must die quietly, not print tracebacks."""
    results = tmp_path / "o.jsonl"
    # N = 4: its oracle takes minutes, so the run is surely still going 3 s in (N = 3 can finish).
    proc = subprocess.Popen([sys.executable, "-m", "checkers", "--n", "4", "--oracle", "--no-progress",
                             "--results", str(results)], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: (signal.signal(signal.SIGINT, signal.SIG_DFL), os.setpgid(0, 0)))
    try:
        deadline = time.monotonic() + 60
        while (not results.parent.exists() or not any(tmp_path.iterdir())) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(3)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "INTERRUPTED" in out and "HOLDS" not in out
    assert results.exists() and results.read_text().count("\n") > 0  # the partial records are kept


# -- the commands merged since (prove-step, prove-safety, prove-live, export-model) --------
def _main_of(command: str):
    import importlib

    try:
        return importlib.import_module(f"checkers.cli.{command.replace('-', '_')}").main
    except ImportError:
        pytest.skip(f"{command} is not on this branch")


@pytest.mark.parametrize("command", ["prove-step", "prove-safety"])
def test_a_proof_never_writes_its_trace_over_the_rules(command, tmp_path, capsys):
    rules = tmp_path / "weak.toml"
    rules.write_bytes(WEAK.read_bytes())
    main = _main_of(command)
    assert main(["--n", "2", "--lattice", "para:2x2", "--min-len", "1", "--rules", str(rules),
                 "--trace-out", str(rules)]) == 2
    one_line_error(capsys, "--rules")
    assert rules.read_bytes() == WEAK.read_bytes()


@pytest.mark.parametrize("command", ["prove-step", "prove-safety", "prove-live"])
@pytest.mark.parametrize("argv", [["--timeout", "nan"], ["--timeout", "inf"], ["--smt2", "/proc/aam-smt2"]])
def test_proof_options_are_checked_before_the_proof(command, argv, capsys):
    assert _main_of(command)(["--n", "2", "--lattice", "para:2x2", "--min-len", "1", *argv]) == 2
    one_line_error(capsys)


def test_a_proof_trace_output_is_checked_before_the_proof(capsys):
    main = _main_of("prove-step")
    assert main(["--n", "2", "--rules", str(WEAK), "--trace-out", "/nonexistent/x.json"]) == 2
    assert ".tmp" not in one_line_error(capsys, "/nonexistent")


def test_export_model_never_writes_over_its_rules(tmp_path, capsys):
    rules = tmp_path / "weak.toml"
    rules.write_bytes(WEAK.read_bytes())
    main = _main_of("export-model")
    assert main(["--format", "promela", "--n", "2", "--rules", str(rules), "-o", str(rules)]) == 2
    one_line_error(capsys, "--rules")
    assert rules.read_bytes() == WEAK.read_bytes()


# -- left from hardening (issue 21) --------------------------------------------------------------
@pytest.fixture(scope="module")
def strategic_doc() -> dict:
    from tests.test_trace_options import strategic_trace

    return strategic_trace(3)


@pytest.mark.parametrize("key, value, words", [
    ("fuel", "abc", "option 'fuel' must be an integer, not 'abc'"),
    ("fuel", 2.5, "option 'fuel' must be an integer, not 2.5"),
    ("fuel", True, "option 'fuel' must be an integer, not True"),
    ("fuel", 0, "option 'fuel' must be an integer >= 1, not 0"),
    ("time_limit", "abc", "option 'time_limit' must be a number or null, not 'abc'"),
    ("time_limit", -1, "option 'time_limit' must be a finite number > 0 or null, not -1"),
    ("time_limit", float("nan"), "option 'time_limit' must be a finite number > 0 or null, not nan"),
    ("solver", 5, "option 'solver' must be a string, not 5"),
])
def test_a_strategic_trace_with_a_bad_option_is_one_line_and_2(strategic_doc, key, value, words, tmp_path, capsys):
    # {"fuel": "abc"} reached the planner and crashed in a comparison: a traceback and 3.
    doc = json.loads(json.dumps(strategic_doc))
    doc["resolver_options"][key] = value
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    # check-trace replays it; show-trace --explain re-runs the resolver (a plain show-trace
    # only draws the recorded steps, and does not build one)
    for command, argv, name in ((check_trace, [str(path)], "check-trace"), (show_trace, [str(path), "--explain"], "show-trace")):
        assert command(argv) == 2
        assert one_line_error(capsys, words).startswith(f"{name}: error: trace resolver: resolver 'strategic'")


def test_the_untouched_strategic_trace_still_replays(strategic_doc, tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(strategic_doc))
    assert check_trace([str(path)]) == 0  # the recorded fuel emergency is reproduced
    assert "reproduces: 5 states, fuel_emergency at t=3" in capsys.readouterr().out


@pytest.mark.parametrize("manoeuvre, words", [
    ("rechoice = [-120, 60, 60]", "manoeuvre.rechoice repeats a direction (60°)"),
    ("rechoice = [180, -180]", "manoeuvre.rechoice repeats a direction (180° and -180°)"),
    ("fallback = [60, 120, 60, 0]", "manoeuvre.fallback repeats a direction (60°)"),
])
def test_a_rules_file_repeating_a_direction_is_refused(manoeuvre, words, tmp_path, capsys):
    rules = tmp_path / "r.toml"
    rules.write_text(f"[manoeuvre]\n{manoeuvre}\n")
    for command in (check_safety, prove_pairwise):
        assert command(["--rules", str(rules)]) == 2
        assert one_line_error(capsys, words).endswith(": each turn may be listed once")


def test_a_table_repeating_a_direction_is_refused_on_every_path():
    from models.errors import RulesError
    from resolvers.rules import DEFAULT_RULES

    with pytest.raises(RulesError, match=r"manoeuvre.rechoice repeats a direction \(120°\)"):
        DEFAULT_RULES.with_(rechoice=(2, 1, 2))
    with pytest.raises(RulesError, match=r"manoeuvre.fallback repeats a direction \(-180° and 180°\)"):
        DEFAULT_RULES.with_(fallback=(-3, 3, 0))
    assert DEFAULT_RULES.with_(rechoice=(3, -2, 1)).rechoice == (3, -2, 1)  # distinct turns still pass


@pytest.mark.parametrize("command, words", [
    ("prove_pairwise", "--lattice hex:0 has 1 vertex: two aircraft need two distinct vertices"),
    ("prove_step", "--n 3 is larger than lattice hex:0 (1 vertices)"),
    ("prove_safety", "N=3 is larger than lattice hex:0 allows"),
    ("prove_live", "N=2 is larger than lattice hex:0 allows"),
])
def test_a_single_vertex_lattice_is_an_input_error_for_every_proof(command, words, capsys):
    # prove-pairwise --lattice hex:0 said "proved": true of the no states there are.
    import importlib

    main = importlib.import_module(f"checkers.cli.{command}").main
    assert main(["--lattice", "hex:0"]) == 2
    one_line_error(capsys, words)
    if command == "prove_pairwise":  # the smallest lattice with a pair is still proved
        assert main(["--lattice", "hex:1"]) == 0
        assert capsys.readouterr().out.splitlines()[-1].startswith("proved")


# -- issue 33: the newer surfaces (probability, robustness, margins, BlueSky export, the API) ----
# Each table below is one hostile case a line; every test counts the cases it ran, so that a
# table emptied by mistake fails rather than passes.
BIG = str(10**30)
NINES = "9" * 5000  # more digits than Python's int() reads (4,300)
P = ["--n", "2", "--lattice", "para:2x2", "--min-len", "1"]  # a cheap check-probability / export-model base


def _sandbox(tmp_path: Path) -> dict[str, Path]:
    """The input files a hostile command line names: a trace, rules (TOML, JSON), a lattice."""
    files = {"trace": tmp_path / "t.json", "rules": tmp_path / "r.toml", "jrules": tmp_path / "r.json",
             "lattice": tmp_path / "l.json", "html": tmp_path / "t.html"}
    files["trace"].write_bytes(LOS.read_bytes())
    files["html"].write_bytes(LOS.read_bytes())  # a trace named like show-trace's --html output
    files["rules"].write_bytes(WEAK.read_bytes())
    files["jrules"].write_text('{"name": "j"}')
    files["lattice"].write_text("[[0, 0], [1, 0], [0, 1], [1, 1]]")
    return files


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _refused(command: str, argv: list[str], tmp_path: Path, capsys, words: str = "") -> str:
    """``command argv`` in-process: exit 2, one line on stderr, no file under ``tmp_path`` changed."""
    before = _tree(tmp_path)
    status = _main_of(command)(argv)
    assert status == 2, (command, argv, status)
    line = one_line_error(capsys, words)
    assert status == 2, (command, argv, line)
    assert _tree(tmp_path) == before, f"{command} {argv} changed a file"
    return line


#: An output that is one of the command's inputs: (command, argv with {file} names, words).
OUTPUT_IS_INPUT = [
    ("export-scenario", ["{trace}", "-o", "{trace}"], "TRACE"),
    ("export-scenario", ["--n", "3", "--index", "0", "--rules", "{rules}", "-o", "{rules}"], "--rules"),
    ("export-scenario", ["--n", "2", "--index", "0", "--lattice", "{lattice}", "--min-len", "1", "-o", "{lattice}"],
     "--lattice"),
    ("export-scenario", ["--n", "3", "--index", "0", "--rules", "{jrules}", "-o", "{jrules}"], "--rules"),
    ("show-trace", ["{html}", "--html", "{html}"], "the trace"),
    ("show-trace", ["{trace}", "--html", "{html}", "--lattice", "{html}"], "--lattice"),
    ("check-probability", [*P, "--p-delay", "0.1", "--rules", "{rules}", "--results", "{rules}"], "--rules"),
    ("check-probability", ["--n", "2", "--min-len", "1", "--p-delay", "0.1", "--lattice", "{lattice}",
                           "--results", "{lattice}"], "--lattice"),
    ("export-model", ["--format", "prism", *P, "--index", "0", "--p-delay", "0.1", "--rules", "{rules}", "-o",
                      "{rules}"], "--rules"),
    ("export-model", ["--format", "promela", "--n", "2", "--min-len", "1", "--lattice", "{lattice}", "-o",
                      "{lattice}"], "--lattice"),
    ("check-safety", ["--n", "2", "--delays", "1", "--rules", "{rules}", "--results", "{rules}"], "--rules"),
    ("check-safety", ["--n", "2", "--lattice", "{lattice}", "--min-len", "1", "--store", "{lattice}"], "--store"),
    ("check-safety", ["--n", "2", "--margins", "--lattice", "{lattice}", "--min-len", "1", "--results", "{lattice}"],
     "--lattice"),
    ("prove-step", ["--n", "2", "--rules", "{rules}", "--trace-out", "{rules}"], "--rules"),
    ("prove-safety", ["--n", "2", "--lattice", "{lattice}", "--min-len", "1", "--trace-out", "{lattice}"], "--lattice"),
    ("compare-resolvers", ["--n", "2", "--min-len", "1", "--lattice", "{lattice}", "--store", "{lattice}", "-o", "{dir}"], "--store"),
]


def test_no_command_writes_over_one_of_its_inputs(tmp_path, capsys):
    files = _sandbox(tmp_path)
    names = {k: str(v) for k, v in files.items()} | {"dir": str(tmp_path / "report")}
    checked = 0
    for command, argv, words in OUTPUT_IS_INPUT:
        _refused(command, [a.format(**names) for a in argv], tmp_path, capsys, words)
        checked += 1
    assert checked == len(OUTPUT_IS_INPUT) == 16


#: Huge numbers: integers beyond every bound, probabilities with too many digits or too
#: large an exponent.  (command, argv, words in the one line).
HUGE_OPTIONS = [
    ("check-probability", [*P, "--p-delay", "1e-4400"], "exponent"),
    ("check-probability", [*P, "--p-delay", "1e-99999999"], "exponent"),
    ("check-probability", [*P, "--p-delay", "0,1e-5000"], "exponent"),
    ("check-probability", [*P, "--p-delay", "0." + "0" * 1000 + "1"], "digits"),
    ("check-probability", [*P, "--p-delay", "1/" + "7" * 1001], "digits"),
    ("check-probability", [*P, "--p-delay", "0.1", "--max-p", "1e-5000"], "exponent"),
    ("check-probability", [*P, "--p-delay", "0.1", "--fuel", BIG], "--fuel"),
    ("check-probability", [*P, "--p-delay", "0.1", "--fuel", "32768"], "32,767"),
    ("check-probability", [*P, "--p-delay", "0.1", "--fuel", NINES], "--fuel"),
    ("check-probability", [*P, "--p-delay", "0.1", "--engine", "simulate", "--runs", str(10**20)], "--runs"),
    ("check-probability", [*P, "--p-delay", "0.1", "--engine", "storm", "--fuel", BIG], "--fuel"),
    ("check-probability", [*P, "--p-delay", "0.1", "--sample", BIG], "sample"),
    ("check-probability", [*P, "--p-delay", "0.1", "--workers", BIG], "--workers"),
    ("export-model", ["--format", "prism", *P, "--index", "0", "--p-delay", "1e-5000"], "exponent"),
    ("export-model", ["--format", "prism", *P, "--index", "0", "--p-delay", "0.1", "--fuel", BIG], "--fuel"),
    ("export-model", ["--format", "promela", *P, "--fuel", BIG], "--fuel"),
    ("export-model", ["--format", "promela", *P, "--index", BIG], "index"),
    ("check-safety", ["--n", "2", "--fuel", BIG], "--fuel"),
    ("check-safety", ["--n", "2", "--fuel", BIG, "--noncompliant", "any"], "--fuel"),
    ("check-safety", ["--n", "2", "--fuel", "32768", "--delays", "1"], "32,767"),
    ("check-safety", ["--n", "2", "--delays", BIG], "--delays"),
    ("check-safety", ["--n", "2", "--delays", "41"], "N·F"),
    ("check-safety", ["--n", "2-3", "--delays", "41"], "N·F"),
    ("check-safety", ["--n", "2", "--delays", NINES], "--delays"),
    ("check-safety", ["--n", "2", "--noncompliant", BIG], "--noncompliant"),
    ("check-safety", ["--n", "2", "--noncompliant", NINES], "--noncompliant"),
    ("check-safety", ["--n", "2", "--sample", BIG], "sample"),
    ("check-safety", ["--n", "2", "--margins", "--fuel", BIG], "--fuel"),
    ("check-safety", ["--n", "2", "--min-distance", "1e-5000"], "--min-distance"),
    ("check-safety", ["--n", "2", "--min-distance", NINES], "--min-distance"),
    ("export-scenario", ["--n", "2", "--index", BIG], "--index"),
    ("export-scenario", ["--n", "2", "--index", "0", "--fuel", BIG], "--fuel"),
    ("export-scenario", ["--n", NINES, "--index", "0"], "--n"),
    ("export-scenario", ["--n", "2", "--index", "0", "--spacing", "1e999"], "spacing"),
    ("prove-step", ["--n", "2", "--fuel", BIG], "fuel"),
    ("prove-safety", ["--n", "2", "--fuel", BIG], "fuel"),
    ("show-trace", ["--html", "{tmp}/x.html", "--results", "{tmp}/r.jsonl", "--fuel", BIG], "--fuel"),
]


def test_huge_numbers_are_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "r.jsonl").write_text("")
    checked = 0
    for command, argv, words in HUGE_OPTIONS:
        started = time.perf_counter()
        _refused(command, [a.replace("{tmp}", str(tmp_path)) for a in argv], tmp_path, capsys, words)
        assert time.perf_counter() - started < 5, (command, argv)  # refused up front, not after building 10**10**8
        checked += 1
    assert checked == len(HUGE_OPTIONS) == 37


def _trace_with(tmp_path: Path, name: str, edit, *, text: bool = False) -> Path:
    doc = json.loads(LOS.read_text())
    if text:
        body = edit(json.dumps(doc))
    else:
        edit(doc)
        body = json.dumps(doc)
    path = tmp_path / name
    path.write_text(body)
    return path


#: Traces that must be refused by every command that reads one: (file name, edit, words).
HOSTILE_TRACES = [
    ("schedule-huge.json", lambda d: d.__setitem__("disturbance", {"kind": "delay", "schedule": [[10**30, 0]]}),
     "t must be in"),
    ("schedule-5001.json", lambda s: s.replace('"steps"', '"disturbance": {"kind": "delay", "schedule": [[' + "9" * 5001
                                               + ', 0]]}, "steps"'), "too long"),
    ("index-5001.json", lambda s: s.replace('"index": 7961', '"index": ' + "7" * 5001), "too long"),
    ("fuel-huge.json", lambda d: d.__setitem__("fuel", 10**30), "fuel"),
    ("aircraft-huge.json", lambda d: d.__setitem__("disturbance", {"kind": "noncompliant", "aircraft": 10**30}),
     "aircraft"),
    ("unknown-key.json", lambda d: d.__setitem__("disturbance", {"kind": "delay", "schedule": [], "p": 0.5}),
     "knows only"),
    ("unknown-key-nc.json", lambda d: d.__setitem__("disturbance", {"kind": "noncompliant", "aircraft": 0,
                                                                     "schedule": []}), "knows only"),
    ("both.json", lambda d: d.update(disturbance={"kind": "delay", "schedule": []}, separation={"min_distance": 0.5}),
     "not both"),
    ("duplicate.json", lambda s: s.replace('"fuel": 20', '"fuel": 20, "fuel": 3'), "twice"),
]


def test_hostile_traces_are_one_line_for_every_reader(tmp_path, capsys):
    checked = 0
    for name, edit, words in HOSTILE_TRACES:
        path = _trace_with(tmp_path, name, edit, text="5001" in name or name == "duplicate.json")
        for command, argv in (("check-trace", [str(path)]), ("show-trace", [str(path)]),
                              ("export-scenario", [str(path)]),
                              ("export-scenario", [str(path), "-o", str(tmp_path / "x.scn")]),
                              ("replay-bluesky", [str(path)])):
            _refused(command, argv, tmp_path, capsys, words)
            checked += 1
    assert checked == 5 * len(HOSTILE_TRACES) == 45


@pytest.mark.parametrize("command, argv", [("check-safety", ["--n", "2", "--rules", "{file}"]),
                                           ("check-probability", [*P, "--p-delay", "0.1", "--rules", "{file}"]),
                                           ("export-scenario", ["--n", "2", "--index", "0", "--rules", "{file}"])])
def test_a_json_rules_file_with_a_key_twice_is_refused_as_toml_refuses_it(command, argv, tmp_path, capsys):
    checked = 0
    for body in ('{"lookahead": 2, "lookahead": 1}', '{"name": "x", "angles": {"60": "give_way", "60": "stand_on"}}',
                 '{"name": ' + "1" * 5001 + "}"):
        path = tmp_path / "dup.json"
        path.write_text(body)
        _refused(command, [a.replace("{file}", str(path)) for a in argv], tmp_path, capsys, "dup.json")
        checked += 1
    toml = tmp_path / "dup.toml"
    toml.write_text("lookahead = 2\nlookahead = 1\n")
    _refused(command, [a.replace("{file}", str(toml)) for a in argv], tmp_path, capsys, "dup.toml")
    assert checked + 1 == 4


def test_a_lattice_file_with_a_key_twice_or_a_huge_number_is_refused(tmp_path, capsys):
    checked = 0
    for body in ('{"vertices": [[0, 0], [1, 0]], "vertices": [[0, 0]]}', "[[" + "3" * 5001 + ", 0]]"):
        (tmp_path / "l.json").write_text(body)
        _refused("check-safety", ["--n", "2", "--lattice", str(tmp_path / "l.json")], tmp_path, capsys, "l.json")
        checked += 1
    assert checked == 2


@pytest.mark.parametrize("command, argv", [
    ("check-safety", ["--n", "2", "--results", "/dev/full", "--no-progress"]),
    ("check-safety", ["--n", "2", "--delays", "1", "--results", "/dev/full", "--no-progress"]),
    ("check-probability", [*P, "--p-delay", "0.1", "--results", "/dev/full"]),
    ("export-model", ["--format", "promela", *P, "-o", "/dev/full"]),
    ("export-model", ["--format", "prism", *P, "--index", "0", "--p-delay", "0.1", "-o", "/dev/full"]),
    ("export-scenario", [str(LOS), "-o", "/dev/full"]),
])
@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_a_full_disk_names_the_file(command, argv, capsys):
    assert _main_of(command)(argv) == 2
    one_line_error(capsys, "/dev/full: No space left on device")


def _api_cases(tmp_path: Path) -> dict[str, object]:
    from checkers import api

    doc = json.loads(LOS.read_text())
    huge = _trace_with(tmp_path, "h.json", lambda s: s.replace('"index": 7961', '"index": ' + "7" * 5001), text=True)
    both = _trace_with(tmp_path, "b.json", lambda d: d.update(disturbance={"kind": "delay", "schedule": []},
                                                              separation={"min_distance": 0.5}))
    return {
        "check_trace(t, bogus=1)": lambda: api.check_trace(doc, bogus=1),
        "check_trace()": lambda: api.check_trace(),
        "check_trace(5)": lambda: api.check_trace(5),
        "check_trace(5001 digits)": lambda: api.check_trace(str(huge)),
        "check_trace(dict, 5001 digits)": lambda: api.check_trace({**doc, "index": 10**5001}),
        "check_trace(separation and disturbance)": lambda: api.check_trace(str(both)),
        "prove_safety(bogus=1)": lambda: api.prove_safety(n=2, bogus=1),
        "prove_step(bogus=1)": lambda: api.prove_step(n=2, bogus=1),
        "prove_step(timeout='5')": lambda: api.prove_step(n=2, timeout="5"),
        "prove_step(classify='no')": lambda: api.prove_step(n=2, classify="no"),
        "prove_safety(fuel=10**30)": lambda: api.prove_safety(n=2, fuel=10**30),
        "prove_safety(progress='yes')": lambda: api.prove_safety(n=2, progress="yes"),
        "check_safety(store=5)": lambda: api.check_safety(n=2, delays=1, store=5),
        "check_safety(results=5.0)": lambda: api.check_safety(n=2, results=5.0),
        "check_safety(results='/dev/full')": lambda: api.check_safety(n=2, results="/dev/full"),
        "check_safety(delays=10**30)": lambda: api.check_safety(n=2, delays=10**30),
        "check_safety(delays=41)": lambda: api.check_safety(n=2, delays=41),
        "check_safety(fuel=10**30)": lambda: api.check_safety(n=2, fuel=10**30),
        "check_safety(fuel=32768)": lambda: api.check_safety(n=2, fuel=32768),
        "check_safety(delays='1')": lambda: api.check_safety(n=2, delays="1"),
        "check_safety(delays=True)": lambda: api.check_safety(n=2, delays=True),
        "check_safety(min_distance='0.5')": lambda: api.check_safety(n=2, min_distance="0.5"),
        "check_safety(margins='yes')": lambda: api.check_safety(n=2, margins="yes"),
        "check_safety(oracle=1)": lambda: api.check_safety(n=2, oracle=1),
        "check_safety(n='3')": lambda: api.check_safety(n="3"),
        "check_safety(noncompliant='1')": lambda: api.check_safety(n=2, noncompliant="1"),
        "check_safety(noncompliant=10**30)": lambda: api.check_safety(n=2, noncompliant=10**30),
        "check_safety(sample=10**30)": lambda: api.check_safety(n=2, sample=10**30),
        "check_safety(bogus=1)": lambda: api.check_safety(n=2, bogus=1),
    }


def test_the_api_raises_only_its_own_errors(tmp_path):
    from models.errors import AAMError

    cases = _api_cases(tmp_path)
    before = _tree(tmp_path)
    raised = {}
    for name, call in cases.items():
        try:
            call()
        except AAMError as exc:
            raised[name] = type(exc).__name__
            assert "\n" not in str(exc), name
        # anything else (TypeError, ValueError, OSError, OverflowError) fails the test here
        else:
            pytest.fail(f"{name} raised nothing")
    assert _tree(tmp_path) == before
    assert len(raised) == len(cases) == 29, raised


# -- issue 33: interrupts in compiled loops, and the interrupted robustness summary ---------------
def _warm(command: str, argv: list[str], capsys) -> None:
    """Compile (numba caches into __pycache__) in this process, so that the child's run starts
    at once and the signal lands in the loop, not in the compiler."""
    assert _main_of(command)(argv) in (0, 1)
    capsys.readouterr()


def test_ctrl_c_reaches_the_compiled_probability_loop(capsys):
    """One configuration at the largest fuel and 60 probabilities runs about 4 minutes of native
    code in one call; Ctrl-C 2 s after the progress bar appears must end it at once (it was
    ignored for minutes).  The bar starts once the kernel is loaded (ExactEngine.prepare;
    test_probability.py pins the order), so the signal lands in the loop: its tables take
    milliseconds.  (Before, the bar came first and the test waited 8 s for the load.)"""
    _warm("check-probability", [*P, "--p-delay", "0.1", "--fuel", "3", "--sample", "1", "--no-progress"], capsys)
    ps = ",".join(f"{i}/100" for i in range(1, 61))
    argv = _command("checkers.cli.check_probability", "--n", "4", "--p-delay", ps, "--sample", "1", "--seed", "3",
                    "--fuel", "32767")
    started = time.monotonic()
    code, out, err = _interrupt_once_running(argv, 2.0, bar=True, timeout=60)
    assert code == 130, (out, err)
    assert time.monotonic() - started < 40  # uninterrupted: minutes
    assert "interrupted after 0 of 1 configurations" in err and "Traceback" not in err
    assert "INTERRUPTED" in out and "no verdict" in out


@pytest.mark.slow
def test_sigterm_reaches_the_compiled_probability_loop_on_threads(capsys):
    _warm("check-probability", [*P, "--p-delay", "0.1", "--fuel", "3", "--sample", "1", "--no-progress"], capsys)
    ps = ",".join(f"{i}/100" for i in range(1, 61))
    proc = _popen(_command("checkers.cli.check_probability", "--n", "4", "--p-delay", ps, "--sample", "2", "--seed",
                           "3", "--fuel", "32767", "--workers", "2", "--no-progress"))
    time.sleep(8)
    assert proc.poll() is None
    sent = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and time.monotonic() - sent < 10, (out, err)


def test_the_interrupted_robustness_line_says_what_each_pass_covered():
    from checkers.cli.safety_text import robust_interrupted

    summary = {"configurations": 262_144, "outcomes": {"loss_of_separation": 1_904, "fuel_emergency": 0},
               "disturbance": {"kind": "delay", "budget": 1},
               "robustness": {"configurations": 32_768, "robust": 59, "loss_of_separation": 32_709,
                              "fuel_emergency": 0}}
    line = robust_interrupted(summary, 765_408)
    assert line == ("INTERRUPTED: robustness to 1 delay checked for 32,768 of 765,408 configurations (32,709 not "
                    "robust); the undisturbed pass covered 262,144 (1,904 with a loss of separation or a fuel "
                    "emergency); no verdict")
    assert "no violation" not in line


@pytest.mark.slow
def test_an_interrupted_robustness_run_agrees_with_itself(capsys):
    import re

    _warm("check-safety", ["--n", "2", "--delays", "1", "--engine", "kernel", "--no-progress"], capsys)
    code, out, err = _interrupt_once_running(_command("checkers.cli.check_safety", "--n", "5", "--delays", "1"),
                                             2.5, bar=True)
    assert code == 130, (out, err)
    last = out.strip().splitlines()[-1]
    m = re.match(r"INTERRUPTED: robustness to 1 delay checked for ([\d,]+) of 765,408 configurations "
                 r"\(([\d,]+) not robust\); the undisturbed pass covered ([\d,]+) \(([\d,]+) with", last)
    assert m, last
    searched, bad, undisturbed, failed = (int(g.replace(",", "")) for g in m.groups())
    assert f"interrupted after {searched:,} of 765,408 configurations" in err
    table = dict(re.findall(r"^    (robust|loss of separation|fuel emergency) +([\d,]+)", out, re.M))
    assert int(table["robust"].replace(",", "")) == searched - bad
    configurations = re.search(r"^  configurations +([\d,]+)", out, re.M)
    assert configurations and int(configurations.group(1).replace(",", "")) == undisturbed, out
    assert bad <= searched <= undisturbed


def test_the_hardening_page_lists_the_bounds_of_checkers_limits():
    from checkers.limits import bounds_table

    text = (ROOT / "docs" / "hardening.md").read_text()
    block = text.split("<!-- bounds: checkers.limits.bounds_table() -->")[1].split("<!-- /bounds -->")[0]
    rows = [line for line in block.strip().splitlines()[2:]]
    expected = [f"| `{name}` | {bound} | {why} |" for name, bound, why in bounds_table()]
    assert rows == expected and len(rows) == 6
