"""The results store at kernel speed: chunk tallies, resume after SIGKILL, old and foreign files.

A kernel summary with ``--store`` keeps per chunk its tally and one row per violation
(schema 3); these tests pin that a resumed run skips finished chunks and reports the summary
of an uninterrupted one, that a tally-only campaign refuses ``--results``, that a version-1
store is migrated in place in one transaction, and that files that are not our stores are
refused in one line and left byte for byte.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("numba")

from checkers.campaigns.executors import chunk_digest, tally_chunk_size  # noqa: E402
from checkers.campaigns.store import SCHEMA_VERSION, ResultStore  # noqa: E402
from checkers.cli.check_safety import main as check_safety  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: Keys of a --json summary that differ from run to run (wall time, memory) or name the store's
#: own bookkeeping (chunks resumed / computed): everything else must be equal.
VOLATILE = {"elapsed_seconds", "compute_seconds_mean", "kernel", "store"}
ENV = dict(os.environ)  # conftest has put this checkout first on PYTHONPATH


def _run(capsys, *argv) -> tuple[int, dict | None, str]:
    code = check_safety(["--json", "--no-progress", *argv])
    out = capsys.readouterr()
    return code, json.loads(out.out) if out.out.strip() else None, out.err


def _core(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in VOLATILE}


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _one_line(err: str, words: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert words in lines[0], lines[0]
    return lines[0]


def _finished_chunks(path: Path) -> int:
    """Chunks committed so far, read through a read-only connection (never writes the file)."""
    try:
        db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=1)
        try:
            return db.execute("SELECT COUNT(*) FROM chunks").fetchone()[0]
        finally:
            db.close()
    except sqlite3.OperationalError:  # not created yet, or the table not yet there
        return 0


def _job(n: int):
    """The campaign of ``check-safety --n n --engine kernel`` on hex:2 (the store's key of its chunks)."""
    from models.lattice import hex_lattice
    from resolvers.implicit import ImplicitResolver

    from checkers.campaigns.jobs import Job

    return Job.of(lattice=hex_lattice(2), n=n, min_len=4, fuel=20, resolver_name="implicit",
                  resolver=ImplicitResolver(), engine="kernel")


def _kill_after_a_chunk(args: list[str], store: Path) -> int:
    """Run check-safety ``args`` with ``--store store`` in a process group, SIGKILL the whole group
    once a chunk is committed; the chunks committed by then."""
    proc = subprocess.Popen([sys.executable, "-m", "checkers", *args, "--no-progress", "--store", str(store)],
                            cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 180
        while _finished_chunks(store) < 1:
            assert proc.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline, "no chunk committed"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)  # the whole group: no handler, no cleanup
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    return _finished_chunks(store)


# -- resume --------------------------------------------------------------------------------
def test_sigkilled_process_group_resumes_to_the_uninterrupted_summary(tmp_path, capsys):
    killed, clean = tmp_path / "killed.sqlite", tmp_path / "clean.sqlite"
    args = ["--n", "5", "--sample", "200000", "--seed", "1", "--engine", "kernel", "--workers", "1"]
    done = _kill_after_a_chunk(args, killed)
    planned = 200_000 // tally_chunk_size(200_000)
    assert planned == 20
    assert 1 <= done < planned  # killed half way, with whole chunks behind

    code, resumed, _ = _run(capsys, *args, "--store", str(killed))
    assert resumed["store"]["chunks_resumed"] >= done > 0  # none of them recomputed
    assert resumed["store"]["chunks_resumed"] + resumed["store"]["chunks_computed"] == planned
    code2, whole, _ = _run(capsys, *args, "--store", str(clean))  # the same run, never interrupted
    assert whole["store"]["chunks_resumed"] == 0
    assert code == code2 == 1
    assert _core(resumed) == _core(whole)
    violations = resumed["outcomes"]["loss_of_separation"] + resumed["outcomes"]["fuel_emergency"]
    assert violations > 0 and resumed["configurations"] == 200_000
    # every violation is kept, in both stores, the same
    job = _job(5)
    with ResultStore(killed) as a, ResultStore(clean) as b:
        kept = [s.violations(job) for s in (a, b)]
    assert kept[0] == kept[1] and sum(len(v) for v in kept[0].values()) == violations
    assert kept[0]["loss_of_separation"] == sorted(kept[0]["loss_of_separation"])


def test_resume_skips_every_chunk_and_on_other_cores(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    args = ["--n", "4", "--sample", "30000", "--seed", "3", "--engine", "kernel", "--store", str(store)]
    code, first, _ = _run(capsys, *args, "--workers", "2")
    code2, again, _ = _run(capsys, *args, "--workers", "1")  # chunking does not depend on the cores
    assert first["store"] == {"chunks": 3, "chunks_resumed": 0, "chunks_computed": 3,
                              "violations_stored": first["outcomes"]["loss_of_separation"]}
    assert again["store"]["chunks_resumed"] == 3 and again["store"]["chunks_computed"] == 0
    assert code == code2 and _core(first) == _core(again)
    assert tally_chunk_size(30_000) == 10_000 and tally_chunk_size(3_344_895_249) == 1_000_000
    assert chunk_digest(range(5, 9)) == "range:5:9" and chunk_digest([5, 6, 9]) != chunk_digest([5, 6, 10])


def test_margins_and_the_min_distance_rule_survive_the_store(tmp_path, capsys):
    args = ["--n", "4", "--sample", "12000", "--seed", "2", "--engine", "kernel", "--margins", "--min-distance", "0.6"]
    plain = _run(capsys, *args)[1]
    stored = _run(capsys, *args, "--store", str(tmp_path / "s.sqlite"))[1]
    resumed = _run(capsys, *args, "--store", str(tmp_path / "s.sqlite"))[1]
    assert resumed["store"]["chunks_resumed"] == 2 and resumed["store"]["chunks_computed"] == 0
    assert _core(plain) == _core(stored) == _core(resumed)
    assert plain["min_distance"] is not None and plain["min_distance_count"] > 0  # the summary was measured


def test_a_tally_store_refuses_a_resume_with_results(tmp_path, capsys):
    store, records = tmp_path / "s.sqlite", tmp_path / "r.jsonl"
    args = ["--n", "4", "--sample", "2000", "--seed", "1", "--engine", "kernel", "--store", str(store)]
    assert _run(capsys, *args)[0] == 1
    code, _, err = _run(capsys, *args, "--results", str(records))
    assert code == 2
    _one_line(err, "without per-configuration records")
    assert not records.exists()  # the refused run wrote nothing
    # without --results it resumes as before
    code, again, _ = _run(capsys, *args)
    assert code == 1 and again["store"]["chunks_resumed"] == 1


def test_two_campaigns_in_one_store(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    common = ["--n", "4", "--sample", "3000", "--seed", "2", "--engine", "kernel", "--store", str(store)]
    a = _run(capsys, *common)[1]
    b = _run(capsys, *common, "--fuel", "6")[1]
    assert a["outcomes"] != b["outcomes"] and b["outcomes"]["fuel_emergency"] > 0
    a2, b2 = _run(capsys, *common)[1], _run(capsys, *common, "--fuel", "6")[1]
    assert _core(a2) == _core(a) and _core(b2) == _core(b)
    assert a2["store"]["chunks_resumed"] == b2["store"]["chunks_resumed"] == 1
    with sqlite3.connect(store) as db:
        assert db.execute("SELECT COUNT(*) FROM campaigns").fetchone()[0] == 2
        assert db.execute("SELECT COUNT(DISTINCT campaign) FROM chunks").fetchone()[0] == 2


def test_dask_cluster_through_the_store_equals_the_local_run(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    common = ["--n", "4", "--sample", "25000", "--seed", "4", "--engine", "kernel"]
    local = _run(capsys, *common)[1]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        args = [*common, "--scheduler", cluster.scheduler_address, "--store", str(tmp_path / "d.sqlite")]
        code, remote, _ = _run(capsys, *args)
        code2, again, _ = _run(capsys, *args)
    assert code == code2 == 1 and remote["store"]["chunks_computed"] == 3 and again["store"]["chunks_resumed"] == 3
    assert _core(remote) == _core(again) == _core(local)


# -- robustness (SPEC §10) through the store and the scheduler ----------------------------------
def _traces(path: Path) -> dict:
    return {p.name: json.loads(p.read_text()) for p in sorted(path.iterdir())}


def _comparable(summary: dict) -> dict:
    out = _core(summary)
    out.pop("traces_dir", None)
    out.pop("engine_choice", None)
    out["traces"] = [Path(t).name for t in out["traces"]]
    return out


@pytest.mark.parametrize("disturbance", [["--delays", "1"], ["--noncompliant", "any"]])
def test_robustness_through_the_store_equals_the_in_process_run_and_resumes(tmp_path, capsys, disturbance):
    common = ["--n", "3", *disturbance, "--engine", "kernel", "--max-traces", "2"]
    code, local, _ = _run(capsys, *common, "--traces", str(tmp_path / "local"))
    store = tmp_path / "r.sqlite"
    code2, stored, _ = _run(capsys, *common, "--store", str(store), "--traces", str(tmp_path / "stored"))
    code3, again, _ = _run(capsys, *common, "--store", str(store), "--traces", str(tmp_path / "again"))
    assert code == code2 == code3 == 1
    r = local["robustness"]
    assert r["configurations"] == 13_840 and r["loss_of_separation"] == (12_189 if disturbance[0] == "--delays" else 10_503)
    assert _comparable(stored) == _comparable(again) == _comparable(local)
    assert _traces(tmp_path / "stored") == _traces(tmp_path / "again") == _traces(tmp_path / "local")
    assert len(_traces(tmp_path / "local")) == 2  # two LoS witnesses: the loop compared something
    assert stored["store"]["chunks_computed"] == 2 and again["store"] == {**stored["store"], "chunks_resumed": 2,
                                                                          "chunks_computed": 0}
    # every undisturbed violation (none at N = 3) and every non-robust configuration, by kind
    assert stored["store"]["violations_stored"] == r["loss_of_separation"] + r["fuel_emergency"]


def test_a_robustness_campaign_is_its_own_campaign_in_the_store(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    args = ["--n", "4", "--sample", "12000", "--seed", "2", "--engine", "kernel", "--store", str(store)]
    _, plain, _ = _run(capsys, *args)
    _, robust, _ = _run(capsys, *args, "--delays", "1")
    assert plain["store"]["chunks_computed"] == robust["store"]["chunks_computed"] == 2  # not resumed from the other
    assert _core(plain)["outcomes"] == _core(robust)["outcomes"] and "robustness" not in plain
    with ResultStore(store) as s:
        assert s._db.execute("SELECT COUNT(DISTINCT campaign) FROM chunks").fetchone()[0] == 2


def test_sigkilled_robustness_run_resumes_to_the_uninterrupted_summary(tmp_path, capsys):
    killed = tmp_path / "killed.sqlite"
    args = ["--n", "4", "--sample", "40000", "--seed", "2", "--delays", "1", "--engine", "kernel", "--workers", "1"]
    done = _kill_after_a_chunk(args, killed)
    assert 1 <= done < 4  # 40,000 configurations are 4 chunks
    code, resumed, _ = _run(capsys, *args, "--store", str(killed))
    code2, whole, _ = _run(capsys, *args)  # in this process, no store
    assert resumed["store"]["chunks_resumed"] >= done and resumed["store"]["chunks"] == 4
    assert code == code2 == 1 and _core(resumed) == _core(whole)
    assert whole["robustness"]["configurations"] == 40_000 and whole["robustness"]["loss_of_separation"] > 0


def test_robustness_on_a_dask_cluster_equals_the_local_run(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    common = ["--n", "3", "--sample", "4000", "--seed", "6", "--noncompliant", "any", "--engine", "kernel"]
    local = _run(capsys, *common)[1]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        code, remote, _ = _run(capsys, *common, "--scheduler", cluster.scheduler_address)
        code2, stored, _ = _run(capsys, *common, "--scheduler", cluster.scheduler_address,
                                "--store", str(tmp_path / "d.sqlite"))
    assert code == code2 == 1 and stored["store"]["chunks_computed"] == 1
    assert remote["kernel"]["cluster_workers"] == 2
    assert _core(remote) == _core(stored) == _core(local)
    assert local["robustness"]["configurations"] == 4000 and len(local["robustness"]["by_aircraft"]) == 3


# -- old stores ----------------------------------------------------------------------------
def _v1_store(path: Path, capsys) -> None:
    """A version-1 store: a per-configuration campaign, then the version-2 tables dropped."""
    assert _run(capsys, "--n", "3", "--sample", "300", "--seed", "1", "--engine", "simulate",
                "--store", str(path))[0] == 0
    db = sqlite3.connect(path)
    db.executescript("DROP TABLE chunks; DROP TABLE violation_sets;"
                     "DELETE FROM meta WHERE key = 'application';"
                     "UPDATE meta SET value = '1' WHERE key = 'schema';")
    db.close()


def test_a_version_1_store_is_read_and_migrated_in_place(tmp_path, capsys):
    path = tmp_path / "old.sqlite"
    _v1_store(path, capsys)
    args = ["--n", "3", "--sample", "300", "--seed", "1", "--engine", "simulate", "--store", str(path)]
    code, s, _ = _run(capsys, *args)
    assert code == 0 and s["configurations"] == 300
    with sqlite3.connect(path) as db:
        assert db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone() == (str(SCHEMA_VERSION),)
        sessions = db.execute("SELECT already, computed FROM sessions ORDER BY id").fetchall()
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert sessions == [(0, 300), (300, 0)]  # the old records were read back, none recomputed
    assert {"chunks", "violation_sets"} <= tables and "violations" not in tables


def test_a_version_2_store_is_resumed_and_migrated_in_place(tmp_path, capsys):
    from checkers.campaigns.store import unpack_indices

    path = tmp_path / "v2.sqlite"
    args = ["--n", "5", "--sample", "30000", "--seed", "3", "--engine", "kernel", "--store", str(path)]
    _, first, _ = _run(capsys, *args)
    with ResultStore(path) as store:
        before = store.violations(_job(5))
    db = sqlite3.connect(path)  # what version 2 wrote: one row per violation
    db.execute("CREATE TABLE violations (chunk INTEGER NOT NULL, idx INTEGER NOT NULL, kind INTEGER NOT NULL, "
               "PRIMARY KEY (chunk, idx)) WITHOUT ROWID")
    for chunk, kind, blob in db.execute("SELECT chunk, kind, indices FROM violation_sets").fetchall():
        db.executemany("INSERT INTO violations VALUES (?, ?, ?)", ((chunk, int(i), kind) for i in unpack_indices(blob)))
    db.executescript("DROP TABLE violation_sets; UPDATE meta SET value = '2' WHERE key = 'schema';")
    db.commit()
    db.close()
    _, again, _ = _run(capsys, *args)
    assert again["store"]["chunks_resumed"] == 3 and _core(again) == _core(first)
    with sqlite3.connect(path) as db:
        assert db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone() == (str(SCHEMA_VERSION),)
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    with ResultStore(path) as store:
        assert store.violations(_job(5)) == before
    assert "violations" not in tables and SCHEMA_VERSION == 3
    assert len(before["loss_of_separation"]) == first["outcomes"]["loss_of_separation"] > 0


def test_indices_are_packed_and_unpacked_exactly():
    from checkers.campaigns.store import pack_indices, unpack_indices

    for idx in ([], [0], [5, 6, 7, 1_000_000], list(range(3, 3_000_000_000, 997_000_003)), [2**62 - 1]):
        assert unpack_indices(pack_indices(idx)).tolist() == idx
    assert len(pack_indices(list(range(100_000)))) < 8 * 100_000 // 50  # consecutive ones: a fraction of 8 bytes each


def test_a_failed_migration_leaves_version_1(tmp_path, capsys, monkeypatch):
    from checkers.campaigns import store as store_module

    path = tmp_path / "old.sqlite"
    _v1_store(path, capsys)
    monkeypatch.setattr(store_module, "_CHUNK_TABLES", (*store_module._CHUNK_TABLES, "CREATE TABLE broken (x"))
    with pytest.raises(Exception):
        ResultStore(path)
    with sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True) as db:
        assert db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone() == ("1",)
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert tables == {"meta", "campaigns", "sessions", "results"}  # not half migrated


# -- bad input -----------------------------------------------------------------------------
def _design_store(path: Path) -> None:
    from checkers.design.search import DesignStore

    s = DesignStore(path)
    s.put("n3", "rules", "proof", {"ok": True})
    s.close()


def _future_store(path: Path) -> None:
    with ResultStore(path):
        pass
    db = sqlite3.connect(path)
    db.execute("UPDATE meta SET value = '9' WHERE key = 'schema'")
    db.commit()
    db.close()


def _foreign(path: Path) -> None:
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE users (name TEXT)")
    db.execute("INSERT INTO users VALUES ('ann')")
    db.commit()
    db.close()


@pytest.mark.parametrize("make, words", [
    (lambda p: p.write_text("id,name\n1,ann\n" * 50), "not an SQLite file"),
    (lambda p: p.write_bytes(b"SQLite format 3\x00" + b"\xff" * 2000), "not a usable SQLite results store"),
    (_design_store, "a design-rules store"),
    (_future_store, "schema version 9 was written by a newer aam-verify"),
    (_foreign, "not a results store (tables users)"),
], ids=["text", "damaged", "design-rules", "newer-version", "foreign-sqlite"])
def test_a_file_that_is_not_our_store_is_refused_and_left_byte_for_byte(tmp_path, capsys, make, words):
    path = tmp_path / "x.sqlite"
    make(path)
    before = _sha(path)
    listing = sorted(p.name for p in tmp_path.iterdir())
    code, _, err = _run(capsys, "--n", "4", "--sample", "100", "--engine", "kernel", "--store", str(path))
    assert code == 2
    _one_line(err, words)
    assert _sha(path) == before and sorted(p.name for p in tmp_path.iterdir()) == listing


# -- the hex:3 N = 4 sample, record by record ------------------------------------------------
def test_hex3_n4_sample_of_1000_agrees_with_the_simulator_record_by_record(tmp_path, capsys):
    records = {}
    for engine in ("kernel", "simulate"):
        out = tmp_path / f"{engine}.jsonl"
        code, s, _ = _run(capsys, "--lattice", "hex:3", "--n", "4", "--sample", "1000", "--seed", "5",
                          "--engine", engine, "--results", str(out))
        assert s["engine"] == engine and s["configurations"] == 1000
        records[engine] = (code, out.read_text().splitlines())
    assert records["kernel"] == records["simulate"]
    code, lines = records["kernel"]
    assert len(lines) == 1000 and len({json.loads(line)["index"] for line in lines}) == 1000
