"""Embedded SQLite results store: a row per run and a row per run and metric.

A run is identified by (campaign, configuration, driver, scenario, seed, code_version); that
key makes resume and de-duplication trivial: a finished run is never redone and never lost.
Each run's metric rows are written with the run row in one transaction (atomic), in WAL
mode so an interrupted campaign leaves every committed run intact. On open the file is
checked (SQLite integrity check and schema); a corrupted or foreign file raises
:class:`StoreError` naming it and is never overwritten.
"""

from __future__ import annotations

import csv
import json
import sqlite3
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aerohandling.core.files import atomic_write

SCHEMA_VERSION = 1
_SCHEMA = """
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
"""
KEY_FIELDS = ("campaign", "configuration", "driver", "scenario", "seed", "code_version")


class StoreError(RuntimeError):
    """The results store is corrupted, foreign or from an incompatible schema."""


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
            if existed:
                self._check()
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA foreign_keys=ON")
            with self.conn:
                self.conn.executescript(_SCHEMA)
                self.conn.execute(
                    "INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)",
                    (str(SCHEMA_VERSION),),
                )
        except sqlite3.DatabaseError as err:
            raise StoreError(
                f"{self.path}: not a readable aerohandling results store ({err}); "
                "it was left untouched — move it away or choose another --out"
            ) from None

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
        """Insert one finished run and its metrics in a single transaction; returns run_id."""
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
        with self.conn:
            self.conn.executemany(
                "INSERT OR REPLACE INTO ratings (run_id, attribute, rating, rater)"
                " VALUES (?, ?, ?, ?)",
                [(run_id, a, float(v), rater) for a, v in ratings.items()],
            )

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
