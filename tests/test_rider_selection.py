"""rider-select: plans picked by rehearsal in the learned model (methods/rider/selection.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
import torch

from rider_bench.methods.rider.behavior import Actor, scale_action
from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.heads import HeadOutputs
from rider_bench.methods.rider.rehearsal import SweptClearance, swept_contact
from rider_bench.methods.rider.selection import HOLDS, candidate_plans, score_plans

# The rehearsal switches off (the continuation head read, no start map), as before they became the
# defaults on 20 Dec; each test turns on the one it measures.
SWITCHES_OFF = {"continuation_head_in_rehearsal": True, "swept_contact_margin": 0.0, "swept_map": "bearing",
                "sweep_head": False}
CFG = RiderConfig(latent_dim=4, actor_hidden=16, critic_hidden=16, **SWITCHES_OFF)


class WallAhead:
    """A known model: z[..., 0] is the gap (m) to a wall across the way; driving forward closes it
    exactly as commanded, turning does not open it; contact (gap under 0.3 m) is certain failure."""

    def __init__(self, cfg: RiderConfig) -> None:
        self.cfg = cfg
        self.heads = self

    def _vw(self, action):
        return scale_action(action, self.cfg.max_speed, self.cfg.max_omega, self.cfg.reverse_fraction)

    def step(self, z, action, generator):
        gap = z[..., 0] - self._vw(action)[..., 0] / self.cfg.model_hz
        return torch.cat([gap[..., None], z[..., 1:]], dim=-1)

    def displacement(self, z, action):
        vw = self._vw(action)
        dt = 1.0 / self.cfg.model_hz
        return torch.stack([vw[..., 0] * dt, torch.zeros_like(vw[..., 0]), vw[..., 1] * dt], dim=-1)

    def reward_heads(self, z, with_clearance=False):  # no clearance head: the margin stays off
        n = z.shape[:-1]
        logit = torch.where(z[..., 0] > 0.3, 20.0, -20.0)
        return HeadOutputs(clearance=torch.zeros(0), obstacle=torch.zeros(n), continuation_logit=logit,
                           speed=torch.zeros(0))

    def time_to_collision(self, z, action):  # the wall z[..., 0] ahead, along the command's arc
        v = self._vw(action)[..., 0].clamp_min(1e-6)
        return (z[..., 0] / v / self.cfg.ttc_cap).clamp(0.0, 1.0)


def zero_critic(z, goal):
    return torch.zeros(z.shape[:-1])


def test_candidates_are_the_actor_then_every_command_for_each_hold():
    commands, holds = candidate_plans()
    assert holds[0] == 0  # plan 0: the actor's own
    moves = (len(commands) - 1) // len(HOLDS)
    assert len(commands) == 1 + moves * len(HOLDS)
    assert set(holds[1:].tolist()) == set(HOLDS)
    assert any(c.tolist() == [-1.0, 0.0] for c in commands[1:])  # standing still is a candidate
    assert commands.abs().max() <= 1.0


def test_the_model_ranks_full_speed_first_on_open_ground_and_below_stopping_before_a_wall():
    torch.manual_seed(0)
    model, actor = WallAhead(CFG), Actor(CFG)
    full = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])  # held for the whole horizon
    holds = torch.tensor([CFG.horizon, CFG.horizon])
    commands = torch.cat([torch.zeros(1, 2), full])
    holds = torch.cat([torch.zeros(1, dtype=torch.long), holds])
    waypoint = torch.tensor([[30.0, 0.0]])

    open_ground = score_plans(model, actor, zero_critic, torch.tensor([[100.0, 0, 0, 0]]), waypoint,
                              commands, holds, CFG)
    assert open_ground[1] > open_ground[2]  # full speed beats standing still
    wall = score_plans(model, actor, zero_critic, torch.tensor([[2.0, 0, 0, 0]]), waypoint,
                       commands, holds, CFG)
    assert wall[2] > wall[1]  # 2 m from a wall, full speed for 2 s is a predicted failure
    assert wall[1] < open_ground[1] - 10  # and it costs the failure penalty


def test_rider_select_drives_a_short_trial_from_the_shipped_checkpoint():
    from rider_bench.methods.rider.selection import RiderSelectPlanner
    from rider_bench.sim.episode import run_trial
    from rider_bench.trial import EpisodeConfig
    from rider_bench.worlds.testing import flat_world

    planner = RiderSelectPlanner()
    result = run_trial(flat_world(route_length=8.0), planner, EpisodeConfig(max_time=3.0), seed=0)
    assert result.reason not in ("planner_error", "planner_timeout"), result.error
    assert result.n_acts >= int(result.time * 15) - 1
    assert planner.last_scores is not None and torch.isfinite(planner.last_scores).all()


def test_the_candidate_set_is_part_of_the_trial_key():
    from rider_bench.methods.rider.planner import RiderPlanner
    from rider_bench.methods.rider.selection import RiderSelectPlanner

    select = RiderSelectPlanner().config()
    assert select["selection"]["holds"] == list(HOLDS) or select["selection"]["holds"] == HOLDS
    assert select["selection"]["route_ahead_m"] == 10.0  # how its plans pass a waypoint is keyed too
    assert {k: v for k, v in select.items() if k != "selection"} == RiderPlanner().config()


class BlindContinuation(WallAhead):
    """The same wall, but the continuation head never predicts a failure (as a head that learned
    only what the collection policies did next): the wall shows in the time to collision alone."""

    def reward_heads(self, z, with_clearance=False):
        out = super().reward_heads(z, with_clearance)
        out.continuation_logit = torch.full_like(out.continuation_logit, 20.0)
        return out


def test_the_arc_time_to_collision_makes_driving_into_a_wall_a_failure_the_continuation_head_misses():
    model, actor = BlindContinuation(CFG), Actor(CFG)
    commands = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])  # full speed, standing still; whole horizon
    holds = torch.tensor([CFG.horizon, CFG.horizon])
    near_wall, waypoint = torch.tensor([[2.0, 0, 0, 0]]), torch.tensor([[30.0, 0.0]])
    with_danger = score_plans(model, actor, zero_critic, near_wall, waypoint, commands, holds, CFG)
    assert with_danger[1] > with_danger[0]  # 2 m from the wall, stopping beats full speed
    off = replace(CFG, arc_danger_time=0.0)
    without = score_plans(model, actor, zero_critic, near_wall, waypoint, commands, holds, off)
    assert without[0] > without[1]  # the continuation head alone sends it on


class FearfulContinuation(WallAhead):
    """The wall far away, but a continuation head that reads failure everywhere (as one whose
    label came from collection policies that often hit something at such a place)."""

    def reward_heads(self, z, with_clearance=False):
        out = super().reward_heads(z, with_clearance)
        out.continuation_logit = torch.full_like(out.continuation_logit, -2.0)
        return out


def test_without_the_continuation_head_in_rehearsals_only_the_arc_danger_fails_a_step():
    model, actor = FearfulContinuation(CFG), Actor(CFG)
    commands = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])
    holds = torch.tensor([CFG.horizon, CFG.horizon])
    open_ground, waypoint = torch.tensor([[40.0, 0, 0, 0]]), torch.tensor([[30.0, 0.0]])
    with_head = score_plans(model, actor, zero_critic, open_ground, waypoint, commands, holds, CFG)
    without_cfg = replace(CFG, continuation_head_in_rehearsal=False)
    without = score_plans(model, actor, zero_critic, open_ground, waypoint, commands, holds, without_cfg)
    # the head's failure costs every command alike, so both lose; without it the full-speed plan
    # earns its progress and nothing fails (the wall is 13 s away, past the arc danger)
    assert with_head[0] < without[0] and with_head[1] < without[1]
    assert without[0] > without[1] > -1e-3
    near_wall = torch.tensor([[2.0, 0, 0, 0]])  # and the arc danger still stops it at a wall
    at_wall = score_plans(model, actor, zero_critic, near_wall, waypoint, commands, holds, without_cfg)
    assert at_wall[1] > at_wall[0]


def test_the_start_frames_clearance_counts_as_contact_once_the_imagined_travel_reaches_it():
    cfg = replace(CFG, swept_contact_margin=0.5)
    free = torch.full((1, 8), cfg.clearance_cap)
    free[0, 0] = 2.0  # something 2 m ahead of the footprint; every other sector free to the cap
    ahead = lambda x: float(swept_contact(free, torch.tensor([[x, 0.0]]), cfg)[0])  # noqa: E731
    assert ahead(0.0) == 0.0 and ahead(1.0) == 0.0  # standing, or 1 m short of the margin
    assert abs(ahead(1.8) - 0.6) < 1e-6 and ahead(2.1) == 1.0
    assert float(swept_contact(free, torch.tensor([[0.0, 3.0]]), cfg)[0]) == 0.0  # left: at the cap
    tight = torch.full((1, 8), 0.1)  # boxed in: standing still is still not a contact
    assert float(swept_contact(tight, torch.zeros(1, 2), cfg)[0]) == 0.0
    # the pose composes each step in the robot frame of that step: 1 m ahead, a quarter turn left,
    # then 1 m "ahead" again lands at (1, 1), in the front-left sector (free to the cap here)
    swept = SweptClearance(free / cfg.clearance_cap, cfg)
    swept.advance(torch.tensor([[1.0, 0.0, math.pi / 2]]))
    assert float(swept.advance(torch.tensor([[1.0, 0.0, 0.0]]))[0]) == 0.0
    assert torch.allclose(swept.pose[0, :2], torch.tensor([1.0, 1.0]), atol=1e-6)


def test_with_the_swept_clearance_a_wall_the_start_frame_saw_stops_a_model_that_forgets_it():
    class Forgetful(BlindContinuation):  # D_v forgets the wall after one step; no TTC head
        def step(self, z, action, generator):
            return torch.cat([torch.full_like(z[..., :1], 40.0), z[..., 1:]], dim=-1)

        def time_to_collision(self, z, action):
            return torch.ones(z.shape[:-1])

        def reward_heads(self, z, with_clearance=False):
            out = super().reward_heads(z, with_clearance)
            out.clearance = (z[..., :1] / self.cfg.clearance_cap).clamp(0, 1).expand(*z.shape[:-1], 8)
            return out

    commands = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])
    holds = torch.tensor([CFG.horizon, CFG.horizon])
    near_wall, waypoint = torch.tensor([[2.0, 0, 0, 0]]), torch.tensor([[30.0, 0.0]])
    off = score_plans(Forgetful(CFG), Actor(CFG), zero_critic, near_wall, waypoint, commands, holds, CFG)
    assert off[0] > off[1]  # nothing in the model remembers the wall: full speed looks best
    cfg = replace(CFG, swept_contact_margin=0.5)
    on = score_plans(Forgetful(cfg), Actor(cfg), zero_critic, near_wall, waypoint, commands, holds, cfg)
    assert on[1] > on[0]


def test_a_held_rollout_reports_where_its_waypoint_ends():
    from rider_bench.methods.rider.rehearsal import held_command_returns
    from rider_bench.rewards import FINAL_WEIGHTS

    model, actor = WallAhead(CFG), Actor(CFG)
    commands = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])  # full speed, standing still; whole horizon
    holds = torch.tensor([CFG.horizon, CFG.horizon])
    end: dict[str, torch.Tensor] = {}
    held_command_returns(model, actor, torch.tensor([[100.0, 0, 0, 0]]).expand(2, -1),
                         torch.tensor([[30.0, 0.0]]).expand(2, -1), commands, holds, FINAL_WEIGHTS, CFG,
                         end=end)
    travelled = CFG.max_speed * CFG.horizon / CFG.model_hz  # straight at full speed for the horizon
    assert end["waypoint"][0].tolist() == pytest.approx([30.0 - travelled, 0.0], abs=1e-4)
    assert end["waypoint"][1].tolist() == pytest.approx([30.0, 0.0], abs=1e-4)


def test_a_plan_through_a_waypoint_scores_above_standing_once_the_route_goes_on_past_it():
    from rider_bench.methods.rider.rehearsal import route_ahead

    model, actor = WallAhead(CFG), Actor(CFG)
    commands = torch.tensor([[0.0, 0.0], [-1.0, 0.0]])  # 1.5 m/s straight, standing; whole horizon
    holds = torch.tensor([CFG.horizon, CFG.horizon])
    waypoint = torch.tensor([[1.2, 0.0]])  # where rider-select stood on the steps model
    open_ground = torch.tensor([[100.0, 0, 0, 0]])
    alone = score_plans(model, actor, zero_critic, open_ground, waypoint, commands, holds, CFG)
    assert alone[1] > alone[0]  # the waypoint alone: passing it loses progress and alignment
    ahead = route_ahead(waypoint, 10.0)
    assert ahead[0].tolist() == pytest.approx([11.2, 0.0])
    on = score_plans(model, actor, zero_critic, open_ground, waypoint, commands, holds, CFG,
                     waypoint_after0=ahead)
    assert on[0] > on[1] + 5  # the route goes on: driving through earns its progress
    assert on[1] == pytest.approx(alone[1])  # a plan that never reaches the waypoint scores as before
    # Passed as the harness passes it, by distance along the route, not only within 0.5 m of it:
    # driving straight by a waypoint 0.8 m to the side counts as reaching it.
    beside = torch.tensor([[1.2, 0.8]])
    by = score_plans(model, actor, zero_critic, open_ground, beside, commands, holds, CFG,
                     waypoint_after0=route_ahead(beside, 10.0))
    assert by[0] > by[1] + 5


class FullSpeedActor:
    """Drives straight at full speed whatever it sees (tanh(3) ~ 0.995 of the range)."""

    def rsample(self, z, goal, generator):
        pre = torch.tensor([3.0, 0.0]).expand(*z.shape[:-1], 2)
        return pre, torch.zeros(z.shape[:-1])


def test_training_rehearsals_go_on_past_a_reached_waypoint_only_with_route_ahead():
    from rider_bench.methods.rider.rehearsal import imagine
    from rider_bench.rewards import FINAL_WEIGHTS

    z0, waypoint = torch.tensor([[100.0, 0, 0, 0]]), torch.tensor([[1.2, 0.0]])
    ends = replace(CFG, route_ahead_m=0.0)
    goes_on = replace(CFG, route_ahead_m=10.0)
    before = imagine(WallAhead(ends), FullSpeedActor(), z0, waypoint, FINAL_WEIGHTS, ends, None)
    after = imagine(WallAhead(goes_on), FullSpeedActor(), z0, waypoint, FINAL_WEIGHTS, goes_on, None)
    travelled = 0.995 * CFG.max_speed * CFG.horizon / CFG.model_hz  # about 6 m
    assert before.goal[-1, 0, 0] == pytest.approx(-1.0)  # the lone waypoint ends up behind
    assert after.goal[-1, 0, 0] == pytest.approx(1.0)  # the route's continuation is still ahead
    distance_left = after.goal[-1, 0, 2] * CFG.goal_feature_range
    assert distance_left == pytest.approx(11.2 - travelled, abs=0.05)
    assert after.reward.sum() > before.reward.sum() + 10  # driving on past it is not punished
    assert torch.equal(after.reward[0], before.reward[0])  # the same until the waypoint is reached
    with pytest.raises(ValueError, match="route_ahead_m"):
        replace(CFG, route_ahead_m=-1.0)


def test_held_rollouts_of_a_route_ahead_model_see_the_route_go_on_as_its_training_did():
    """The diagnostics (stop_diagnosis, the pocket and hazard probes) score held commands with
    `held_command_returns` and no continuation of their own: a checkpoint trained with the route
    going on past the waypoint is scored with it too, and one trained without is not."""
    from rider_bench.methods.rider.rehearsal import held_command_returns, route_ahead
    from rider_bench.rewards import FINAL_WEIGHTS

    commands = torch.tensor([[0.0, 0.0], [-1.0, 0.0]])  # 1.5 m/s straight, standing; whole horizon
    holds = torch.tensor([CFG.horizon, CFG.horizon])
    z0, waypoint = torch.tensor([[100.0, 0, 0, 0]]).expand(2, -1), torch.tensor([[1.2, 0.0]]).expand(2, -1)
    goes_on = replace(CFG, route_ahead_m=10.0)

    def score(cfg, **kwargs):
        return held_command_returns(WallAhead(cfg), Actor(cfg), z0, waypoint, commands, holds, FINAL_WEIGHTS,
                                    cfg, **kwargs)

    explicit = score(goes_on, waypoint_after0=route_ahead(waypoint, 10.0))
    assert torch.allclose(score(goes_on), explicit)  # left out, the trained continuation is used
    assert explicit[0] > explicit[1] + 5  # so driving through the waypoint is not scored as a loss
    lone = score(CFG)
    assert lone[1] > lone[0]  # a model trained on the lone waypoint is scored on it alone


def test_rider_select_scores_its_plans_with_the_route_going_on_past_the_waypoint(monkeypatch):
    from rider_bench.methods.rider import selection
    from rider_bench.methods.rider.rehearsal import route_ahead

    seen = {}

    def spy(*args, **kwargs):
        seen.update(waypoint=args[4], after=kwargs.get("waypoint_after0"))
        return torch.zeros(len(args[5]))

    monkeypatch.setattr(selection, "score_plans", spy)
    planner = selection.RiderSelectPlanner()
    planner._z, planner._waypoint = torch.zeros(1, planner.cfg.latent_dim), torch.tensor([[3.0, 4.0]])
    planner._choose_plan()
    assert seen["after"] is not None
    assert torch.allclose(seen["after"], route_ahead(seen["waypoint"], selection.ROUTE_AHEAD_M))
    assert torch.allclose(seen["after"], torch.tensor([[9.0, 12.0]]))  # 10 m further on, same bearing
