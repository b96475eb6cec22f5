"""The results store: one SQLite row per finished trial, keyed so that a rerun skips what is done.

SQLite (stdlib) in WAL mode; every finished trial is written in its own transaction, so a run
killed at any moment keeps every trial it finished and nothing half-written. Only the runner's
parent process writes; tables and plots read through :meth:`Store.trials`.
"""

from __future__ import annotations

import json
import os
import sqlite3
from collections.abc import Iterable
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rider_bench.errors import UserError
from rider_bench.identity import KEY_COLUMNS, KEY_TYPES, TrialKey
from rider_bench.trial import TrialResult

if TYPE_CHECKING:  # pandas is imported when rows are read, so trial workers start fast
    import pandas as pd

DEFAULT_DB = Path("results/rider_bench.sqlite")
# 2: world_hash joined the key (a regenerated world is a different trial);
# 3: failure_cause (what ended a failed trial and where; NULL in older rows);
# 4: world_hash is World.digest(), the digest `rider-bench worlds --json` prints;
# 5: variant joined the key (which generated world of the section; every older row is variant 0);
# 6: robot_model joined the key (which simulated robot; every older row is the one they ran)
SCHEMA_VERSION = 6


@dataclass(frozen=True)
class TrialProvenance:
    """Where and how a trial ran; stored beside the result, not part of the key."""

    code_version: str
    host: str
    started_at: str  # ISO 8601 UTC
    run_seed: int  # the --seed the trial seed was derived from
    planner_target: str  # "module:Class" that was instantiated
    planner_config: str  # JSON of planner.config()
    episode_config: str  # JSON of the EpisodeConfig


# Column name -> SQLite type, in the order Store.trials() returns them.
RESULT_COLUMNS: dict[str, str] = {
    "outcome": "TEXT NOT NULL",
    "reason": "TEXT NOT NULL",
    "distance": "REAL",
    "time": "REAL",
    "n_acts": "INTEGER",
    "n_frames": "INTEGER",
    "n_clamped": "INTEGER",
    "achieved_control_hz": "REAL",
    "act_ms_frame_p50": "REAL",
    "act_ms_none_p50": "REAL",
    "act_ms_frame_p95": "REAL",
    "act_ms_none_p95": "REAL",
    "act_ms_max": "REAL",
    "wall_time": "REAL",
    "error": "TEXT",
    "final_goal_distance": "REAL",
    "path": "TEXT",  # JSON list of [x, y]
    "failure_cause": "TEXT",  # JSON of TrialResult.cause: {"kind", "x", "y"[, "obstacle"]}, or NULL
}
PROVENANCE_COLUMNS = tuple(f.name for f in fields(TrialProvenance))
ALL_COLUMNS = KEY_COLUMNS + tuple(RESULT_COLUMNS) + PROVENANCE_COLUMNS + ("stored_at",)


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _finite_or_none(value: float) -> float | None:
    return float(value) if value is not None and np.isfinite(value) else None


def path_to_json(path: np.ndarray) -> str:
    points = np.asarray(path, dtype=float).reshape(-1, 2)
    return json.dumps(np.round(points, 2).tolist())


def parse_path(text: str | None) -> np.ndarray:
    """The (M, 2) array of a stored `path` cell."""
    if not text:
        return np.zeros((0, 2))
    return np.asarray(json.loads(text), dtype=float).reshape(-1, 2)


def parse_cause(text: str | None) -> dict | None:
    """The dict of a stored `failure_cause` cell (None where the trial has none)."""
    return json.loads(text) if isinstance(text, str) and text else None


def result_row(result: TrialResult) -> dict:
    """A TrialResult as the store's result columns."""
    all_ms = list(result.act_ms_frame) + list(result.act_ms_none)
    return {
        "outcome": result.outcome,
        "reason": result.reason,
        "distance": _finite_or_none(result.distance),
        "time": _finite_or_none(result.time),
        "n_acts": int(result.n_acts),
        "n_frames": int(result.n_frames),
        "n_clamped": int(result.n_clamped),
        "achieved_control_hz": _finite_or_none(result.achieved_control_hz)
        if np.isfinite(result.time) else None,
        "act_ms_frame_p50": _percentile(result.act_ms_frame, 50),
        "act_ms_none_p50": _percentile(result.act_ms_none, 50),
        "act_ms_frame_p95": _percentile(result.act_ms_frame, 95),
        "act_ms_none_p95": _percentile(result.act_ms_none, 95),
        "act_ms_max": max(all_ms) if all_ms else None,
        "wall_time": _finite_or_none(result.wall_time),
        "error": result.error,
        "final_goal_distance": _finite_or_none(result.final_goal_distance),
        "path": path_to_json(result.path),
        "failure_cause": json.dumps(result.cause, sort_keys=True) if result.cause else None,
    }


