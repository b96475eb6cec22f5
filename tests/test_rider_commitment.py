"""rider-commit: the actor's hard turns hold their direction (methods/rider/commitment.py)."""

from __future__ import annotations

import torch

from rider_bench.methods.rider import commitment
from rider_bench.methods.rider.behavior import normalise_action
from rider_bench.methods.rider.commitment import RiderCommitPlanner, held_turn
from rider_bench.methods.rider.planner import RiderPlanner
from rider_bench.planner import Action


def test_a_hard_turn_sets_the_direction_and_a_turn_the_other_way_is_mirrored():
    assert held_turn(1.2, 0, hard=True) == (1.2, 1)
    assert held_turn(-1.5, 1, hard=True) == (1.5, 1)
    assert held_turn(-0.3, 1, hard=False) == (0.3, 1)
    assert held_turn(-0.3, 0, hard=False) == (-0.3, 0)  # a gentle turn commits to nothing
    assert held_turn(-1.2, 0, hard=True) == (-1.2, -1)


def test_the_planner_holds_a_direction_for_hold_s_after_the_last_hard_turn(monkeypatch):
    commands = iter([1.2, -1.5, -0.3] + [0.0] * 8 + [-1.2, 1.4])
    monkeypatch.setattr(RiderPlanner, "act", lambda self, obs: Action(0.5, next(commands)))
    planner = RiderCommitPlanner()
    planner.reset(None, 0)  # no task: the model period (1 / 7.5 s) is the control period
    executed = [planner.act(None).omega for _ in range(13)]

    assert executed[:3] == [1.2, 1.5, 0.3]  # committed left: the right turns run left
    # 1.33 s pass from the last hard turn (step 1) to step 11, past the 1-s hold: it commits anew.
    assert 10 * planner._model_dt > commitment.HOLD_S
    assert executed[11:] == [-1.2, -1.4]
    cfg = planner.cfg  # D_v rolls on the executed (mirrored) command
    expected = normalise_action(0.5, -1.4, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)[None]
    assert torch.allclose(planner._last, expected)
