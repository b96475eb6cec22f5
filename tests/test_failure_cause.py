"""Failure evidence: what ended a failed trial and where, stored with the trial."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest
from trial_rows import write_old_store

from rider_bench.planner import Action
from rider_bench.sim.episode import run_trial
from rider_bench.sim.failure_cause import ground_feature
from rider_bench.sim.scene import MAX_COMPOUND_SHAPES
from rider_bench.sim.terrain import TerrainGrid
from rider_bench.store import ALL_COLUMNS, SCHEMA_VERSION, Store, TrialKey, TrialProvenance, parse_cause
from rider_bench.trial import FAILURE, SUCCESS, EpisodeConfig, TrialResult
from rider_bench.worlds.testing import CLASS_INDEX, flat_world
from rider_bench.worlds.world import Obstacle

NO_JITTER = EpisodeConfig(start_jitter=0.0, max_time=20.0)
PROVENANCE = TrialProvenance("0.1.0+gabc", "host", "2026-01-01T00:00:00+00:00", 0, "m:C", "{}", "{}")


class Straight:
    name = "straight"

    def reset(self, task, seed):
        pass

    def act(self, obs):
        return Action(2.0, 0.0)


def test_a_collision_names_the_obstacle_hit_among_its_compound_neighbours():
    # More obstacles than one compound body holds, so the body alone does not say which was hit.
    posts = tuple(Obstacle("lamp", "cylinder", 3.0 + 1.5 * k, 6.0, 0.0, (0.12, 0.12, 4.0), (0.2, 0.2, 0.2))
                  for k in range(MAX_COMPOUND_SHAPES + 4))
    fence = Obstacle("fence", "box", 7.0, 0.0, 0.0, (0.1, 3.0, 1.2), (0.5, 0.4, 0.3))
    world = flat_world(20.0, obstacles=posts[:10] + (fence,) + posts[10:])
    result = run_trial(world, Straight(), NO_JITTER, seed=0)
    assert result.reason == "collision"
    assert result.cause == {"kind": "fence", "x": 7.0, "y": 0.0, "obstacle": 10}


def test_driving_into_a_pond_names_the_pond_where_the_robot_went_in():
    world = flat_world(20.0, terrain=lambda x, y: np.where(x > 6.0, CLASS_INDEX["deep_water"], 0))
    result = run_trial(world, Straight(), NO_JITTER, seed=0)
    assert result.reason == "water"
    assert result.cause["kind"] == "pond"
    assert result.cause["x"] == pytest.approx(6.0, abs=0.3)
    assert result.cause["y"] == pytest.approx(0.0, abs=0.1)


def test_success_has_no_cause():
    result = run_trial(flat_world(8.0), Straight(), NO_JITTER, seed=0)
    assert result.reason == "goal" and result.cause is None


@pytest.mark.parametrize(("heights", "terrain", "expected"), [
    (lambda x, y: np.where(np.abs(x - 5.0) < 1.0, -0.8, 0.0), "concrete", "trench"),
    (lambda x, y: np.where(np.abs(x - 5.0) < 1.0, 0.6, 0.0), "concrete", "ridge"),
    (lambda x, y: 0.5 * x, "grass", "slope"),
    (None, "mud", "mud"),
    (lambda x, y: np.full_like(x, -0.3), "shallow_water", "shallow_water"),
])
def test_ground_under_a_stuck_or_flipped_robot_is_named(heights, terrain, expected):
    grid = TerrainGrid(flat_world(10.0, terrain=terrain, heights=heights))
    assert ground_feature(grid, 5.0, 0.0) == expected


def key(index: int = 0) -> TrialKey:
    return TrialKey("marsh", "eval", "mppi-g", "cfg", "none", index, 1000 + index, 15.0, 15.0, 20.0)


def trial(reason: str, cause: dict | None) -> TrialResult:
    outcome = SUCCESS if reason == "goal" else FAILURE
    return TrialResult(outcome, reason, 10.0, 5.0, np.zeros((2, 2)), cause=cause)


def test_the_cause_is_stored_with_the_trial(tmp_path):
    cause = {"kind": "fence", "x": 7.0, "y": 0.0, "obstacle": 10}
    with Store(tmp_path / "r.sqlite") as store:
        store.add(key(0), trial("collision", cause), PROVENANCE)
        store.add(key(1), trial("goal", None), PROVENANCE)
        rows = store.trials()
    assert parse_cause(rows.failure_cause.iloc[0]) == cause
    assert parse_cause(rows.failure_cause.iloc[1]) is None


def test_a_schema_2_store_gains_the_column_and_keeps_its_rows_with_null(tmp_path):
    path = tmp_path / "v2.sqlite"
    # none of these existed then
    v2_columns = [c for c in ALL_COLUMNS if c not in ("failure_cause", "variant", "robot_model")]
    key_columns = v2_columns[:11]
    old_key = list(key(0).__dict__.values())[:11]
    values = {c: None for c in v2_columns} | dict(zip(key_columns, old_key, strict=True))
    values |= {"outcome": "failure", "reason": "stuck", "distance": 5.0, "stored_at": "2026-01-01"}
    write_old_store(path, 2, v2_columns, key_columns, values)
    with Store(path) as store:
        store.add(key(1), trial("water", {"kind": "pond", "x": 1.0, "y": 2.0}), PROVENANCE)
        rows = store.trials()
        assert store.integrity_check() == "ok"
    assert rows.reason.tolist() == ["stuck", "water"]
    assert parse_cause(rows.failure_cause.iloc[0]) is None
    assert json.loads(rows.failure_cause.iloc[1])["kind"] == "pond"
    with sqlite3.connect(path) as conn:
        version = conn.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone()[0]
    assert version == str(SCHEMA_VERSION)  # brought up to date (3 added failure_cause)


def test_trajectory_figure_marks_each_failure_with_its_reason_and_cause(tmp_path, monkeypatch):
    from trial_rows import trial_row, trials_frame

    from rider_bench import plots

    drawn = {}
    monkeypatch.setattr(plots, "_save", lambda fig, out: drawn.setdefault("fig", fig) and out)
    fence = Obstacle("fence", "box", 12.0, 0.0, 0.0, (0.1, 3.0, 1.2), (0.5, 0.4, 0.3))
    world = flat_world(30.0, obstacles=(fence,))
    rows = [trial_row("tral", "collision", path=[[0, 0], [11.2, 0.0]]),
            trial_row("mppi-g", "stuck", path=[[0, 0], [6.0, 1.0]]),
            trial_row("ecgm", "flip", path=[[0, 0], [8.0, -1.0]])]  # an old row: no cause stored
    rows[0]["failure_cause"] = json.dumps({"kind": "fence", "x": 12.0, "y": 0.0, "obstacle": 0})
    rows[1]["failure_cause"] = json.dumps({"kind": "trench", "x": 6.0, "y": 1.0})
    rows[2]["failure_cause"] = None
    plots.plot_trajectories(world, trials_frame(rows), tmp_path / "traj.png")
    ax = drawn["fig"].axes[0]
    assert {"fence", "trench", "flip"} <= {t.get_text() for t in ax.texts}
    reason_key = next(leg for leg in ax.artists + [ax.get_legend()]
                      if hasattr(leg, "get_title") and leg.get_title().get_text() == "failure reason")
    assert [t.get_text() for t in reason_key.get_texts()] == ["collision", "flip", "stuck"]
    markers = {line.get_marker() for line in ax.lines}
    assert {plots.REASON_MARKERS[r] for r in ("collision", "flip", "stuck")} <= markers
