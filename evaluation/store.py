"""Embedded SQLite results store: a row per run and a row per run and metric.

A run is identified by (campaign, configuration, driver, scenario, seed, code_version); that
key makes resume and de-duplication trivial: a finished run is never redone and never lost.
Each run's metric rows are written with the run row in one transaction (atomic), in WAL
mode so an interrupted campaign leaves every committed run intact. On open the file is
checked (SQLite integrity check and schema); a corrupted or foreign file raises
:class:`StoreError` naming it and is never overwritten. The schema is created in one
transaction, so a creation that failed (a full disk) leaves a file with no tables, which the
next open treats as fresh. A full disk, a read-only file or a lock held too long while
writing raise :class:`StoreError` naming the file; the runs committed before stay.

:func:`out_dir_lock`: one writer per output folder (``OUT/.lock``, ``fcntl.flock``, so a
holder that died never blocks).
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import socket
import sqlite3
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aerohandling.core.files import atomic_write

SCHEMA_VERSION = 1
# one transaction (executescript would otherwise commit each CREATE on its own)
_SCHEMA = """
BEGIN;
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    run_id INTEGER PRIMARY KEY,
    campaign TEXT NOT NULL,
    configuration TEXT NOT NULL,
    driver TEXT NOT NULL,
    scenario TEXT NOT NULL,
    seed INTEGER NOT NULL,
    code_version TEXT NOT NULL,
    status TEXT NOT NULL,
    terminated INTEGER NOT NULL,
    steps INTEGER NOT NULL,
    wall_s REAL NOT NULL,
    finished_at REAL NOT NULL,
    extra TEXT NOT NULL DEFAULT '{}',
    UNIQUE (campaign, configuration, driver, scenario, seed, code_version)
);
CREATE TABLE IF NOT EXISTS metrics (
    run_id INTEGER NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE,
    metric TEXT NOT NULL,
    value REAL,
    unit TEXT NOT NULL,
    PRIMARY KEY (run_id, metric)
);
CREATE TABLE IF NOT EXISTS ratings (
    run_id INTEGER NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE,
    attribute TEXT NOT NULL,
    rating REAL NOT NULL,
    rater TEXT NOT NULL DEFAULT '',
    PRIMARY KEY (run_id, attribute, rater)
);
INSERT OR IGNORE INTO meta VALUES ('schema_version', 'SCHEMA_VERSION');
COMMIT;
""".replace("SCHEMA_VERSION", str(SCHEMA_VERSION))
KEY_FIELDS = ("campaign", "configuration", "driver", "scenario", "seed", "code_version")


class StoreError(RuntimeError, ValueError):
    """The results store or its output folder cannot be used: corrupted, foreign, from an
    incompatible schema, full, read-only or in use by another process. A ValueError too: the
    CLI reports it in one line (exit code 2)."""


def _operational(path: Path, err: sqlite3.Error, action: str) -> StoreError:
    """A clear StoreError for an SQLite failure of the environment (full disk, read-only
    file, lock held)."""
    text = str(err)
    low = text.lower()
    if "full" in low:
        why = "the disk is full: free space and rerun the same command to resume"
    elif "readonly" in low or "read-only" in low:
        why = "the file or its folder is read-only: choose a writable --out"
    elif "locked" in low or "busy" in low:
        why = "another process holds the database: wait for it or choose another --out"
    else:
        why = "see the SQLite message"
    return StoreError(f"{path}: cannot {action} ({text}); {why}. Runs committed before are kept")


@dataclass(frozen=True)
class RunKey:
    campaign: str
    configuration: str
    driver: str
    scenario: str
    seed: int
    code_version: str

    def as_tuple(self) -> tuple:
        return tuple(getattr(self, f) for f in KEY_FIELDS)


@dataclass(frozen=True)
class RunResult:
    key: RunKey
    metrics: dict[str, tuple[float, str]]  # name -> (value, unit)
    terminated: bool
    steps: int
    wall_s: float
    extra: dict[str, Any]


class ResultStore:
    """The campaign's SQLite file (created if missing, checked if present)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        existed = self.path.exists() and self.path.stat().st_size > 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.conn = sqlite3.connect(self.path, timeout=30.0)
        except sqlite3.Error as err:
            raise _operational(self.path, err, "open the results store") from None
        try:
            if existed:
                self._check()
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA foreign_keys=ON")
            self.conn.executescript(_SCHEMA)
        except sqlite3.OperationalError as err:
            with contextlib.suppress(sqlite3.Error):
                self.conn.rollback()
            self.conn.close()
            raise _operational(self.path, err, "create the results store's tables") from None
        except sqlite3.DatabaseError as err:
            self.conn.close()
            raise StoreError(
                f"{self.path}: not a readable aerohandling results store ({err}); "
                "it was left untouched — move it away or choose another --out"
            ) from None
        except StoreError:
            self.conn.close()
            raise

    def _check(self) -> None:
        try:
            ok = self.conn.execute("PRAGMA integrity_check").fetchone()[0]
        except sqlite3.DatabaseError as err:
            raise StoreError(
                f"{self.path}: corrupted results store ({err}); left untouched"
            ) from None
        if ok != "ok":
            raise StoreError(f"{self.path}: corrupted results store ({ok}); left untouched")
        tables = {
            r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }
        if not tables:  # a store whose creation failed (e.g. a full disk): fresh
            return
        if not {"meta", "runs", "metrics"} <= tables:
            raise StoreError(
                f"{self.path}: not an aerohandling results store (tables {sorted(tables)}); "
                "left untouched"
            )
        row = self.conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
        if row is None or int(row[0]) != SCHEMA_VERSION:
            raise StoreError(
                f"{self.path}: results store schema {row and row[0]} != {SCHEMA_VERSION}; "
                "left untouched"
            )

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- writing ------------------------------------------------------------------------------
    def done_keys(self, campaign: str) -> set[tuple]:
        rows = self.conn.execute(
            f"SELECT {', '.join(KEY_FIELDS)} FROM runs WHERE campaign=? AND status='done'",
            (campaign,),
        )
        return {tuple(r) for r in rows}

    def write_run(self, result: RunResult) -> int:
        """Insert one finished run and its metrics in a single transaction; returns run_id.
        StoreError (the transaction rolled back, earlier runs kept) for a full disk, a
        read-only file or a lock held too long."""
        try:
            return self._write_run(result)
        except sqlite3.OperationalError as err:
            raise _operational(self.path, err, f"store the run {result.key.as_tuple()}") from None

    def _write_run(self, result: RunResult) -> int:
        k = result.key
        with self.conn:
            cur = self.conn.execute(
                "INSERT INTO runs (campaign, configuration, driver, scenario, seed, code_version,"
                " status, terminated, steps, wall_s, finished_at, extra)"
                " VALUES (?, ?, ?, ?, ?, ?, 'done', ?, ?, ?, ?, ?)",
                (
                    *k.as_tuple(),
                    int(result.terminated),
                    int(result.steps),
                    float(result.wall_s),
                    time.time(),
                    json.dumps(result.extra, sort_keys=True),
                ),
            )
            run_id = int(cur.lastrowid)
            self.conn.executemany(
                "INSERT INTO metrics (run_id, metric, value, unit) VALUES (?, ?, ?, ?)",
                [(run_id, m, _finite_or_none(v), u) for m, (v, u) in result.metrics.items()],
            )
        return run_id

    def write_ratings(self, run_id: int, ratings: dict[str, float], rater: str = "") -> None:
        try:
            with self.conn:
                self.conn.executemany(
                    "INSERT OR REPLACE INTO ratings (run_id, attribute, rating, rater)"
                    " VALUES (?, ?, ?, ?)",
                    [(run_id, a, float(v), rater) for a, v in ratings.items()],
                )
        except sqlite3.OperationalError as err:
            raise _operational(self.path, err, "store the ratings") from None

    # -- reading ------------------------------------------------------------------------------
    def metric_rows(self, campaign: str | None = None) -> list[dict[str, Any]]:
        q = (
            "SELECT r.run_id, r.campaign, r.configuration, r.driver, r.scenario, r.seed,"
            " r.code_version, r.terminated, m.metric, m.value, m.unit"
            " FROM runs r JOIN metrics m ON m.run_id = r.run_id"
        )
        args: tuple = ()
        if campaign is not None:
            q += " WHERE r.campaign = ?"
            args = (campaign,)
        q += " ORDER BY r.configuration, r.driver, r.scenario, r.seed, m.metric"
        return _dicts(self.conn.execute(q, args))

    def runs(self, campaign: str | None = None) -> list[dict[str, Any]]:
        q = "SELECT * FROM runs" + (" WHERE campaign = ?" if campaign else "")
        return _dicts(self.conn.execute(q, (campaign,) if campaign else ()))

    def rating_rows(self) -> list[dict[str, Any]]:
        q = (
            "SELECT r.run_id, r.campaign, r.configuration, r.driver, r.scenario, r.seed,"
            " g.attribute, g.rating, g.rater FROM ratings g JOIN runs r ON r.run_id = g.run_id"
        )
        return _dicts(self.conn.execute(q))

    # -- export -------------------------------------------------------------------------------
    def export_csv(self, path: str | Path, campaign: str | None = None) -> Path:
        rows = self.metric_rows(campaign)
        return atomic_write(path, lambda fh: _write_csv(fh, rows))

    def export_parquet(self, path: str | Path, campaign: str | None = None) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = self.metric_rows(campaign)
        cols = rows[0].keys() if rows else []
        table = pa.table({c: [r[c] for r in rows] for c in cols})
        return atomic_write(path, lambda fh: pq.write_table(table, fh), binary=True)


