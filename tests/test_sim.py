"""Episode loop, robot dynamics and failure checks on hand-built worlds."""

from __future__ import annotations

import math
import time

import numpy as np
import pybullet as p

from rider_bench.planner import Action, Task
from rider_bench.sim.episode import Episode, run_trial
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.testing import CLASS_INDEX, flat_world
from rider_bench.worlds.world import Obstacle

NO_JITTER = EpisodeConfig(start_jitter=0.0)


class ConstantPlanner:
    name = "constant"

    def __init__(self, v: float = 2.5, omega: float = 0.0) -> None:
        self.v, self.omega = v, omega
        self.frames = 0
        self.blind = 0

    def reset(self, task: Task, seed: int) -> None:
        self.task = task

    def act(self, obs):
        if obs is None:
            self.blind += 1
        else:
            self.frames += 1
        return Action(self.v, self.omega)


def wall(x: float) -> Obstacle:
    return Obstacle("wall", "box", x, 0.0, 0.0, (0.3, 8.0, 1.5), (0.6, 0.6, 0.6))


def test_straight_drive_reaches_goal():
    world = flat_world(route_length=12.0)
    result = run_trial(world, ConstantPlanner(), NO_JITTER, seed=0)
    assert result.reason == "goal" and result.success
    # 10 m to the goal circle at 2.5 m/s plus acceleration: a few seconds, distance about 10 m.
    assert 3.5 < result.time < 6.0
    assert 9.5 < result.distance < 11.0
    assert result.path.shape[1] == 2 and result.path[-1, 0] > 9.5
    assert result.n_acts == len(result.act_ms_frame) + len(result.act_ms_none)
    assert result.n_frames >= len(result.act_ms_frame)


def test_wall_ahead_is_a_collision():
    world = flat_world(route_length=20.0, obstacles=(wall(6.0),))
    result = run_trial(world, ConstantPlanner(), NO_JITTER, seed=0)
    assert result.reason == "collision" and not result.success
    assert 4.5 < result.path[-1, 0] < 6.0  # stopped at the wall's face, robot half-length 0.75 m


def test_tipped_robot_is_a_flip():
    ep = Episode(flat_world(20.0), NO_JITTER, seed=0)
    ep.reset()
    body = ep.robot.body
    pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=ep.client)
    p.resetBasePositionAndOrientation(body, [pos[0], pos[1], 1.0], p.getQuaternionFromEuler([1.3, 0, 0]),
                                      physicsClientId=ep.client)
    out = ep.step(Action(0.0, 0.0))
    assert out.done and out.reason == "flip"
    assert ep.result().reason == "flip"
    ep.close()


def test_parked_robot_is_stuck_after_the_window():
    cfg = EpisodeConfig(start_jitter=0.0, stuck_window=4.0)
    result = run_trial(flat_world(20.0), ConstantPlanner(v=0.0), cfg, seed=0)
    assert result.reason == "stuck"
    assert 4.0 <= result.time < 4.5


def test_driving_into_deep_water_fails_with_water():
    deep = CLASS_INDEX["deep_water"]
    world = flat_world(20.0, terrain=lambda x, y: np.where(x > 5.0, deep, CLASS_INDEX["concrete"]))
    result = run_trial(world, ConstantPlanner(), NO_JITTER, seed=0)
    assert result.reason == "water"
    assert 4.8 < result.path[-1, 0] < 6.0


def _speed_after(terrain: str, seconds: float = 3.0) -> float:
    with Episode(flat_world(30.0, terrain=terrain), NO_JITTER, seed=0) as ep:
        ep.reset()
        for _ in range(int(seconds * 15)):
            out = ep.step(Action(3.0, 0.0))
        x0 = out.privileged.pose[0]
        for _ in range(15):
            out = ep.step(Action(3.0, 0.0))
        return float(out.privileged.pose[0] - x0)


def test_mud_is_slower_than_concrete_at_equal_command():
    concrete, mud = _speed_after("concrete"), _speed_after("mud")
    assert concrete > 2.85  # the 3 m/s command is nearly met on concrete
    assert mud < 0.9 * concrete
    # Mud drags but does not bog the robot down on flat ground (a spurious contact drag from
    # the heightfield's triangle edges once cut this to ~0.7 m/s).
    assert mud > 1.8


def test_the_robot_model_name_matches_its_parameters():
    """The robot model's name is part of every trial's key: changing the base's dynamics without a
    new name would mix trials of two robots in the store (robot_model.py)."""
    from rider_bench.robot_model import ROBOT_MODEL, ROBOT_MODEL_DIGESTS
    from rider_bench.sim.robot import robot_parameters_digest

    assert ROBOT_MODEL_DIGESTS.get(ROBOT_MODEL) == robot_parameters_digest(), (
        "the robot's parameters changed: register them under a new ROBOT_MODEL name in "
        "rider_bench/robot_model.py, so trials of the old robot are set aside")


