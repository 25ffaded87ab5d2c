"""A SQLite store of per-configuration results, written as they arrive (``--store FILE``).

One file holds any number of campaigns, each identified by the digest of its
:meth:`~checkers.campaigns.Job.describe` (lattice, N, fuel, resolver and rules, engine).
A result row is keyed by ``(campaign, configuration index)`` and is inserted, never
replaced: a resumed campaign that tried to recompute a stored result would fail loudly
instead of silently doing the work twice.  Every chunk is one transaction, so a killed
run leaves only whole chunks behind.

Schema (version 1)::

    campaigns(key PRIMARY KEY, description JSON)
    sessions(id PRIMARY KEY, campaign, started, finished, planned, already, computed)
    results(campaign, idx, outcome, subkind, flown JSON, los JSON, seconds, session)

``seconds`` is wall time and differs from run to run; everything else is deterministic.
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path
from typing import TYPE_CHECKING, Iterable

from models.dynamics import LossOfSeparation
from models.errors import OptionError
from models.traffic import ConfigurationSpace

from checkers.results import ConfigResult

if TYPE_CHECKING:  # pragma: no cover
    from checkers.campaigns.jobs import Job

__all__ = ["ResultStore", "SCHEMA_VERSION"]

SCHEMA_VERSION = 1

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


def _los_row(los: LossOfSeparation | None) -> str | None:
    if los is None:
        return None
    return json.dumps([los.t, list(los.aircraft), los.kind, los.vertex, None if los.edge is None else list(los.edge)])


def _los_value(text: str | None) -> LossOfSeparation | None:
    if text is None:
        return None
    t, pair, kind, vertex, edge = json.loads(text)
    return LossOfSeparation(t, tuple(pair), kind, vertex, None if edge is None else tuple(edge))


class ResultStore:
    """An open results database.

    Raises
    ------
    OptionError
        If the file cannot be opened or is not a results store of this version.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            # isolation_level=None: we issue BEGIN/COMMIT ourselves, one per chunk.
            self._db = sqlite3.connect(str(self.path), isolation_level=None, timeout=30)
            self._db.execute("PRAGMA journal_mode=WAL")  # readers (a second process) never block the writer
            self._db.executescript(_SCHEMA)
            row = self._db.execute("SELECT value FROM meta WHERE key='schema'").fetchone()
            if row is None:
                self._db.execute("INSERT INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
            elif row[0] != str(SCHEMA_VERSION):
                raise OptionError(f"--store {path}: schema version {row[0]}, expected {SCHEMA_VERSION}")
        except sqlite3.DatabaseError as exc:
            raise OptionError(f"--store {path}: not a usable SQLite results store ({exc})") from None
        self._known: set[str] = set()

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
            (key, r.index, r.outcome, r.subkind, json.dumps(list(r.flown)), _los_row(r.los), r.seconds, session)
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
        return [
            ConfigResult(space.unrank(i), outcome, subkind, tuple(json.loads(flown)), _los_value(los), seconds)
            for i, outcome, subkind, flown, los, seconds in rows
            if wanted is None or i in wanted
        ]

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
        self._db.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
