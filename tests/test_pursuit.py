"""Pure pursuit on hand-made observations, and the latency measurement on the same frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rider_bench.latency import measure_planner
from rider_bench.methods.pursuit import PurePursuitPlanner
from rider_bench.planner import Observation, RobotState, Task

TASK = Task("test", "eval", waypoints=np.array([[10.0, 0.0], [10.0, 10.0]]), start_pose=np.zeros(3))


def frame(x: float, y: float, yaw: float = 0.0) -> Observation:
    z = np.zeros(3)
    state = RobotState(np.array([x, y, 0.0]), np.array([0.0, 0.0, yaw]), z, z, z)
    return Observation(0.0, np.zeros((1,)), np.zeros((1,)), np.zeros((1,)), np.zeros((1,)), np.zeros((1,)),
                       state, np.zeros(2), np.zeros(2))


def planner() -> PurePursuitPlanner:
    p = PurePursuitPlanner()
    p.reset(TASK, 0)
    return p


def test_steers_back_towards_the_route():
    assert planner().act(frame(2.0, 1.0)).omega < 0  # left of the route: turn right
    assert planner().act(frame(2.0, -1.0)).omega > 0


def test_slower_in_turns_and_holds_without_a_frame():
    p = planner()
    straight = p.act(frame(2.0, 0.0))
    assert p.act(None) == straight  # no frame: hold the command
    corner = planner().act(frame(9.0, 0.0))  # the lookahead point is round the corner
    assert 0 < corner.v < straight.v
    assert corner.omega > 0


def test_turns_in_place_when_the_route_is_behind():
    action = planner().act(frame(2.0, 0.0, yaw=math.pi))
    assert abs(action.omega) == pytest.approx(TASK.max_omega)
    assert action.v < 0.5


def test_never_asks_beyond_the_limits():
    p = planner()
    for x, y, yaw in [(0, 0, 0), (5, 3, 1), (9.5, 0.2, -2), (10, 9, 1.5)]:
        a = p.act(frame(x, y, yaw))
        assert 0 <= a.v <= TASK.max_speed and abs(a.omega) <= TASK.max_omega


def test_latency_counts_frames_and_none_calls():
    frames = [frame(0.1 * i, 0.0) for i in range(8)]
    result = measure_planner("pursuit", TASK, frames, none_per_frame=2, warmup=3)
    assert result.error is None
    assert (result.frames, result.nones) == (5, 10)
    assert result.ms_frame_p50 > 0 and result.hz_frame > 0
    # weights that are not the planner's are its error, reported like any other
    wrong = measure_planner("rider", TASK, frames, checkpoint="README.md")
    assert wrong.error is not None and wrong.frames == 0
    broken = measure_planner("faulty_planners:RaiseInAct", TASK, frames)
    assert "boom in act" in broken.error and broken.frames == 0