def _straight_then_turn(world, v: float, omega: float, straight_steps: int, turn_steps: int):
    """(radians turned, final speed) after driving (v, 0) then (v, omega) at 15 Hz."""
    with Episode(world, NO_JITTER, seed=0) as ep:
        ep.reset()
        for _ in range(straight_steps):
            out = ep.step(Action(v, 0.0))
        yaw0 = out.privileged.pose[2]
        for _ in range(turn_steps):
            out = ep.step(Action(v, omega))
    return math.remainder(out.privileged.pose[2] - yaw0, 2 * math.pi), out.privileged.speed


def test_turn_command_turns_the_robot():
    turned, _ = _straight_then_turn(flat_world(30.0), 1.0, 0.6, straight_steps=15, turn_steps=30)
    assert 0.6 < turned < 1.8  # commanded 1.2 rad over 2 s


def test_the_robot_turns_while_driving_fast():
    """warthog-1's motors lost their torque at 3.6 m/s, so at 2-3 m/s the outer wheels could not
    drive a turn and a 1 rad/s command gave under 0.2 rad/s (docs/simulation.md); on warthog-1
    this drive turned 0.31 rad and ended at 1.81 m/s."""
    turned, speed = _straight_then_turn(flat_world(60.0, width=60.0), 2.5, 1.0,
                                        straight_steps=45, turn_steps=15)
    assert turned > 0.8  # commanded 1 rad over 1 s (measured about 1.1 rad/s once turning)
    assert speed > 2.0  # and it keeps its speed doing so


def test_control_and_observation_rates():
    cfg = EpisodeConfig(start_jitter=0.0, control_hz=45.0, obs_hz=15.0)
    with Episode(flat_world(30.0), cfg, seed=0) as ep:
        ep.reset()
        frames = 1  # reset() returns the first frame
        for _ in range(90):
            out = ep.step(Action(1.0, 0.0))
            frames += out.obs is not None
        assert abs(ep.time - 2.0) <= 1.0 / 240 + 1e-9  # 240/45 is not integral; time stays exact
        assert frames == 31  # 15 Hz over 2 s, plus the frame at t = 0
        assert ep.result().n_acts == 90


def test_planner_errors_end_the_trial_not_the_run():
    class Raises(ConstantPlanner):
        def act(self, obs):
            raise RuntimeError("boom")

    class NaN(ConstantPlanner):
        def act(self, obs):
            return Action(float("nan"), 0.0)

    class Slow(ConstantPlanner):
        def act(self, obs):
            time.sleep(0.05)
            return Action(1.0, 0.0)

    world = flat_world(12.0)
    r = run_trial(world, Raises(), NO_JITTER, seed=0)
    assert r.reason == "planner_error" and "boom" in r.error
    r = run_trial(world, NaN(), NO_JITTER, seed=0)
    assert r.reason == "planner_error" and "non-finite" in r.error
    r = run_trial(world, Slow(), EpisodeConfig(start_jitter=0.0, act_timeout_s=0.01), seed=0)
    assert r.reason == "planner_timeout"


def test_same_seed_same_trial_and_jitter_moves_the_start():
    world = flat_world(7.0)
    a = run_trial(world, ConstantPlanner(), EpisodeConfig(), seed=3)
    b = run_trial(world, ConstantPlanner(), EpisodeConfig(), seed=3)
    c = run_trial(world, ConstantPlanner(), EpisodeConfig(), seed=4)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.time == b.time
    assert not np.allclose(a.path[0], c.path[0])


def test_privileged_sees_an_obstacle_ahead_in_sector_zero():
    lamp = Obstacle("lamp", "cylinder", 5.0, 0.0, 0.0, (0.15, 0.15, 4.0), (0.3, 0.3, 0.3))
    with Episode(flat_world(20.0, obstacles=(lamp,)), NO_JITTER, seed=0) as ep:
        ep.reset()
        priv = ep.step(Action(0.0, 0.0)).privileged
    assert int(np.argmin(priv.sector_clearance)) == 0
    assert abs(priv.sector_clearance[0] - (5.0 - priv.pose[0] - 0.15)) < 0.05
    assert priv.obstacle_distances.shape == (1,)
    assert priv.route_remaining > 14.0 and priv.waypoint_index == 1
    assert abs(priv.heading_error) < 0.1


def test_slope_climb_script_shows_the_slip_floor_holding_slow_wheels_back_on_mud():
    """benchmarks/robot_slope_climb.py (docs/simulation.md, "Slow wheels on soft ground"): a slope
    slows the robot, and with the slip ratio's 1 m/s floor a 0.3 m/s command on a mud slope
    reaches less than with a 0.1 m/s floor, where a wheel can slide at full slip."""
    import dataclasses
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from robot_slope_climb import climb_speed
    finally:
        sys.path.pop(0)
    from rider_bench.sim.tyres import TyreParams

    flat = climb_speed("grass", 0.0, 1.0, TyreParams())
    assert 0.9 < flat <= 1.05  # it holds the command on level grass
    floored = climb_speed("mud", 10.0, 0.3, TyreParams())
    assert floored < climb_speed("mud", 0.0, 0.3, TyreParams())
    assert floored < climb_speed("mud", 10.0, 0.3, dataclasses.replace(TyreParams(), low_speed=0.1)) - 0.05
