"""rider-commit: the actor's hard turns at a creep hold their direction (methods/rider/commitment.py)."""

from __future__ import annotations

import torch

from rider_bench.methods.rider import commitment
from rider_bench.methods.rider.behavior import normalise_action
from rider_bench.methods.rider.commitment import RiderCommitPlanner, held_turn
from rider_bench.methods.rider.planner import RiderPlanner
from rider_bench.planner import Action


def test_a_hard_turn_sets_the_direction_and_a_turn_the_other_way_is_mirrored():
    assert held_turn(1.2, 0, hard=True) == (1.2, 1, True)
    assert held_turn(-1.5, 1, hard=True) == (1.5, 1, False)  # mirrored: it does not renew the hold
    assert held_turn(1.5, 1, hard=True) == (1.5, 1, True)
    assert held_turn(-0.3, 1, hard=False) == (0.3, 1, False)
    assert held_turn(-0.3, 0, hard=False) == (-0.3, 0, False)  # a gentle turn commits to nothing
    assert held_turn(-1.2, 0, hard=True) == (-1.2, -1, True)


def drive(monkeypatch, commands: list[tuple[float, float]]) -> tuple[RiderCommitPlanner, list[float]]:
    """The executed turns when the actor commands `commands` ((v, omega) per control step)."""
    scripted = iter(commands)
    monkeypatch.setattr(RiderPlanner, "act", lambda self, obs: Action(*next(scripted)))
    planner = RiderCommitPlanner()
    planner.reset(None, 0)  # no task: the model period (1 / 7.5 s) is the control period
    return planner, [planner.act(None).omega for _ in commands]


def test_a_creep_holds_the_direction_for_hold_s_after_its_last_hard_turn_that_way(monkeypatch):
    creep = commitment.SLOW_SPEED / 2
    turns = [1.2, -1.5, -0.3, 0.0, 0.0, 0.0, 0.0, -0.3, -1.2, 1.4]
    planner, executed = drive(monkeypatch, [(creep, w) for w in turns])
    assert 8 * planner._model_dt > commitment.HOLD_S > 7 * planner._model_dt
    # Committed left at step 0: the right turns run left, still at step 7 (0.93 s later).
    assert executed[:3] == [1.2, 1.5, 0.3]
    assert executed[7] == 0.3
    # Step 8 is 1.07 s after the last left hard turn (step 1's was mirrored, so it renewed
    # nothing), past the 1-s hold: the right turn runs as given and commits right.
    assert executed[8:] == [-1.2, -1.4]
    cfg = planner.cfg  # D_v rolls on the executed (mirrored) command
    expected = normalise_action(creep, -1.4, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)[None]
    assert torch.allclose(planner._last, expected)


def test_hard_is_half_the_turn_limit_not_half_a_radian(monkeypatch):
    creep = commitment.SLOW_SPEED / 2
    w_hard = commitment.HARD_TURN * 2.0  # the shipped limit: 2 rad/s
    planner, executed = drive(monkeypatch, [(creep, 0.8), (creep, -0.8), (creep, w_hard), (creep, -0.8)])
    assert planner.cfg.max_omega == 2.0
    assert executed == [0.8, -0.8, w_hard, 0.8]  # 0.8 rad/s commits to nothing; 1.0 rad/s does


def test_at_speed_the_actors_turns_run_as_they_are_and_the_direction_is_dropped(monkeypatch):
    creep, boundary = commitment.SLOW_SPEED / 2, commitment.SLOW_SPEED
    _, executed = drive(monkeypatch, [(creep, 1.2), (boundary, -1.5), (creep, -1.3)])
    assert executed == [1.2, -1.5, -1.3]
