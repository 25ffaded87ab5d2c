"""A SQLite store of campaign results, written as they arrive (``--store FILE``).

One file holds any number of campaigns, each identified by the digest of its
:meth:`~checkers.campaigns.Job.describe` (lattice, N, fuel, resolver and rules, engine).
A campaign keeps one of two things:

* **per-configuration records** (``results``), when the run asks for records
  (``--results``, ``--oracle``) or its engine produces nothing coarser: a row keyed by
  ``(campaign, configuration index)``, inserted, never replaced (a resumed campaign that
  tried to recompute a stored result would fail loudly instead of silently doing the work
  twice);
* **chunk tallies** (``chunks`` and ``violation_sets``), the kernel's summary path: per
  chunk its SPEC §8 tally (the :meth:`~checkers.results.Tally.merge` fields, as JSON) and,
  per kind (1 loss of separation, 2 livelock, 3 late), the indices of every violating
  configuration, packed (ascending, as zlib-compressed little-endian int64 differences):
  enough for the first violations and their traces (re-simulated), at about a byte per
  violation instead of a row (a row cost 4 µs to insert: a million violations at hex:2
  N = 7 made ``--store`` 1.5× the run without it).
  A robustness campaign (``--delays`` / ``--noncompliant``) adds its figures to the chunk's
  tally (key ``robust``) and the non-robust indices of each kind (4 through a LoS witness,
  5 through a fuel-emergency one).
  A chunk is identified by a digest of its indices, so a resumed run with the same options
  skips exactly the chunks already done.  This is what keeps ``--store`` at kernel speed:
  the writes are a few rows per chunk, not one Python record per configuration.

Every chunk is one transaction, so a killed run (even by SIGKILL) leaves only whole chunks.

Schema (version 3; version 1 has no ``chunks`` and no violations, version 2 kept one row
per violation in ``violations(chunk, idx, kind)``; older versions are migrated in place in
one transaction when opened for writing)::

    meta(key PRIMARY KEY, value)                      schema = 2, application = aam-verify results store
    campaigns(key PRIMARY KEY, description JSON)
    sessions(id PRIMARY KEY, campaign, started, finished, planned, already, computed)
    results(campaign, idx, outcome, subkind, flown JSON, los JSON, seconds, session)
    chunks(id PRIMARY KEY, campaign, digest, lo, hi, count, tally JSON, seconds, session)
    violation_sets(chunk, kind, count, indices BLOB)  WITHOUT ROWID, key (chunk, kind)

``seconds`` is wall time and differs from run to run; everything else is deterministic.

One writer at a time: an open store holds an exclusive ``flock`` on its file, and a
second run on it is refused ("in use") instead of failing half way on a duplicate row.
A file that is not one of our stores — text, a foreign SQLite database, a device — is
refused before SQLite writes a byte to it.
"""

from __future__ import annotations

import contextlib
import fcntl
import itertools
import json
import os
import sqlite3
import stat
import time
import weakref
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np

from models.dynamics import LossOfSeparation
from models.errors import OptionError
from models.traffic import ConfigurationSpace

from checkers.results import ConfigResult

if TYPE_CHECKING:  # pragma: no cover
    from checkers.campaigns.jobs import Job

__all__ = ["ResultStore", "SCHEMA_VERSION", "KIND_CODES", "check_store_path", "pack_indices", "unpack_indices"]

SCHEMA_VERSION = 3
#: The versions this code opens: older ones are migrated in place (one transaction).
_READABLE = {1, 2, 3}
#: Every table a store of a readable version may hold (``violations``: version 2's, migrated).
_TABLES = {"meta", "campaigns", "sessions", "results", "chunks", "violations", "violation_sets"}
_APPLICATION = "aam-verify results store"
_SQLITE_MAGIC = b"SQLite format 3\x00"
#: Tables of the other SQLite files this toolkit writes: named in the refusal.
_OTHER_STORES = {frozenset({"design"}): "a design-rules store (design-rules --store)"}
#: Violation kinds of ``violation_sets`` (the kernel's outcome codes, then a robustness campaign's).
KIND_CODES = {"loss_of_separation": 1, "livelock": 2, "fuel_emergency": 3,
              # a robustness campaign's (SPEC §10): non-robust through a LoS / fuel-emergency witness
              "robust_loss_of_separation": 4, "robust_fuel_emergency": 5}