def rekey_world_hashes(db: sqlite3.Connection) -> int:
    """Schema 3 -> 4, inside the open transaction: rows whose world still generates the bytes their
    old world_hash covers get World.digest() instead; the others keep theirs (a world that changed
    is a different trial, and `run` reruns it). Returns the rows re-keyed.

    The route a row drove is rebuilt from its `route_length`: the whole route, or the first
    metres cut at a multiple of 0.5 m (every integer --route-length, or one moved on by the cut
    rule); other cuts cannot be rebuilt exactly and keep their old hash.
    """
    from rider_bench.identity import legacy_world_hash

    groups = db.execute("SELECT DISTINCT world, section, route_length, world_hash FROM trials "
                        "WHERE world_hash != ''").fetchall()
    rekeyed = 0
    for world, section, route_length, old_hash in groups:
        driven = _world_driven(world, section, float(route_length))
        if driven is None or legacy_world_hash(driven) != old_hash:
            continue
        cursor = db.execute("UPDATE trials SET world_hash = ? WHERE world = ? AND section = ? AND "
                            "route_length = ? AND world_hash = ?",
                            (driven.digest(), world, section, route_length, old_hash))
        rekeyed += cursor.rowcount
    return rekeyed


def _world_driven(world: str, section: str, route_length: float):
    """The world (cut as a run cuts it) that drove `route_length` metres, or None."""
    try:
        from rider_bench.worlds.generate import load_world

        full = load_world(world, section)
    except Exception:  # a spec that no longer loads, a hand-built test world: nothing to compare
        return None
    if abs(full.route_length - route_length) < 1e-3:
        return full
    if route_length < 0.5:
        return None
    cut = full.stretch(0.0, round(route_length * 2.0) / 2.0)
    return cut if abs(cut.route_length - route_length) < 1e-3 else None


