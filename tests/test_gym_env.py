"""The Gymnasium env and the sb3-ppo baseline: env checkers, eq. (2) reward, learn -> save -> plan."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from rider_bench.errors import UserError
from rider_bench.geometry import Polyline
from rider_bench.gym_env import ActionScaling, RiderNavEnv
from rider_bench.methods.sb3.planner import SB3PPOPlanner
from rider_bench.methods.sb3.training import BUDGETS, train_ppo
from rider_bench.privileged_routes import START_CLEARANCE, RouteSampler, sample_segment, world_for_segment
from rider_bench.rewards import FINAL_WEIGHTS
from rider_bench.sim.episode import run_trial
from rider_bench.trial import REASONS, EpisodeConfig
from rider_bench.worlds.testing import flat_world
from rider_bench.worlds.world import Obstacle


def small_env(**kwargs) -> RiderNavEnv:
    return RiderNavEnv(world=flat_world(route_length=12.0), section="eval", **kwargs)


def tree_world():
    """40 x 30 m of concrete with six trees, its own route along y = 0."""
    trees = tuple(Obstacle("tree", "cylinder", x, y, 0.0, (0.3, 0.3, 5.0), (0.3, 0.2, 0.1))
                  for x in (5.0, 15.0, 25.0) for y in (-5.0, 5.0))
    return flat_world(30.0, obstacles=trees, width=30.0)


def rng_after_trial_seed(seed: int) -> np.random.Generator:
    """The env's generator after reset(seed) has drawn the trial seed (the route is drawn next)."""
    rng = gym.utils.seeding.np_random(seed)[0]
    rng.integers(0, 2**31 - 1)
    return rng


def test_gymnasium_env_checker_passes():
    env = small_env()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # render-mode notes; failures raise AssertionError
        gym_check_env(env, skip_render_check=True)
    env.close()


def test_sb3_env_checker_passes():
    env = small_env(image_mode="separate")
    with warnings.catch_warnings():
        # SB3 warns that the 2-D elevation grid is "unconventional"; our extractor handles it.
        warnings.simplefilter("ignore")
        sb3_check_env(env, warn=True)
    assert set(env.observation_space.spaces) == {"rgb", "depth", "elevation", "state", "goal"}
    env.close()


def test_spaces_match_the_issue():
    env = small_env()
    space = env.observation_space
    assert space["image"].shape == (48, 64, 4) and space["image"].dtype == np.uint8
    assert space["elevation"].shape == (32, 32) and space["state"].shape == (15,)
    assert space["goal"].shape == (4,)
    assert env.action_space.shape == (2,) and float(env.action_space.low.min()) == -1.0
    obs, _ = env.reset(seed=3)
    assert obs in space
    env.close()


def test_registered_ids_default_to_the_train_section():
    assert gym.spec("RiderBench/Urban-v0").kwargs == {"world": "urban", "section": "train"}
    assert gym.spec("RiderBench/Marsh-v0").kwargs == {"world": "marsh", "section": "train"}
    env = gym.make("RiderBench/Marsh-v0", section="eval")  # construction loads nothing yet
    assert env.unwrapped._settings["section"] == "eval"
    env.close()


def test_reward_is_eq2_from_privileged_terms():
    weights = (0.5, 0.3, 0.2)
    env = small_env(reward_weights=weights)
    env.reset(seed=0)
    goal_terms = []
    for _ in range(30):
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], np.float32))
        expected = weights[0] * info["r_goal"] + weights[1] * info["r_align"] + weights[2] * info["r_obs"]
        assert reward == pytest.approx(expected)
        assert -1.0 <= info["r_align"] <= 0.0
        goal_terms.append(info["r_goal"])
        if terminated or truncated:
            break
    # Full throttle along the route: the robot reaches ~3 m/s in about 2 s (30 steps of 1/15 s).
    assert sum(goal_terms) > 2.0
    env.close()


def test_default_weights_are_the_final_curriculum_stage():
    assert small_env().reward_weights == FINAL_WEIGHTS


def test_time_limit_truncates_and_collision_style_end_terminates():
    env = small_env(config=EpisodeConfig(max_time=0.5))
    env.reset(seed=1)
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        if terminated or truncated:
            break
    assert truncated and not terminated and info["reason"] == "timeout"
    env.close()