KIND_NAMES = {v: k for k, v in KIND_CODES.items()}

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS campaigns (key TEXT PRIMARY KEY, description TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY, campaign TEXT NOT NULL, started REAL, finished REAL,
    planned INTEGER, already INTEGER, computed INTEGER DEFAULT 0);
CREATE TABLE IF NOT EXISTS results (
    campaign TEXT NOT NULL, idx INTEGER NOT NULL, outcome TEXT NOT NULL, subkind TEXT,
    flown TEXT NOT NULL, los TEXT, seconds REAL NOT NULL, session INTEGER,
    PRIMARY KEY (campaign, idx)) WITHOUT ROWID;
"""

#: The chunk tables, what version 3 adds to version 1 (statements run one by one inside one transaction).
_CHUNK_TABLES = (
    """CREATE TABLE IF NOT EXISTS chunks (
    id INTEGER PRIMARY KEY, campaign TEXT NOT NULL, digest TEXT NOT NULL, lo INTEGER NOT NULL, hi INTEGER NOT NULL,
    count INTEGER NOT NULL, tally TEXT NOT NULL, seconds REAL, session INTEGER, UNIQUE (campaign, digest))""",
    """CREATE TABLE IF NOT EXISTS violation_sets (
    chunk INTEGER NOT NULL, kind INTEGER NOT NULL, count INTEGER NOT NULL, indices BLOB NOT NULL,
    PRIMARY KEY (chunk, kind)) WITHOUT ROWID""",
)


def pack_indices(indices: Sequence[int]) -> bytes:
    """Ascending indices as zlib-compressed little-endian int64 differences (the first from 0).

    :math:`O(V)`; consecutive violations differ by small numbers, so a million of them take
    about a megabyte (hex:2 N = 7: 1,122,309 in 64 chunks).
    """
    arr = np.asarray(indices, dtype=np.int64)
    return zlib.compress(np.diff(arr, prepend=np.int64(0)).astype("<i8").tobytes(), 1)


def unpack_indices(blob: bytes) -> np.ndarray:
    """The indices :func:`pack_indices` packed, ascending (an int64 array)."""
    return np.cumsum(np.frombuffer(zlib.decompress(blob), dtype="<i8"), dtype=np.int64)


def _pack_version_2(db: sqlite3.Connection) -> None:
    """Pack version 2's ``violations`` rows into ``violation_sets`` and drop the table (inside the caller's transaction)."""
    rows = db.execute("SELECT chunk, kind, idx FROM violations ORDER BY chunk, kind, idx").fetchall()
    for (chunk, kind), group in itertools.groupby(rows, key=lambda r: (r[0], r[1])):
        idx = [r[2] for r in group]
        db.execute("INSERT INTO violation_sets VALUES (?, ?, ?, ?)", (chunk, kind, len(idx), pack_indices(idx)))
    db.execute("DROP TABLE violations")


def _los_row(los: LossOfSeparation | None) -> str | None:
    if los is None:
        return None
    row = [los.t, list(los.aircraft), los.kind, los.vertex, None if los.edge is None else list(los.edge)]
    if los.kind == "distance":  # a min-distance loss (check-safety --min-distance): how close, and where
        row += [los.distance, [list(s) for s in los.segments]]
    return json.dumps(row)


def _los_value(text: str | None) -> LossOfSeparation | None:
    if text is None:
        return None
    t, pair, kind, vertex, edge, *rest = json.loads(text)
    distance, segments = rest if rest else (None, None)
    return LossOfSeparation(t, tuple(pair), kind, vertex, None if edge is None else tuple(edge), distance,
                            None if segments is None else tuple(tuple(x) for x in segments))


def _flown_row(result: ConfigResult) -> str:
    # The run's min_distance rides with flown (``{"flown": [...], "min_distance": x}``): no
    # schema change, and a store written before min_distance existed still reads (a list).
    if result.min_distance is None:
        return json.dumps(list(result.flown))
    return json.dumps({"flown": list(result.flown), "min_distance": result.min_distance})


def _flown_value(text: str) -> tuple[tuple[int, ...], float | None]:
    value = json.loads(text)
    if isinstance(value, dict):
        return tuple(value["flown"]), value.get("min_distance")
    return tuple(value), None


def _tally_value(text: str) -> dict:
    tally = json.loads(text)
    tally["flown_by_dist"] = {int(d): f for d, f in tally["flown_by_dist"].items()}  # JSON keys are strings
    return tally


def _inspect(path: Path, what: str) -> bool:
    """Refuse ``path`` unless it is one of our stores or may become one (``True``: new).

    Read-only: a text file is recognised by its first bytes, an SQLite file by its tables
    (opened ``mode=ro``), so a refused file is left byte for byte as it was.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        parent = path.parent if str(path.parent) else Path(".")
        if not parent.is_dir():
            raise OptionError(f"{what}: directory {parent} does not exist") from None
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OptionError(f"{what}: cannot create files in {parent}") from None
        return True
    except OSError as exc:
        raise OptionError(f"{what}: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):
        raise OptionError(f"{what}: is a directory")
    if not stat.S_ISREG(st.st_mode):
        raise OptionError(f"{what}: not a regular file")
    if st.st_size == 0:
        return True  # an empty file is an empty SQLite database: a new store
    try:
        with open(path, "rb") as f:
            head = f.read(len(_SQLITE_MAGIC))
    except OSError as exc:
        raise OptionError(f"{what}: cannot read: {exc.strerror}") from None
    if head != _SQLITE_MAGIC:
        raise OptionError(f"{what}: not a results store (not an SQLite file); left untouched")
    try:
        # A WAL-mode file opened even read-only gets -wal/-shm files beside it; with none there,
        # everything is in the main file, read as immutable (no side files, no locks).
        sides = any(os.path.exists(f"{path}{suffix}") for suffix in ("-wal", "-shm"))
        db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro{'' if sides else '&immutable=1'}", uri=True)
        try:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            version = db.execute("SELECT value FROM meta WHERE key='schema'").fetchone() if "meta" in tables else None
        finally:
            db.close()
    except sqlite3.DatabaseError as exc:
        raise OptionError(f"{what}: not a usable SQLite results store ({exc}); left untouched") from None
    if not tables:
        return False  # an SQLite file with nothing in it yet
    other = _OTHER_STORES.get(frozenset(tables))
    if other is not None:
        raise OptionError(f"{what}: {other}, not a results store of check-safety / compare-resolvers; left untouched")
    if "meta" not in tables or not tables <= _TABLES:
        listed = ", ".join(sorted(tables)[:5]) + (", ..." if len(tables) > 5 else "")
        raise OptionError(f"{what}: an SQLite database that is not a results store (tables {listed}); left untouched")
    _check_version(None if version is None else version[0], what)
    return False


def _check_version(text: str | None, what: str) -> None:
    """Refuse a schema version this code cannot read (one line naming it and what to do)."""
    if text is None:  # a version-1 store killed between creating its tables and writing its version
        return
    try:
        version = int(text)
    except ValueError:
        raise OptionError(f"{what}: schema version {text!r} is not one of ours; left untouched") from None
    if version > SCHEMA_VERSION:
        raise OptionError(f"{what}: schema version {version} was written by a newer aam-verify (this one reads "
                          f"versions {min(_READABLE)}..{SCHEMA_VERSION}): upgrade, or use a new {{store}} file; left untouched")
    if version not in _READABLE:
        raise OptionError(f"{what}: schema version {version} is too old to read (this one reads versions "
                          f"{min(_READABLE)}..{SCHEMA_VERSION}): use a new {{store}} file; left untouched")


def check_store_path(path: str | Path, *, option: str = "{store}") -> None:
    """Refuse ``path`` as a store now (:class:`OptionError`), without creating or changing it."""
    _inspect(Path(path), f"{option} {path}")


#: Every open store of this process.  A forked child (a pool worker) inherits the lock's
#: descriptor, and an ``flock`` lasts while any descriptor of it is open: a worker that
#: outlives the run by a moment would keep the store "in use" for the next run.  Children
#: close their copies at once (the parent's lock is unaffected) and never write the store.
_OPEN: "weakref.WeakSet[ResultStore]" = weakref.WeakSet()


def _forget_in_child() -> None:
    for store in list(_OPEN):
        if store._lock_fd is not None:
            with contextlib.suppress(OSError):
                os.close(store._lock_fd)
            store._lock_fd = None
        # store._db stays as it is: closing the parent's SQLite connection from a child
        # could checkpoint the parent's WAL; pool workers leave by os._exit, unfinalised.
    _OPEN.clear()


os.register_at_fork(after_in_child=_forget_in_child)


class ResultStore:
    """An open results database.

    Raises
    ------
    OptionError
        If the file cannot be opened or is not a results store of this version.
    """

    def __init__(self, path: str | Path, *, option: str = "{store}") -> None:
        self.path = Path(path)
        self.option = option
        self._lock_fd: int | None = None
        self._db: sqlite3.Connection | None = None
        what = f"{option} {path}"
        new = _inspect(self.path, what) and not self.path.exists()
        try:
            self._lock_fd = os.open(self.path, os.O_RDWR | (os.O_CREAT | os.O_EXCL if new else 0), 0o666)
        except OSError as exc:
            raise OptionError(f"{what}: cannot open: {exc.strerror}") from None
        try:
            fcntl.flock(self._lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._release()
            raise OptionError(f"{what}: store in use by another run (one campaign writer per store at a time)") from None
        try:
            # isolation_level=None: we issue BEGIN/COMMIT ourselves, one per chunk.
            self._db = sqlite3.connect(str(self.path), isolation_level=None, timeout=30)
            self._db.execute("PRAGMA journal_mode=WAL")  # readers (a second process) never block the writer
            # In WAL mode NORMAL syncs at checkpoints, not at every commit: a commit survives the
            # process being killed (SIGKILL included); only a power cut can lose the last few,
            # never corrupt the file.  Saves an fsync per chunk.
            self._db.execute("PRAGMA synchronous=NORMAL")
            #: The version found on disk (``None``: a new store); :attr:`migrated_from` after a migration.
            self.migrated_from = self._create_or_migrate(what)
        except BaseException as exc:
            self._release()
            if new:  # a refused new store leaves nothing behind
                for suffix in ("", "-wal", "-shm", "-journal"):
                    with contextlib.suppress(OSError):
                        os.unlink(f"{self.path}{suffix}")
            if isinstance(exc, sqlite3.DatabaseError):
                raise OptionError(f"{what}: not a usable SQLite results store ({exc})") from None
            raise
        self._known: set[str] = set()
        _OPEN.add(self)

    def _create_or_migrate(self, what: str) -> int | None:
        """Create the tables of a new store, or bring a version-1 or version-2 store to version 3.

        Version 2's one row per violation is packed into ``violation_sets``, chunk by chunk
        and kind by kind, and its ``violations`` table dropped.

        All in one transaction (SQLite's DDL is transactional): a store is never left half
        migrated, whatever kills the process.  Returns the version migrated from, if any.
        """
        db = self._db
        db.execute("BEGIN IMMEDIATE")
        try:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            row = db.execute("SELECT value FROM meta WHERE key='schema'").fetchone() if "meta" in tables else None
            found = None
            if tables:
                _check_version(None if row is None else row[0], what)  # raced with another writer: refuse
                found = 1 if row is None else int(row[0])
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    db.execute(statement)
            for statement in _CHUNK_TABLES:
                db.execute(statement)
            if "violations" in tables:  # version 2
                _pack_version_2(db)
            db.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
            db.execute("INSERT OR REPLACE INTO meta VALUES ('application', ?)", (_APPLICATION,))
        except BaseException:
            db.execute("ROLLBACK")
            raise
        db.execute("COMMIT")
        return found if found is not None and found != SCHEMA_VERSION else None

    def _release(self) -> None:
        # The SQLite connection first: closing any descriptor of the file drops the
        # process's POSIX locks on it, SQLite's included.
        if self._db is not None:
            self._db.close()
            self._db = None
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    # -- campaigns and sessions ------------------------------------------------------
    def _campaign(self, job: "Job") -> str:
        if job.key not in self._known:
            self._db.execute(
                "INSERT OR IGNORE INTO campaigns VALUES (?, ?)", (job.key, json.dumps(job.describe(), sort_keys=True))
            )
            self._known.add(job.key)
        return job.key

    def begin_session(self, job: "Job", *, planned: int, already: int) -> int:
        cur = self._db.execute(
            "INSERT INTO sessions (campaign, started, planned, already) VALUES (?, ?, ?, ?)",
            (self._campaign(job), time.time(), planned, already),
        )
        return int(cur.lastrowid)

    def end_session(self, session: int) -> None:
        self._db.execute("UPDATE sessions SET finished = ? WHERE id = ?", (time.time(), session))

    # -- results ---------------------------------------------------------------------
    def done_in(self, job: "Job", lo: int, hi: int) -> set[int]:
        """Stored indices of ``job`` in ``lo..hi`` (inclusive)."""
        rows = self._db.execute(
            "SELECT idx FROM results WHERE campaign = ? AND idx BETWEEN ? AND ?", (job.key, lo, hi)
        )
        return {r[0] for r in rows}

    def add(self, job: "Job", results: Iterable[ConfigResult], *, session: int | None) -> None:
        """Insert one chunk of results in one transaction (all or nothing)."""
        key = self._campaign(job)
        rows = [
            (key, r.index, r.outcome, r.subkind, _flown_row(r), _los_row(r.los), r.seconds, session)
            for r in results
        ]
        self._db.execute("BEGIN IMMEDIATE")
        try:
            self._db.executemany("INSERT INTO results VALUES (?, ?, ?, ?, ?, ?, ?, ?)", rows)
            if session is not None:
                self._db.execute("UPDATE sessions SET computed = computed + ? WHERE id = ?", (len(rows), session))
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    def load(
        self, job: "Job", space: ConfigurationSpace, lo: int, hi: int, *, wanted: set[int] | None = None
    ) -> list[ConfigResult]:
        """Stored results of ``job`` with index in ``lo..hi`` (and in ``wanted``), ascending."""
        rows = self._db.execute(
            "SELECT idx, outcome, subkind, flown, los, seconds FROM results "
            "WHERE campaign = ? AND idx BETWEEN ? AND ? ORDER BY idx",
            (job.key, lo, hi),
        )
        out = []
        for i, outcome, subkind, flown, los, seconds in rows:
            if wanted is None or i in wanted:
                flown_t, min_distance = _flown_value(flown)
                out.append(ConfigResult(space.unrank(i), outcome, subkind, flown_t, _los_value(los), seconds,
                                        min_distance=min_distance))
        return out

    # -- chunk tallies (the kernel's summary path) --------------------------------------
    def tallies(self, job: "Job") -> dict[str, tuple[int, dict]]:
        """The stored chunks of ``job``: ``digest -> (chunk id, tally fields)``.  :math:`O(\\text{chunks})`."""
        rows = self._db.execute("SELECT id, digest, tally FROM chunks WHERE campaign = ?", (job.key,))
        return {digest: (cid, _tally_value(text)) for cid, digest, text in rows}

    def has_tallies(self, job: "Job") -> bool:
        """Whether ``job`` was stored as chunk tallies (without per-configuration records)."""
        return self._db.execute("SELECT 1 FROM chunks WHERE campaign = ? LIMIT 1", (job.key,)).fetchone() is not None

    def add_tally(
        self, job: "Job", *, digest: str, lo: int, hi: int, count: int, tally: dict,
        violations: dict[str, Sequence[int]], seconds: float, session: int | None,
    ) -> int:
        """Insert one chunk's tally and its violations (``kind -> indices``) in one transaction.

        Each kind's indices must be ascending.  Returns the chunk's id.  :math:`O(V)` for ``V``
        violations (one packed row per kind).
        """
        key = self._campaign(job)
        sets = [(KIND_CODES[kind], len(idx), pack_indices(idx)) for kind, idx in violations.items() if len(idx)]
        self._db.execute("BEGIN IMMEDIATE")
        try:
            cur = self._db.execute(
                "INSERT INTO chunks (campaign, digest, lo, hi, count, tally, seconds, session) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (key, digest, lo, hi, count, json.dumps(tally, sort_keys=True), seconds, session))
            cid = int(cur.lastrowid)
            self._db.executemany("INSERT INTO violation_sets VALUES (?, ?, ?, ?)",
                                 ((cid, code, count, blob) for code, count, blob in sets))
            if session is not None:
                self._db.execute("UPDATE sessions SET computed = computed + ? WHERE id = ?", (count, session))
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")
        return cid

    def first_violations(self, chunk: int, *, limit: int) -> dict[str, list[int]]:
        """The first ``limit`` violating indices of each kind in a stored chunk, ascending."""
        out = {name: [] for name in KIND_CODES}
        for code, blob in self._db.execute("SELECT kind, indices FROM violation_sets WHERE chunk = ?", (chunk,)):
            out[KIND_NAMES[code]] = unpack_indices(blob)[:limit].tolist()
        return out

    def violations(self, job: "Job") -> dict[str, list[int]]:
        """Every stored violating index of ``job``, by kind, ascending.  :math:`O(V)`."""
        out: dict[str, list[int]] = {}
        rows = self._db.execute("SELECT v.kind, v.indices FROM violation_sets v JOIN chunks c ON v.chunk = c.id "
                                "WHERE c.campaign = ? ORDER BY c.lo", (job.key,))
        for code, blob in rows:
            out.setdefault(KIND_NAMES[code], []).extend(unpack_indices(blob).tolist())
        return out

    def violation_count(self, job: "Job") -> int:
        """Violations stored for ``job``: every violating configuration of its chunks, of each kind."""
        return self._db.execute("SELECT COALESCE(SUM(v.count), 0) FROM violation_sets v JOIN chunks c ON "
                                "v.chunk = c.id WHERE c.campaign = ?", (job.key,)).fetchone()[0]

    def rows(self, job: "Job") -> list[tuple]:
        """Every deterministic column of ``job``'s results, ascending (for comparisons)."""
        return self._db.execute(
            "SELECT idx, outcome, subkind, flown, los FROM results WHERE campaign = ? ORDER BY idx", (job.key,)
        ).fetchall()

    def sessions(self, job: "Job") -> list[dict]:
        cur = self._db.execute(
            "SELECT id, planned, already, computed, finished IS NOT NULL FROM sessions WHERE campaign = ? ORDER BY id",
            (job.key,),
        )
        return [dict(zip(("id", "planned", "already", "computed", "finished"), r)) for r in cur]

    def close(self) -> None:
        self._release()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
