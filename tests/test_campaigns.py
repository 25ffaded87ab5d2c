"""The campaign layer: executors agree, the SQLite store resumes without recomputing."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from resolvers.registry import make_resolver

from checkers.campaigns.executors import InlineExecutor, LocalExecutor, make_executor, run_campaign
from checkers.campaigns.jobs import Job
from checkers.campaigns.store import ResultStore
from checkers.cli.check_safety import main as check_safety
from checkers.results import Tally

HEX2 = parse_lattice("hex:2")


def job(n: int = 3, fuel: int = 20, resolver: str = "implicit") -> Job:
    return Job.of(lattice=HEX2, n=n, min_len=4, fuel=fuel, resolver_name=resolver, resolver=make_resolver(resolver))


def key(results) -> list[tuple]:
    """Everything but wall time."""
    return [(r.index, r.outcome, r.subkind, r.flown, r.los) for r in results]


def test_inline_campaign_matches_reference_counts_n3():
    tally = Tally(HEX2)
    results = list(run_campaign(job(3), range(13840), chunk_size=997))  # odd size: chunks do not align
    for r in results:
        tally.add(r)
    assert [r.index for r in results] == list(range(13840))
    assert tally.outcomes["safe"] == 13840
    # regression pin: the N = 3 inefficiency as this program measured it (docs/report), not derived independently
    assert tally.inefficiency == pytest.approx(1.0777, abs=1e-4)


def test_process_pool_gives_the_same_results_in_the_same_order():
    space = ConfigurationSpace(HEX2, 4)
    indices = space.sample_indices(1500, 3)
    inline = list(run_campaign(job(4), indices, chunk_size=100))
    pool = LocalExecutor(workers=2)
    try:
        pooled = list(run_campaign(job(4), indices, executor=pool, chunk_size=37))
    finally:
        pool.close()
    assert key(pooled) == key(inline)
    assert [r.configuration for r in pooled] == [space.unrank(i) for i in indices]


def test_store_resume_computes_only_what_is_missing(tmp_path):
    # 6,000 of the 13,840 N = 3 configurations: the resume logic is the same for all of them,
    # and each pass over the whole space took the simulator about 1.5 s of CPU.
    total = 6000
    j = job(3)
    ref = key(run_campaign(j, range(total)))
    with ResultStore(tmp_path / "s.sqlite") as store:
        # A first session that stops after 3 chunks (as a killed run would).
        it = run_campaign(j, range(total), store=store, chunk_size=1000)
        for _ in range(2500):
            next(it)
        it.close()
        partial = len(store.rows(j))
        assert partial == 3000  # the third chunk was committed when it arrived, before being consumed
        resumed = list(run_campaign(j, range(total), store=store, chunk_size=640))
        assert key(resumed) == ref
        sessions = store.sessions(j)
        assert [s["computed"] for s in sessions] == [3000, total - 3000]
        assert sessions[1]["already"] == 3000
        # A third run reads everything back and computes nothing.
        again = list(run_campaign(j, range(total), store=store))
        assert key(again) == ref and store.sessions(j)[2]["computed"] == 0


def test_store_separates_campaigns(tmp_path):
    with ResultStore(tmp_path / "s.sqlite") as store:
        a = list(run_campaign(job(3, fuel=20), range(200), store=store))
        b = list(run_campaign(job(3, fuel=4), range(200), store=store))
        assert len(store.rows(job(3, fuel=20))) == len(store.rows(job(3, fuel=4))) == 200
        # hex:2 plans are exactly 4 long, so with fuel 4 any deviation is a fuel emergency
        assert {r.outcome for r in a} == {"safe"}
        assert "fuel_emergency" in {r.outcome for r in b}


def _wait_rows(path, at_least: int, proc, timeout: float = 60) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the run finished before it could be killed"
        try:
            with sqlite3.connect(path, timeout=1) as db:
                (count,) = db.execute("SELECT COUNT(*) FROM results").fetchone()
        except sqlite3.OperationalError:
            count = 0
        if count >= at_least:
            return count
        time.sleep(0.02)
    raise AssertionError("no progress in the store")


def test_killed_check_safety_resumes_to_the_uninterrupted_store(tmp_path):
    killed, clean = tmp_path / "killed.sqlite", tmp_path / "clean.sqlite"
    # The collaborative round on the simulator: slow enough (seconds) to be killed half way.
    args = ["--n", "4", "--sample", "12000", "--seed", "5", "--resolver", "collaborative", "--engine", "simulate",
            "--workers", "1", "--no-progress", "--json"]
    proc = subprocess.Popen([sys.executable, "-m", "checkers", *args, "--store", str(killed)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_rows(killed, 1500, proc)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    j = job(4, resolver="collaborative")
    with ResultStore(killed) as store:
        before = store.rows(j)
    assert 1500 <= len(before) < 12000
    assert check_safety([*args, "--store", str(killed)]) == 0  # collaborative keeps separation at N=4
    assert check_safety([*args, "--store", str(clean)]) == 0
    with ResultStore(killed) as a, ResultStore(clean) as b:
        assert a.rows(j) == b.rows(j)
        assert len(a.rows(j)) == 12000
        assert set(before) <= set(a.rows(j))
        first, second = a.sessions(j)
        assert first["computed"] == len(before) and not first["finished"]
        assert second["already"] == len(before) and second["computed"] == 12000 - len(before)


def test_check_safety_results_are_identical_with_workers(tmp_path):
    one, two = tmp_path / "one.jsonl", tmp_path / "two.jsonl"
    common = ["--n", "3", "--sample", "4000", "--seed", "2", "--no-progress", "--json"]
    assert check_safety([*common, "--workers", "1", "--results", str(one)]) == 0
    assert check_safety([*common, "--workers", "2", "--results", str(two)]) == 0
    assert one.read_bytes() == two.read_bytes()


def test_dask_local_cluster_on_loopback_equals_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    local, remote = tmp_path / "local.jsonl", tmp_path / "dask.jsonl"
    common = ["--n", "4", "--sample", "3000", "--seed", "9", "--no-progress", "--json"]
    assert check_safety([*common, "--workers", "1", "--results", str(local)]) == 1
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        assert check_safety([*common, "--scheduler", cluster.scheduler_address, "--results", str(remote)]) == 1
    assert remote.read_bytes() == local.read_bytes()
    assert sum(1 for _ in local.open()) == 3000


NO_TOOLKIT = '''\
"""Dask worker preload: this worker cannot import the toolkit (a machine without it)."""
import sys


class _NoToolkit:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("checkers", "models", "resolvers", "proofs"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, _NoToolkit())
'''


def test_a_cluster_whose_workers_cannot_import_the_toolkit_is_a_one_line_error(tmp_path, capsys):
    # issue 32: Dask's traceback and exit 3 (or, when the scattered job could not be
    # unpickled, a run that waited for ever); now refused at connection, exit 2, one line.
    distributed = pytest.importorskip("distributed")
    preload = tmp_path / "no_toolkit.py"
    preload.write_text(NO_TOOLKIT)
    out = tmp_path / "r.jsonl"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None, preload=[str(preload)]) as cluster:
        address = cluster.scheduler_address
        runs = [["--n", "3", "--no-progress"],  # the kernel's stored summaries
                ["--n", "3", "--sample", "3000", "--engine", "explicit", "--no-progress", "--results", str(out)]]
        for argv in runs:
            assert check_safety([*argv, "--scheduler", address]) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and "Traceback" not in err, err
            assert f"--scheduler {address}: a worker of the cluster cannot import the toolkit (No module named" in err
        assert not out.exists()


def test_workers_and_scheduler_are_exclusive(capsys):
    assert check_safety(["--n", "2", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exclusive" in err[0]


def test_a_file_that_is_not_a_store_is_a_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.sqlite"
    bad.write_text("not a database at all, just some text that is long enough" * 20)
    assert check_safety(["--n", "2", "--store", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--store" in err[0]


def test_small_runs_stay_in_process():
    assert isinstance(make_executor(workers=4, total=100), InlineExecutor)
    assert isinstance(make_executor(workers=1, total=10**6), InlineExecutor)