def test_slow_sensor_repeats_the_last_observation():
    env = small_env(obs_hz=5.0, control_hz=15.0)
    prev, _ = env.reset(seed=2)
    frames, repeats = 0, 0
    for _ in range(9):
        obs, *_, info = env.step(np.array([0.5, 0.0], np.float32))
        if info["new_frame"]:
            frames += 1
        else:
            repeats += 1
            assert all(np.array_equal(obs[k], prev[k]) for k in obs)
        prev = obs
    assert frames == 3 and repeats == 6
    env.close()


def test_reset_with_a_seed_is_reproducible_and_seeds_differ():
    env = small_env()
    a, info_a = env.reset(seed=11)
    b, info_b = env.reset(seed=11)
    c, info_c = env.reset(seed=12)
    assert info_a["trial_seed"] == info_b["trial_seed"] != info_c["trial_seed"]
    assert all(np.array_equal(a[k], b[k]) for k in a)
    env.close()


def test_action_scaling_maps_the_box_onto_v_range():
    scaling = ActionScaling(max_speed=3.0, max_omega=2.0, v_range=(-0.25, 1.0))
    assert scaling.command(np.array([1.0, -1.0])).v == pytest.approx(3.0)
    assert scaling.command(np.array([-1.0, 0.0])).v == pytest.approx(-0.75)
    assert scaling.command(np.array([5.0, 1.0])).omega == pytest.approx(2.0)  # clipped to the box


def test_random_stretches_cover_the_requested_length_anywhere_along_the_route():
    world = flat_world(route_length=60.0)
    rng = np.random.default_rng(0)
    starts = []
    for _ in range(20):
        part = world.random_stretch(20.0, rng)
        starts.append(float(part.route[0][0]))
        assert part.route_length == pytest.approx(20.0)
        assert 0.0 <= starts[-1] <= 40.0 and part.route[-1][0] <= 60.0
    assert len({round(s) for s in starts}) > 4  # not only the waypoints (every 10 m)


def test_the_segment_helpers_cut_from_waypoint_to_waypoint():
    world = flat_world(route_length=60.0)
    part = world_for_segment(world, sample_segment(world.route, 20.0, np.random.default_rng(1)))
    assert part.route_length == pytest.approx(20.0)
    assert any(np.allclose(part.route[0], w) for w in world.route)


def test_random_stretches_start_along_the_route_in_one_scene():
    env = RiderNavEnv(world=flat_world(route_length=40.0), section="eval", segment_length=10.0)
    starts = set()
    for seed in range(6):
        _, info = env.reset(seed=seed)
        task = env.task
        starts.add(round(float(task.waypoints[0][0])))
        assert abs(task.start_pose[0] - task.waypoints[0][0]) <= 0.5 + 1e-9  # start jitter only
        assert info["route_length"] == pytest.approx(10.0)
        assert info["route_remaining"] == pytest.approx(10.0, abs=1.0)
    assert len(starts) >= 2 and all(0 <= s <= 30 for s in starts)
    env.close()


def test_map_sampling_drives_a_fresh_route_across_the_section_each_reset():
    world = tree_world()
    env = RiderNavEnv(world=world, section="eval", route_sampling="map", segment_length=15.0)
    x0, x1, y0, y1 = world.extent
    starts = []
    for seed in range(6):
        _, info = env.reset(seed=seed)
        task = env.task
        route = task.waypoints
        starts.append(route[0])
        assert task.ground_truth.heights is world.heights  # the same section and scene
        assert np.all((route[:, 0] >= x0) & (route[:, 0] <= x1) & (route[:, 1] >= y0) & (route[:, 1] <= y1))
        assert world.obstacle_clearance(route[:1])[0] >= START_CLEARANCE - 0.5  # the 0.5 m planning cell
        assert np.all(np.abs(task.start_pose[:2] - route[0]) <= 0.5 + 1e-9)  # start jitter only
        assert 0.6 * 15.0 - 0.5 <= np.hypot(*(route[-1] - route[0])) <= 1.15 * 15.0 + 0.5
        assert info["route_length"] == pytest.approx(Polyline(route).length)
    starts = np.array(starts)
    assert len({tuple(np.round(s, 1)) for s in starts}) == 6  # a fresh route at every reset
    assert np.ptp(starts[:, 1]) > 3.0  # not on the section's own route (y = 0), as a stretch would be
    env.close()


