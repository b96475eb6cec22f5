"""rider-shield: the actor, overruled only where its own rehearsal foresees a failure
(methods/rider/shield.py)."""

from __future__ import annotations

from types import SimpleNamespace

import torch
from test_rider_selection import CFG, WallAhead, zero_critic

from rider_bench.methods.rider import shield
from rider_bench.methods.rider.shield import SHIELD_RISK, RiderShieldPlanner


class FullSpeedActor:
    """An actor that always drives straight on at full speed, whatever it sees."""

    def mode(self, z, goal):
        return torch.tensor([1.0, 0.0]).expand(*z.shape[:-1], 2)


def shield_on_toy_model() -> RiderShieldPlanner:
    planner = RiderShieldPlanner()
    planner.nets = SimpleNamespace(model=WallAhead(CFG), actor=FullSpeedActor(), critic=zero_critic, cfg=CFG,
                                   ensemble=False)
    planner.cfg, planner._model_dt = CFG, 1.0 / CFG.model_hz
    planner.reset(None, 0)
    planner._waypoint = torch.tensor([[30.0, 0.0]])
    return planner


FRAME = object()  # the shield plans only when a frame has arrived; what the frame held is in _z


def test_on_open_ground_the_actor_drives_and_the_shield_stays_out():
    planner = shield_on_toy_model()
    planner._z = torch.tensor([[100.0, 0.0, 0.0, 0.0]])  # the wall 100 m away
    action = planner._normalised_action(FRAME)
    assert action.tolist() == [[1.0, 0.0]]
    assert planner.last_risk is not None and planner.last_risk < SHIELD_RISK and planner.overrides == 0


def test_two_metres_from_a_wall_the_shield_overrules_full_speed_with_the_best_scored_plan():
    planner = shield_on_toy_model()
    planner._z = torch.tensor([[2.0, 0.0, 0.0, 0.0]])  # full speed for 2 s hits it
    action = planner._normalised_action(FRAME)
    assert planner.last_risk > SHIELD_RISK and planner.overrides == 1
    best = int(torch.argmax(planner.last_scores))
    assert best != 0 and action.tolist() == [planner._commands[best].tolist()]
    assert float(action[0, 0]) < 1.0  # not full speed on: it brakes
    # between frames the override holds; the actor's command does not come back in
    assert planner._normalised_action(None).tolist() == action.tolist()


def test_a_committed_override_runs_its_whole_hold_even_when_the_danger_has_gone(monkeypatch):
    monkeypatch.setattr(shield, "SHIELD_COMMIT", True)
    planner = shield_on_toy_model()
    planner._z = torch.tensor([[2.0, 0.0, 0.0, 0.0]])
    action = planner._normalised_action(FRAME)
    planner._z = torch.tensor([[100.0, 0.0, 0.0, 0.0]])  # the next frames: open ground
    hold = int(planner._plan[1])  # model steps; without a task each call is one model step
    later = [planner._normalised_action(FRAME).tolist() for _ in range(hold + 1)]
    assert later[: hold - 1] == [action.tolist()] * (hold - 1) and planner.overrides == 1
    assert later[hold - 1] == [[1.0, 0.0]]  # the hold over, it plans again and the actor drives


def test_without_commitment_the_shield_plans_again_at_the_next_model_step(monkeypatch):
    monkeypatch.setattr(shield, "SHIELD_COMMIT", False)
    planner = shield_on_toy_model()
    planner._z = torch.tensor([[2.0, 0.0, 0.0, 0.0]])
    assert planner._normalised_action(FRAME).tolist() != [[1.0, 0.0]]
    planner._z = torch.tensor([[100.0, 0.0, 0.0, 0.0]])
    assert planner._normalised_action(FRAME).tolist() == [[1.0, 0.0]] and planner.overrides == 1


def test_at_15_hz_control_the_shield_plans_once_per_model_step():
    planner = shield_on_toy_model()
    planner._task = SimpleNamespace(control_dt=1.0 / 15.0)  # two control ticks per 7.5-Hz model step
    planner._z = torch.tensor([[100.0, 0.0, 0.0, 0.0]])
    plans = []
    for _ in range(6):
        planner.last_scores = None
        planner._normalised_action(FRAME)
        plans.append(planner.last_scores is not None)
    assert plans == [True, False, True, False, True, False]


def test_a_risky_actor_plan_that_still_scores_best_keeps_the_actor(monkeypatch):
    planner = shield_on_toy_model()
    planner._z = torch.tensor([[100.0, 0.0, 0.0, 0.0]])
    scores = torch.zeros(len(planner._commands))
    scores[0] = 1.0  # the actor's own plan best, though the rehearsal calls it risky
    monkeypatch.setattr(planner, "_plan_scores", lambda: (scores, 0.9))
    assert planner._normalised_action(FRAME).tolist() == [[1.0, 0.0]] and planner.overrides == 0
    scores[0], scores[3] = 0.0, 1.0  # another plan best: it runs
    assert planner._normalised_action(FRAME).tolist() == [planner._commands[3].tolist()]


def test_the_shield_threshold_is_part_of_the_trial_key():
    config = RiderShieldPlanner().config()
    assert config["shield"] == {"risk": SHIELD_RISK, "commit": shield.SHIELD_COMMIT} and "selection" in config


def test_rider_shield_drives_a_short_trial_from_the_shipped_checkpoint():
    from rider_bench.sim.episode import run_trial
    from rider_bench.trial import EpisodeConfig
    from rider_bench.worlds.testing import flat_world

    planner = RiderShieldPlanner()
    result = run_trial(flat_world(route_length=8.0), planner, EpisodeConfig(max_time=3.0), seed=0)
    assert result.reason not in ("planner_error", "planner_timeout"), result.error
    assert result.n_acts >= int(result.time * 15) - 1
    assert planner.last_risk is not None and 0.0 <= planner.last_risk <= 1.0