class Store:
    """A SQLite file of trial rows. Use as a context manager or call close()."""

    def __init__(self, path: str | Path = DEFAULT_DB) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise UserError(f"--db {self.path} is a directory, expected a .sqlite file path")
        if not self.path.parent.is_dir():
            raise UserError(f"--db directory {self.path.parent} does not exist")
        if not os.access(self.path.parent, os.W_OK):
            raise UserError(f"--db directory {self.path.parent} is not writable")
        try:
            # isolation_level=None: we open and commit transactions explicitly.
            self._db = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._create_schema()
        except sqlite3.DatabaseError as exc:
            raise UserError(f"cannot use database {self.path}: {exc}") from None

    def _create_trials_table(self) -> None:
        columns = [f"{name} {KEY_TYPES[name]}" for name in KEY_COLUMNS]
        columns += [f"{name} {kind}" for name, kind in RESULT_COLUMNS.items()]
        columns += [f"{name} {'INTEGER' if name == 'run_seed' else 'TEXT'}" for name in PROVENANCE_COLUMNS]
        columns += ["stored_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))"]
        self._db.execute(
            "CREATE TABLE IF NOT EXISTS trials (id INTEGER PRIMARY KEY, "
            + ", ".join(columns)
            + f", UNIQUE ({', '.join(KEY_COLUMNS)}))"
        )

    def _create_schema(self) -> None:
        self._db.execute("BEGIN IMMEDIATE")
        self._create_trials_table()
        self._db.execute("CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT)")
        self._db.execute(
            "INSERT OR IGNORE INTO meta (name, value) VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),)
        )
        version = int(self._db.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone()[0])
        if version == 1:
            self._migrate_from_1()
            version = SCHEMA_VERSION
        if version == 2:
            self._migrate_from_2()
            version = 3
        if version == 3:
            rekey_world_hashes(self._db)
            self._set_version(4)
            version = 4
        if version in (4, 5):  # a new key column each: variant, then robot_model
            self._rebuild_keyed_table(f"trials_schema{version}")
            self._set_version(SCHEMA_VERSION)
            version = SCHEMA_VERSION
        self._db.execute("COMMIT")
        if version != SCHEMA_VERSION:
            raise UserError(f"database {self.path} has schema {version}, this code reads {SCHEMA_VERSION}")

    def _migrate_from_1(self) -> None:
        """Schema 1 had no world_hash: keep its rows with world_hash '' (inside the open transaction)."""
        self._rebuild_keyed_table("trials_schema1")
        self._db.execute("UPDATE meta SET value = ? WHERE name = 'schema_version'", (str(SCHEMA_VERSION),))

    def _rebuild_keyed_table(self, old_name: str) -> None:
        """A new key column (schema 1 -> world_hash, 4 -> variant, 5 -> robot_model) must join the
        UNIQUE key, which ALTER TABLE cannot change: copy every row into a table with the current
        key (inside the open transaction); the new columns take their defaults ('', 0 and the
        robot model of the rows stored before it)."""
        self._db.execute(f"ALTER TABLE trials RENAME TO {old_name}")
        self._create_trials_table()
        old = {row[1] for row in self._db.execute(f"PRAGMA table_info({old_name})")}
        shared = ", ".join(c for c in ("id",) + ALL_COLUMNS if c in old)
        self._db.execute(f"INSERT INTO trials ({shared}) SELECT {shared} FROM {old_name}")
        self._db.execute(f"DROP TABLE {old_name}")

    def _migrate_from_2(self) -> None:
        """Schema 2 had no failure_cause: a nullable column, NULL in every old row (inside the open
        transaction)."""
        self._db.execute("ALTER TABLE trials ADD COLUMN failure_cause TEXT")
        self._set_version(3)

    def _set_version(self, version: int) -> None:
        self._db.execute("UPDATE meta SET value = ? WHERE name = 'schema_version'", (str(version),))

    # -- writing ---------------------------------------------------------------------------------
    def add(self, key: TrialKey, result: TrialResult, provenance: TrialProvenance) -> None:
        """Store one finished trial in its own transaction; replaces a row with the same key."""
        row = dict(zip(KEY_COLUMNS, astuple(key), strict=True))
        row.update(result_row(result))
        row.update(zip(PROVENANCE_COLUMNS, astuple(provenance), strict=True))
        names = ", ".join(row)
        marks = ", ".join("?" for _ in row)
        self._db.execute("BEGIN IMMEDIATE")
        try:
            self._db.execute(f"INSERT OR REPLACE INTO trials ({names}) VALUES ({marks})", tuple(row.values()))
            self._db.execute("COMMIT")
        except BaseException:
            self._db.execute("ROLLBACK")
            raise

    # -- reading ---------------------------------------------------------------------------------
    def stored_keys(self, keys: Iterable[TrialKey]) -> set[TrialKey]:
        """Those of `keys` that already have a row."""
        wanted = set(keys)
        if not wanted:
            return set()
        worlds = sorted({k.world for k in wanted})
        marks = ", ".join("?" for _ in worlds)
        rows = self._db.execute(
            f"SELECT {', '.join(KEY_COLUMNS)} FROM trials WHERE world IN ({marks})", worlds
        ).fetchall()
        return wanted & {TrialKey(*row) for row in rows}

    def durations(self, worlds: Iterable[str]) -> list[tuple[str, str, str, float, float, float, float]]:
        """(world, section, planner, obs_hz, control_hz, route_length, wall_time) of every stored
        trial of `worlds` with a measured wall time: what a run orders its trials by."""
        names = sorted(set(worlds))
        if not names:
            return []
        marks = ", ".join("?" for _ in names)
        return self._db.execute(
            "SELECT world, section, planner, obs_hz, control_hz, route_length, wall_time FROM trials "
            f"WHERE world IN ({marks}) AND wall_time IS NOT NULL", names
        ).fetchall()

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM trials").fetchone()[0])

    def trials(
        self,
        world: str | None = None,
        section: str | None = None,
        planners: Iterable[str] | None = None,
    ) -> pd.DataFrame:
        """One row per stored trial (columns: ALL_COLUMNS), ordered by world, planner, trial index."""
        import pandas as pd

        where, params = [], []
        if world is not None:
            where.append("world = ?")
            params.append(world)
        if section is not None:
            where.append("section = ?")
            params.append(section)
        if planners is not None:
            names = list(planners)
            where.append(f"planner IN ({', '.join('?' for _ in names)})")
            params.extend(names)
        sql = f"SELECT {', '.join(ALL_COLUMNS)} FROM trials"
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY world, section, planner, obs_hz, control_hz, variant, trial_index, id"
        rows = self._db.execute(sql, params).fetchall()
        frame = pd.DataFrame(rows, columns=list(ALL_COLUMNS))
        for name in ("distance", "time", "achieved_control_hz", "act_ms_frame_p50", "act_ms_none_p50",
                     "act_ms_frame_p95", "act_ms_none_p95", "act_ms_max", "wall_time", "final_goal_distance",
                     "obs_hz", "control_hz", "route_length"):
            frame[name] = pd.to_numeric(frame[name], errors="coerce").astype(float)
        return frame

    def integrity_check(self) -> str:
        return str(self._db.execute("PRAGMA integrity_check").fetchone()[0])

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
