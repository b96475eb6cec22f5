"""Episode loop, robot dynamics and failure checks on hand-built worlds."""

from __future__ import annotations

from rider_bench.worlds.testing import flat_world

from rider_bench.planner import Action, Task
from rider_bench.sim.episode import run_trial
from rider_bench.trial import EpisodeConfig


class StraightPlanner:
    name = "straight"

    def __init__(self, v: float = 2.5) -> None:
        self.v = v

    def reset(self, task: Task, seed: int) -> None:
        self.task = task

    def act(self, obs):
        return Action(self.v, 0.0)


def test_straight_drive_reaches_goal():
    world = flat_world(route_length=12.0)
    result = run_trial(world, StraightPlanner(), EpisodeConfig(start_jitter=0.0), seed=0)
    assert result.reason == "goal" and result.success
    # 10 m to the goal circle at 2.5 m/s plus acceleration: a few seconds, distance about 10 m.
    assert 3.5 < result.time < 6.0
    assert 9.5 < result.distance < 11.0
    assert result.path.shape[1] == 2 and result.path[-1, 0] > 9.5
    assert result.n_acts == len(result.act_ms_frame) + len(result.act_ms_none)
