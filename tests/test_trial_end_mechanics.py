"""benchmarks/trial_end_mechanics.py on hand-built ground: what it reads at the end of a trial."""

import importlib.util
from pathlib import Path

import numpy as np

from rider_bench.methods.pursuit import PurePursuitPlanner
from rider_bench.worlds.testing import flat_world

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "trial_end_mechanics.py"
spec = importlib.util.spec_from_file_location("trial_end_mechanics", SCRIPT)
mechanics = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mechanics)


def _ditch(depth: float, x0: float = 8.0, width: float = 1.5):
    """Heights of a steep-walled ditch across the route from x0 to x0 + width."""
    return lambda x, y: np.where((x >= x0) & (x < x0 + width), -depth, 0.0)


def test_a_deep_ditch_across_the_route_ends_the_trial_with_its_far_wall_ahead_of_the_wheels():
    world = flat_world(route_length=20.0, heights=_ditch(0.7))
    r = mechanics.drive_world(world, PurePursuitPlanner(), seed=0)
    assert r["reason"] in ("stuck", "flip")  # pursuit drives in at 2 m/s and noses over
    assert 7.0 < r["x"] < 10.5  # ended in the ditch, not past it
    assert abs(r["rise_ahead"] - 0.7) < 0.05  # the far wall, seen from the front axle
    assert r["command_v"] > 1.0  # it was driving on, above the slip floor
    assert "0.70 m rise ahead" in mechanics.reading(r)


def test_flat_ground_reaches_the_goal_with_the_body_off_the_ground():
    r = mechanics.drive_world(flat_world(route_length=20.0), PurePursuitPlanner(), seed=0)
    assert r["reason"] == "goal"
    assert r["body_share"] == 0.0 and all(load > 0.0 for load in r["wheel_loads"])
    assert abs(r["pitch_deg"]) < 2.0 and r["rise_ahead"] < 0.05 and abs(r["axle_rise"]) < 0.05


def test_reading_names_each_mechanism_by_its_threshold():
    base = {"body_share": 0.0, "rise_ahead": 0.0, "axle_rise": 0.0, "wheel_loads": [500.0] * 4,
            "command_v": 2.0, "v0": 1.0, "pitch_deg": 5.0, "grip_pitch_deg": 29.0}
    assert mechanics.reading(base) == "none of these"
    assert "high-centred" in mechanics.reading({**base, "body_share": 0.4})
    assert "rise ahead" in mechanics.reading({**base, "rise_ahead": 0.6})
    assert "1 wheel(s) off" in mechanics.reading({**base, "wheel_loads": [500.0, 10.0, 500.0, 500.0]})
    assert "slip floor" in mechanics.reading({**base, "command_v": 0.3})
    assert "pitched 34 deg, past the 29 deg" in mechanics.reading({**base, "pitch_deg": -34.0})
    assert "axles 0.65 m apart" in mechanics.reading({**base, "axle_rise": -0.65})


def test_trial_indices_give_the_episode_seeds_the_protocol_runs():
    from rider_bench.runner import plan_trials
    from rider_bench.trial import EpisodeConfig

    class _Ident:  # the planner identity plan_trials reads
        name = label = "pursuit"
        config_hash = checkpoint_sha = ""

    specs = plan_trials(flat_world(route_length=20.0), "eval", [_Ident()], trials=3, seed=0,
                        config=EpisodeConfig())
    assert mechanics.episode_seeds([0, 1], [0, 1, 2]) == [spec.key.seed for spec in specs]
    assert mechanics.episode_seeds([5, 7], None) == [5, 7]  # --seeds are used as given
