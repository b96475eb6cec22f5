"""Hand-built rows shaped like ``Store.trials()``, so analysis tests never need the simulator."""

from __future__ import annotations

import json

import pandas as pd


def trial_row(
    planner: str,
    reason: str = "goal",
    distance: float = 100.0,
    time: float = 50.0,
    world: str = "urban",
    trial_index: int = 0,
    obs_hz: float = 15.0,
    control_hz: float = 15.0,
    route_length: float = 450.0,
    config_hash: str = "cfg",
    checkpoint_sha: str = "",
    started_at: str = "2026-12-13T13:00:00",
    path: list[list[float]] | None = None,
    act_ms_frame_p50: float = 4.0,
    act_ms_none_p50: float = float("nan"),
    act_ms_frame_p95: float | None = None,  # None: as the median
    act_ms_none_p95: float | None = None,
    n_frames: int | None = None,
) -> dict[str, object]:
    n_acts = int(round(time * control_hz))
    return {
        "world": world, "section": "eval", "planner": planner, "config_hash": config_hash,
        "checkpoint_sha": checkpoint_sha, "trial_index": trial_index, "seed": trial_index,
        "obs_hz": obs_hz, "control_hz": control_hz, "route_length": route_length,
        "outcome": "success" if reason == "goal" else "failure", "reason": reason,
        "distance": distance, "time": time, "n_acts": n_acts,
        "n_frames": n_frames if n_frames is not None else int(round(time * obs_hz)),
        "n_clamped": 0, "achieved_control_hz": n_acts / time if time else 0.0,
        "act_ms_frame_p50": act_ms_frame_p50, "act_ms_none_p50": act_ms_none_p50,
        "act_ms_frame_p95": act_ms_frame_p50 if act_ms_frame_p95 is None else act_ms_frame_p95,
        "act_ms_none_p95": act_ms_none_p50 if act_ms_none_p95 is None else act_ms_none_p95,
        "wall_time": 10.0, "error": None,
        "path": json.dumps(path if path is not None else [[0.0, 0.0], [distance, 0.0]]),
        "code_version": "test", "host": "test", "started_at": started_at,
    }


def trials_frame(rows: list[dict[str, object]]) -> pd.DataFrame:
    return pd.DataFrame(rows)


def paper_like_urban() -> pd.DataFrame:
    """Five trials per planner: rider 4 successes, mppi-s 1, tral none."""
    rows = []
    for i, (d, t) in enumerate([(560.0, 270.0), (570.0, 280.0), (580.0, 275.0), (566.0, 268.0)]):
        rows.append(trial_row("rider", "goal", d, t, trial_index=i))
    rows.append(trial_row("rider", "collision", 200.0, 90.0, trial_index=4))
    rows.append(trial_row("mppi-s", "goal", 581.87, 329.24, trial_index=0))
    for i, reason in enumerate(["stuck", "stuck", "collision", "timeout"], start=1):
        rows.append(trial_row("mppi-s", reason, 100.0 + i, 60.0 + i, trial_index=i))
    for i in range(5):
        rows.append(trial_row("tral", "collision" if i < 3 else "flip", 50.0, 30.0, trial_index=i))
    return trials_frame(rows)


def write_old_store(path, version: int, columns: list[str], key_columns: list[str], row: dict) -> None:
    """A trials table as an older schema (`version`) wrote it, with one row: what the store's
    migration tests open. `columns` are that schema's, `key_columns` its UNIQUE key."""
    import sqlite3

    with sqlite3.connect(path) as conn:
        conn.execute(f"CREATE TABLE trials (id INTEGER PRIMARY KEY, {', '.join(columns)}, "
                     f"UNIQUE ({', '.join(key_columns)}))")
        conn.execute("CREATE TABLE meta (name TEXT PRIMARY KEY, value TEXT)")
        conn.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(version),))
        conn.execute(f"INSERT INTO trials ({', '.join(row)}) VALUES ({', '.join('?' * len(row))})",
                     list(row.values()))
