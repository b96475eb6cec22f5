"""Figures are written, non-empty PNGs of the expected pixel size; bad logs are user errors."""

import numpy as np
import pandas as pd
import pytest
from matplotlib import image as mpimg
from trial_rows import trial_row, trials_frame

from rider_bench import plots
from rider_bench.errors import UserError
from rider_bench.metrics import summarize
from rider_bench.worlds.world import Obstacle, TerrainClass, World


def _png_shape(path):
    assert path.is_file() and path.stat().st_size > 5000
    return mpimg.imread(path).shape[:2]  # rows, cols


def _pixels(size):
    return (int(size[1] * plots.DPI), int(size[0] * plots.DPI))


def _tiny_world() -> World:
    heights = np.zeros((40, 80), dtype=np.float32)
    heights[:, 40:] = np.linspace(0, 1.5, 40, dtype=np.float32)
    terrain = np.zeros((40, 80), dtype=np.uint8)
    terrain[25:, :] = 1
    classes = (TerrainClass("concrete", 1.0, 0.01, (0.6, 0.6, 0.6)),
               TerrainClass("grass", 0.8, 0.03, (0.3, 0.6, 0.2)))
    obstacles = (Obstacle("tree", "cylinder", 20.0, 0.5, 0.0, (0.3, 0.3, 4.0), (0.4, 0.3, 0.1)),
                 Obstacle("house", "box", 30.0, 6.0, 0.2, (6.0, 5.0, 4.0), (0.7, 0.5, 0.4), coarse=True))
    route = np.array([[0.0, 0.0], [20.0, 0.0], [38.0, 2.0]])
    return World("tiny", "eval", 0, 0.5, (-2.0, -10.0), heights, terrain, classes, obstacles, route, 0.0)


def test_trajectories_png(tmp_path):
    rows = [trial_row("rider", path=[[0, 0], [10, 0.5], [20, 1.0], [38, 2.0]], trial_index=0),
            trial_row("tral", "collision", path=[[0, 0], [10, 0.2], [19.6, 0.5]], trial_index=0),
            trial_row("mppi-s", "stuck", path=[[0, 0], [5, -1]], trial_index=0)]
    out = plots.plot_trajectories(_tiny_world(), trials_frame(rows), tmp_path / "fig" / "traj.png")
    assert _png_shape(out) == _pixels(plots.TRAJECTORY_SIZE)


def _training_log(n: int = 300) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    episode = np.arange(n)
    return pd.DataFrame({
        "episode": episode, "episode_reward": np.log1p(episode) + rng.normal(size=n),
        "critic_value": np.log1p(episode), "critic_loss": 1 / (1 + episode) + 0.01 * rng.random(n),
        "kl_loss": np.exp(-episode / 100), "actor_loss": rng.normal(size=n),
        "curriculum_stage": np.repeat([0, 1, 2], n // 3),
    })


def test_training_png(tmp_path):
    log = tmp_path / "log.csv"
    _training_log().to_csv(log, index=False)
    out = plots.plot_training(log, tmp_path / "fig3.png")
    assert _png_shape(out) == _pixels(plots.TRAINING_SIZE)


def test_training_log_mistakes_are_one_line_user_errors(tmp_path):
    with pytest.raises(UserError, match="not found"):
        plots.plot_training(tmp_path / "missing.csv", tmp_path / "x.png")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(UserError, match="needs columns episode"):
        plots.plot_training(bad, tmp_path / "x.png")


def test_curriculum_shifts_from_stage_or_weights():
    assert plots.curriculum_shifts(_training_log(9)) == [3.0, 6.0]
    weights = pd.DataFrame({"episode": [0, 1, 2, 3], "lambda_1": [0.1, 0.1, 0.1, 0.4],
                            "lambda_2": [0.7, 0.4, 0.4, 0.2], "lambda_3": [0.2, 0.5, 0.5, 0.4]})
    assert plots.curriculum_shifts(weights) == [1.0, 3.0]
    assert plots.curriculum_shifts(weights.drop(columns="lambda_3")) == []


def test_smoothing_is_a_centred_rolling_mean():
    values = pd.Series([0.0, 0.0, 3.0, 0.0, 0.0])
    assert list(plots.smooth(values, window=3)) == pytest.approx([0.0, 1.0, 1.0, 1.0, 0.0])


def test_obs_rate_png(tmp_path):
    rows = []
    for planner in ("rider", "mppi-s"):
        for obs, ctrl in ((15, 15), (8, 45)):
            rows += [trial_row(planner, "goal" if i else "stuck", 100 + i, 50 + i, obs_hz=obs,
                               control_hz=ctrl, act_ms_none_p50=0.5, trial_index=i) for i in range(3)]
    summary = summarize(trials_frame(rows), by=("planner", "obs_hz", "control_hz"))
    out = plots.plot_obs_rate(summary, tmp_path / "obs.png", title="test")
    assert _png_shape(out) == _pixels(plots.OBS_RATE_SIZE)
