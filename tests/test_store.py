"""The SQLite store: columns, keys, replace-on-force, path round trip, WAL and bad paths."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest
from trial_rows import write_old_store

from rider_bench.errors import UserError
from rider_bench.store import ALL_COLUMNS, SCHEMA_VERSION, Store, TrialKey, TrialProvenance, parse_path
from rider_bench.trial import FAILURE, SUCCESS, TrialResult

INTERFACE_COLUMNS = (
    "world section planner config_hash checkpoint_sha trial_index seed obs_hz control_hz route_length "
    "outcome "
    "reason distance time n_acts n_frames n_clamped achieved_control_hz act_ms_frame_p50 act_ms_none_p50 "
    "wall_time error path code_version host started_at"
).split()


def key(planner: str = "pursuit", index: int = 0, world: str = "urban") -> TrialKey:
    return TrialKey(world, "eval", planner, "cfg", "none", index, 1000 + index, 15.0, 15.0, 20.0)


def result(reason: str = "goal", distance: float = 21.5) -> TrialResult:
    return TrialResult(
        outcome=SUCCESS if reason == "goal" else FAILURE, reason=reason, distance=distance, time=10.0,
        path=np.array([[0.0, 0.0], [1.234, 2.345], [3.0, 4.0]]), n_acts=150, n_frames=50, n_clamped=2,
        act_ms_frame=[1.0, 2.0, 3.0], act_ms_none=[0.1, 0.3], wall_time=1.5,
    )


PROVENANCE = TrialProvenance("0.1.0+gabc", "host", "2026-01-01T00:00:00+00:00", 0, "m:C", "{}", "{}")


def test_rows_have_every_interface_column_and_the_values(tmp_path):
    with Store(tmp_path / "r.sqlite") as store:
        store.add(key(), result(), PROVENANCE)
        store.add(key("mppi-s"), result("collision", 4.0), PROVENANCE)
        df = store.trials()
    assert set(INTERFACE_COLUMNS) <= set(df.columns)
    assert list(df.columns) == list(ALL_COLUMNS)
    row = df[df.planner == "pursuit"].iloc[0]
    assert row.outcome == "success" and row.reason == "goal"
    assert row.distance == pytest.approx(21.5)
    assert row.achieved_control_hz == pytest.approx(15.0)  # 150 acts in 10 s
    assert row.act_ms_frame_p50 == pytest.approx(2.0)
    assert row.act_ms_none_p50 == pytest.approx(0.2)
    assert row.code_version == "0.1.0+gabc"
    assert json.loads(row.path) == [[0.0, 0.0], [1.23, 2.35], [3.0, 4.0]]  # rounded to cm
    assert parse_path(row.path).shape == (3, 2)
    failed = df[df.planner == "mppi-s"].iloc[0]
    assert failed.outcome == "failure" and failed.reason == "collision"


def test_same_key_is_stored_once_and_replaced(tmp_path):
    with Store(tmp_path / "r.sqlite") as store:
        store.add(key(), result(distance=10.0), PROVENANCE)
        store.add(key(), result(distance=12.0), PROVENANCE)  # what --force does
        assert store.count() == 1
        assert store.trials().distance.iloc[0] == pytest.approx(12.0)


def test_stored_keys_and_filters(tmp_path):
    with Store(tmp_path / "r.sqlite") as store:
        store.add(key(index=0), result(), PROVENANCE)
        store.add(key(index=1), result(), PROVENANCE)
        store.add(key(world="marsh"), result(), PROVENANCE)
        wanted = [key(index=i) for i in range(3)]
        assert store.stored_keys(wanted) == {key(index=0), key(index=1)}
        # Any change in the key (here the rate) is a different trial.
        other_rate = TrialKey(*[*key(index=0).__dict__.values()][:7], 8.0, 45.0, 20.0)
        assert store.stored_keys([other_rate]) == set()
        assert len(store.trials(world="urban")) == 2
        assert len(store.trials(planners=["nobody"])) == 0


def test_nan_results_of_killed_trials_are_stored_as_missing(tmp_path):
    crashed = TrialResult(FAILURE, "worker_crash", float("nan"), float("nan"), np.zeros((0, 2)), error="died")
    with Store(tmp_path / "r.sqlite") as store:
        store.add(key(), crashed, PROVENANCE)
        row = store.trials().iloc[0]
    assert row.reason == "worker_crash" and np.isnan(row.distance) and row.error == "died"


def test_wal_mode_and_integrity(tmp_path):
    path = tmp_path / "r.sqlite"
    with Store(path) as store:
        store.add(key(), result(), PROVENANCE)
        assert store.integrity_check() == "ok"
    mode = sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0]
    assert mode == "wal"


@pytest.mark.parametrize("bad", ["missing_dir/r.sqlite", "is_a_dir", "not_sqlite.sqlite"])
def test_bad_paths_are_user_errors(tmp_path, bad):
    (tmp_path / "is_a_dir").mkdir()
    (tmp_path / "not_sqlite.sqlite").write_bytes(b"this is not a database" * 100)
    with pytest.raises(UserError) as info:
        Store(tmp_path / bad)
    assert "\n" not in str(info.value)


def test_a_different_world_hash_is_a_different_trial(tmp_path):
    with Store(tmp_path / "r.sqlite") as store:
        old = key()
        new = TrialKey(**{**old.__dict__, "world_hash": "regenerated"})
        store.add(old, result(), PROVENANCE)
        assert store.stored_keys([old, new]) == {old}


def test_schema_1_store_is_migrated_keeping_its_rows(tmp_path):
    path = tmp_path / "old.sqlite"
    # none of these existed then
    v1_columns = [c for c in ALL_COLUMNS if c not in ("world_hash", "variant", "robot_model")]
    key_columns = v1_columns[:10]
    old_key = dict(zip(key_columns, list(key().__dict__.values())[:10], strict=True))
    values = {c: None for c in v1_columns} | old_key
    values |= {"outcome": "success", "reason": "goal", "distance": 5.0, "stored_at": "2026-01-01"}
    write_old_store(path, 1, v1_columns, key_columns, values)
    with Store(path) as store:
        df = store.trials()
        assert store.integrity_check() == "ok"
        assert store.stored_keys([key()]) == {key()}  # old rows have world_hash ""
    assert len(df) == 1 and df.distance.iloc[0] == 5.0 and df.world_hash.iloc[0] == ""


def test_schema_3_rows_are_rekeyed_to_the_world_digest_where_the_world_still_matches(tmp_path):
    from rider_bench.identity import legacy_world_hash
    from rider_bench.worlds.generate import load_world

    whole, cut = load_world("marsh", "eval"), load_world("marsh", "eval", route_length=60.0)
    path = tmp_path / "v3.sqlite"
    rows = {"whole": (whole.route_length, legacy_world_hash(whole)),
            "cut": (cut.route_length, legacy_world_hash(cut)),
            "changed": (whole.route_length, "0123456789abcdef")}  # a world that no longer generates so
    with Store(path) as store:
        for i, (length, _) in enumerate(rows.values()):
            store.add(TrialKey("marsh", "eval", "pursuit", "cfg", "none", i, i, 15.0, 15.0,
                               round(length, 3), "placeholder"), result(), PROVENANCE)
    with sqlite3.connect(path) as conn:  # make it a schema-3 store, as the old runner wrote it
        for i, (_, old_hash) in enumerate(rows.values()):
            conn.execute("UPDATE trials SET world_hash = ? WHERE trial_index = ?", (old_hash, i))
        conn.execute("UPDATE meta SET value = '3' WHERE name = 'schema_version'")
    with Store(path) as store:
        hashes = store.trials().sort_values("trial_index")["world_hash"].tolist()
        assert store.integrity_check() == "ok"
    assert hashes == [whole.digest(), cut.digest(), "0123456789abcdef"]
    with sqlite3.connect(path) as conn:
        version = conn.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone()
    assert version == (str(SCHEMA_VERSION),)


def test_key_columns_follow_the_trial_key_dataclass():
    from dataclasses import fields

    from rider_bench.identity import KEY_COLUMNS, KEY_TYPES

    assert KEY_COLUMNS == tuple(f.name for f in fields(TrialKey)) == tuple(ALL_COLUMNS[:len(KEY_COLUMNS)])
    assert KEY_TYPES["trial_index"] == "INTEGER NOT NULL" and KEY_TYPES["obs_hz"] == "REAL NOT NULL"
    assert KEY_TYPES["world_hash"] == "TEXT NOT NULL DEFAULT ''"


def test_schema_5_rows_are_the_legacy_robot_and_another_robot_is_another_trial(tmp_path):
    """Schema 6 put the simulated robot into the key: rows stored before it keep their keys as
    the robot they were driven by, and the same trial with another robot model is not stored."""
    from rider_bench.robot_model import LEGACY_ROBOT_MODEL

    path = tmp_path / "v5.sqlite"
    v5_columns = [c for c in ALL_COLUMNS if c != "robot_model"]
    key_columns = v5_columns[:12]
    old = key()
    values = dict(zip(key_columns, list(old.__dict__.values())[:12], strict=True))
    values |= {"outcome": "success", "reason": "goal", "distance": 5.0, "stored_at": "2026-01-01"}
    write_old_store(path, 5, v5_columns, key_columns, values)
    with Store(path) as store:
        assert store.integrity_check() == "ok"
        assert old.robot_model == LEGACY_ROBOT_MODEL and store.stored_keys([old]) == {old}
        other = TrialKey(**{**old.__dict__, "robot_model": "another-robot"})
        assert store.stored_keys([other]) == set()
        assert store.trials()["robot_model"].tolist() == [LEGACY_ROBOT_MODEL]
    with sqlite3.connect(path) as conn:
        assert conn.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone() == \
            (str(SCHEMA_VERSION),)