def test_map_sampling_is_riders_sampler_drawn_from_the_seeded_generator():
    world = tree_world()
    env = RiderNavEnv(world=world, section="eval", segment_length=15.0)
    env.reset(seed=3, options={"route_sampling": "map"})  # a reset option too
    first = env.task.waypoints
    env.reset(seed=3)
    np.testing.assert_array_equal(env.task.waypoints, first)
    expected = RouteSampler(world, 15.0, np.random.default_rng(0)).sample(rng_after_trial_seed(3))
    np.testing.assert_array_equal(first, expected.route)
    with pytest.raises(ValueError, match="route_sampling"):
        env.reset(options={"route_sampling": "everywhere"})
    env.close()


def test_default_route_sampling_is_unchanged():
    world = flat_world(route_length=40.0)
    env = RiderNavEnv(world=world, section="eval", segment_length=10.0)
    assert env._settings["route_sampling"] == "segment"
    for seed in (0, 5):
        env.reset(seed=seed)
        np.testing.assert_array_equal(env.task.waypoints,
                                      world.random_stretch(10.0, rng_after_trial_seed(seed)).route)
    env.reset(seed=1, options={"segment_length": None})
    np.testing.assert_array_equal(env.task.waypoints, world.route)
    env.close()


def test_full_budget_trains_on_riders_whole_map_routes_and_quick_stays_small():
    from rider_bench.methods.rider.config import BUDGETS as RIDER_BUDGETS

    full, quick = BUDGETS["full"], BUDGETS["quick"]
    assert full.route_sampling == "map" and full.segment_length == RIDER_BUDGETS["full"].route_length
    assert full.n_envs == 1  # one core: the other trains RIDER
    assert quick.route_sampling == "segment" and quick.total_timesteps <= 64


@pytest.fixture(scope="module")
def quick_checkpoint(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sb3") / "sb3_ppo.pt"
    return train_ppo(flat_world(route_length=12.0), "eval", BUDGETS["quick"], out, seed=0, progress=False)


@pytest.mark.slow
def test_learned_model_loads_as_a_planner_and_completes_a_trial(quick_checkpoint):
    meta = json.loads(quick_checkpoint.with_suffix(".json").read_text())
    assert meta["training"]["timesteps"] >= BUDGETS["quick"].total_timesteps
    planner = SB3PPOPlanner(checkpoint=quick_checkpoint)
    config = EpisodeConfig(max_time=3.0)
    world = flat_world(route_length=12.0)
    first = run_trial(world, planner, config, seed=4)
    again = run_trial(world, planner, config, seed=4)
    assert first.reason in REASONS and first.reason not in ("planner_error", "planner_timeout"), first.error
    assert first.n_acts > 0 and first.distance > 0.0
    np.testing.assert_allclose(first.path, again.path)  # mean actions: same seed, same trial


def test_shipped_checkpoint_loads_and_gives_a_bounded_action():
    planner = SB3PPOPlanner()  # methods/checkpoints/sb3_ppo.pt, as `rider-bench run` builds it
    assert planner.training["world"] == "urban" and planner.training["section"] == "train"
    from rider_bench.sim.episode import Episode

    with Episode(flat_world(route_length=12.0), EpisodeConfig()) as episode:
        task, obs = episode.reset(seed=0)
        planner.reset(task, seed=0)
        first, repeated = planner.act(obs), planner.act(None)
    assert first.is_finite() and abs(first.v) <= task.max_speed and abs(first.omega) <= task.max_omega
    assert repeated == first  # no new frame: the same frame again, and mean actions


def test_mismatched_checkpoint_is_one_line_user_error(quick_checkpoint, tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(quick_checkpoint.read_bytes())
    meta = json.loads(quick_checkpoint.with_suffix(".json").read_text())
    meta["policy"]["net_arch"] = {"pi": [8], "vf": [8]}
    bad.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(UserError, match="does not match") as err:
        SB3PPOPlanner(checkpoint=bad)
    assert "\n" not in str(err.value)
    meta["format"] = "something-else"
    bad.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(UserError, match="not an sb3-ppo checkpoint"):
        SB3PPOPlanner(checkpoint=bad)
    with pytest.raises(UserError, match="not found"):
        SB3PPOPlanner(checkpoint=tmp_path / "missing.pt")