LOCK_NAME = ".lock"


@contextlib.contextmanager
def out_dir_lock(out_dir: str | Path, what: str = "--out", wait: bool = False) -> Iterator[Path]:
    """Hold ``out_dir/.lock`` (created with the folder) while the block runs: one writer per
    output folder. A second holder is refused at once with StoreError naming the holder's
    pid and host (read from the file), or, with ``wait``, waits until the lock is free.
    ``fcntl.flock``: the kernel drops the lock of a process that died, so a stale file never
    blocks. The file is removed on release. Where ``fcntl`` does not exist (Windows) the
    block runs unlocked."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield Path(out_dir) / LOCK_NAME
        return
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / LOCK_NAME
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:  # a folder of that name, a read-only file system
            raise StoreError(
                f"{path}: cannot create the lock file of {what} {out} ({err.strerror or err})"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_holder(fd)
            os.close(fd)
            raise StoreError(
                f"{what} {out} is in use by another aerohandling process ({holder}, lock file "
                f"{path}): wait for it to finish, or choose another {what}"
            ) from None
        # the previous holder may have removed the file between our open and flock: then
        # the lock we hold is on an unlinked file, and we try again with a fresh one
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        # the lock's own content (who holds it), not an output: written in place, since
        # replacing the file (atomic_write) would break the lock on its inode
        with contextlib.suppress(OSError):  # a full disk: the lock holds all the same
            os.ftruncate(fd, 0)
            os.write(fd, f"pid {os.getpid()} on host {socket.gethostname()}\n".encode())
        yield path
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)  # closing drops the flock


def _read_holder(fd: int) -> str:
    with contextlib.suppress(OSError):
        text = os.pread(fd, 200, 0).decode(errors="replace").strip()
        if text:
            return text
    return "pid unknown"


def _dicts(cur: sqlite3.Cursor) -> list[dict[str, Any]]:
    names = [d[0] for d in cur.description]
    return [dict(zip(names, r, strict=True)) for r in cur]


def _finite_or_none(v: float) -> float | None:
    v = float(v)
    return v if v == v and abs(v) != float("inf") else None


def _write_csv(fh: Any, rows: Iterable[dict[str, Any]]) -> None:
    rows = list(rows)
    w = csv.DictWriter(fh, fieldnames=list(rows[0].keys()) if rows else ["metric"])
    w.writeheader()
    w.writerows(rows)


def iter_chunks(items: list, size: int) -> Iterator[list]:
    for i in range(0, len(items), size):
        yield items[i : i + size]
