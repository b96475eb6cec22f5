"""Emulated rehearsals (section III-B): imagined rollouts of horizon H inside the latent space,
rewarded by eq. (2) computed from the heads, and the actor-critic losses of eq. (3).

The world model is frozen here (step 2 of the paper's two-step optimisation): only the actor's
and the critic's optimisers step. With `actor_gradient = "reinforce"` (eq. (3) as written)
rollouts run without gradient and the actor learns from its log-probabilities; with "dynamics"
the rollout keeps the graph and the actor follows the lambda-return's gradient through the
frozen model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import torch

from .behavior import Actor, Critic
from .config import RiderConfig
from .features import goal_features
from .free_space import PointMap, edge_travel, fine_sweep_directions
from .heads import FRONT_SECTORS, HeadOutputs
from .world_model import move_waypoint


class ImaginationModel(Protocol):
    """What a rehearsal needs from a world model (the learned one, or a toy in tests)."""

    def step(self, z: torch.Tensor, action: torch.Tensor,
             generator: torch.Generator | None) -> torch.Tensor: ...

    def displacement(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor: ...

    # what eq. (2) reads (and the clearance head when `clearance_contact_margin` needs it)
    def reward_heads(self, z: torch.Tensor, with_clearance: bool = False) -> HeadOutputs: ...

    # (..., ) time to collision along the command's own arc / ttc_cap (read when arc_danger_time > 0)
    def time_to_collision(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor: ...

    # (..., 24) sweep clearance / cap of the start latent (read only with swept_map = "sweeps")
    def sweep_clearance(self, z: torch.Tensor) -> torch.Tensor | None: ...


@dataclass
class Rollout:
    z: torch.Tensor  # (H+1, N, q) imagined latents, z[0] the encoded start
    goal: torch.Tensor  # (H+1, N, 3) goal features
    pre_action: torch.Tensor  # (H, N, 2) pre-tanh actions taken
    reward: torch.Tensor  # (H, N) eq. (2) reward of each step (plus the failure penalty)
    continuation: torch.Tensor  # (H, N) probability that the state after step t is not a failure
    terms: dict[str, torch.Tensor]  # (H, N) each reward term, for logging
    entropy: torch.Tensor  # (H, N) entropy of each step's action distribution (with gradient if kept)


def step_reward(waypoint: torch.Tensor, next_waypoint: torch.Tensor, next_heads: HeadOutputs,
                weights: tuple[float, float, float], cfg: RiderConfig,
                danger: torch.Tensor | None = None) -> tuple[torch.Tensor, dict]:
    """Eq. (2) on imagined quantities. r_goal = d^{t-1} - d^t to the waypoint (floored at the
    switching radius, past which the real route moves on; per second with
    `cfg.goal_reward_per_second`), r_align = max(-1, -|theta|) with theta the waypoint's bearing,
    r_obs from the obstacle head. `danger` (`arc_danger`), when given, is a further P(contact)
    of the step's command, beside the continuation head's."""
    d0 = waypoint.norm(dim=-1).clamp_min(cfg.waypoint_radius)
    d1 = next_waypoint.norm(dim=-1).clamp_min(cfg.waypoint_radius)
    r_goal = (d0 - d1) * (cfg.model_hz if cfg.goal_reward_per_second else 1.0)
    theta = torch.atan2(next_waypoint[..., 1], next_waypoint[..., 0]).abs()
    r_align = torch.clamp(-theta, min=-1.0)
    r_obs = next_heads.obstacle
    terms = {"r_goal": r_goal, "r_align": r_align, "r_obs": r_obs,
             "continuation": survival(next_heads, cfg, danger)}
    parts = weighted_parts(terms, weights, cfg)
    return parts["goal"] + parts["align"] + parts["obstacle"] + parts["failure"], terms


def calibrated_continuation(logit: torch.Tensor, cfg: RiderConfig) -> torch.Tensor:
    """P(no contact within the label's N steps) from the continuation head's logit. The head is
    fitted with failures up-weighted by pos_weight w, which multiplies its failure odds by w;
    undone here (measured: without this the actor learned to stand still, every move looking
    ~20x too risky)."""
    return torch.sigmoid(logit + math.log(cfg.continuation_pos_weight))


def survival(heads: HeadOutputs, cfg: RiderConfig, danger: torch.Tensor | None = None) -> torch.Tensor:
    """P(the state is not a failure) as rehearsals read it: the calibrated continuation head,
    times (1 - the clearance margin's contact) when `clearance_contact_margin` is on, times
    (1 - `danger`), the arc danger of the step's command, when given. Without
    `continuation_head_in_rehearsal` the head is left out (1 in its place)."""
    if cfg.continuation_head_in_rehearsal:
        cont = calibrated_continuation(heads.continuation_logit, cfg)
    else:
        cont = torch.ones_like(heads.continuation_logit)
    if cfg.clearance_contact_margin > 0:
        cont = cont * (1.0 - clearance_contact(heads.clearance, cfg))
    if danger is not None:
        cont = cont * (1.0 - danger)
    return cont


def clearance_contact(clearance: torch.Tensor, cfg: RiderConfig) -> torch.Tensor:
    """(..., 8) clearance head outputs (fractions of the cap) -> (...,) P(contact) read from the
    nearest of the three front sectors: 1 at 0 m, falling linearly to 0 at
    `cfg.clearance_contact_margin` (`config.py` says why)."""
    front = clearance[..., FRONT_SECTORS].amin(dim=-1) * cfg.clearance_cap
    return (1.0 - front / cfg.clearance_contact_margin).clamp(0.0, 1.0)


def arc_danger(model: ImaginationModel, z: torch.Tensor, action: torch.Tensor,
               cfg: RiderConfig) -> torch.Tensor | None:
    """P(contact) of holding `action` from z, read from the predicted time to collision along its
    arc: 1 at 0 s, falling linearly to 0 at `cfg.arc_danger_time`; None when that is 0 (off)."""
    if cfg.arc_danger_time <= 0:
        return None
    seconds = model.time_to_collision(z, action) * cfg.ttc_cap
    return (1.0 - seconds / cfg.arc_danger_time).clamp(0.0, 1.0)


class SweptClearance:
    """The start frame's clearance head read as a map for the whole rehearsal: the footprint's free
    travel toward each of the 8 sectors (sector k centred k x 45 degrees counter-clockwise from
    forward), and the robot's imagined pose in that frame since (from the motion head). Static
    obstacles stay where the start frame saw them, so a rollout that travels a sector's free
    distance has reached what that sector holds, whatever D_v's later latents say (used when
    `swept_contact_margin` > 0; `config.py` says why). How the map is read is `swept_map`: the
    sector of the travel's bearing ("bearing"), the points where the 8 sectors' sweeps together
    can put an obstacle ("points"), or the same from the sweep head's 24 sweeps ("sweeps";
    `free_space.PointMap`)."""

    def __init__(self, clearance: torch.Tensor, cfg: RiderConfig, sweeps: torch.Tensor | None = None) -> None:
        self.free = clearance * cfg.clearance_cap  # (N, 8) metres
        self.pose = clearance.new_zeros(*clearance.shape[:-1], 3)  # (x, y, yaw) in the start frame
        self.cfg = cfg
        self.points = None
        if cfg.swept_map == "points":
            self.points = PointMap.from_sectors(self.free, cfg.clearance_cap)
        elif cfg.swept_map == "sweeps":  # `sweeps` (N, 24), fractions of the cap: the sweep head's
            self.points = PointMap.from_sweeps(sweeps * cfg.clearance_cap, fine_sweep_directions(),
                                               cfg.clearance_cap)

    def advance(self, displacement: torch.Tensor) -> torch.Tensor:
        """Move by one step's (dx, dy, dyaw) in the current robot frame -> (N,) P(contact) after it."""
        self.pose = advance_pose(self.pose, displacement)
        if self.points is None:
            return swept_contact(self.free, self.pose[..., :2], self.cfg)
        return point_contact(self.points, self.pose, self.cfg.swept_contact_margin)


def advance_pose(pose: torch.Tensor, displacement: torch.Tensor) -> torch.Tensor:
    """(..., 3) pose (x, y, yaw) in the start frame, moved by one step's (dx, dy, dyaw) given in
    the pose's own robot frame."""
    x, y, yaw = pose.unbind(-1)
    dx, dy, dyaw = displacement.unbind(-1)
    c, s = torch.cos(yaw), torch.sin(yaw)
    return torch.stack([x + c * dx - s * dy, y + s * dx + c * dy, yaw + dyaw], dim=-1)


def point_contact(points: PointMap, pose: torch.Tensor, margin: float) -> torch.Tensor:
    """(N, 3) pose in the start frame -> (N,) P(contact) with `swept_map = "points"`: 1 where the
    footprint touches a point where the start map puts an obstacle (`free_space.PointMap`), falling
    linearly to 0 at `margin` from it; nothing before the body has moved (standing beside an
    obstacle is not a contact)."""
    return points.contact(pose, margin) * (edge_travel(pose) / margin).clamp(0.0, 1.0)


def swept_contact(free: torch.Tensor, travel: torch.Tensor, cfg: RiderConfig) -> torch.Tensor:
    """(..., 8) free travel per sector (m) and (..., 2) travel from the start (m) -> (...,) P(contact):
    0 until the travel comes within `swept_contact_margin` of its sector's free distance, 1 from
    there on; nothing at the cap (free as far as the label reads) and nothing without travel (the
    factor on distance travelled: standing beside an obstacle is not a contact)."""
    margin = cfg.swept_contact_margin
    dist = travel.norm(dim=-1)
    bearing = torch.atan2(travel[..., 1], travel[..., 0])
    sector = torch.remainder(torch.round(bearing / (math.pi / 4)), 8).long()
    sector_free = free.gather(-1, sector.unsqueeze(-1)).squeeze(-1)
    reached = ((dist - sector_free) / margin + 1.0).clamp(0.0, 1.0) * (dist / margin).clamp(0.0, 1.0)
    return torch.where(sector_free >= 0.999 * cfg.clearance_cap, torch.zeros_like(reached), reached)


def start_map(model: ImaginationModel, z0: torch.Tensor, cfg: RiderConfig) -> SweptClearance | None:
    """The swept-clearance map of a rehearsal starting at z0, or None when `swept_contact_margin` is 0
    (or the model has no clearance head, as toy models in tests)."""
    if cfg.swept_contact_margin <= 0:
        return None
    clearance = model.reward_heads(z0, with_clearance=True).clearance
    if not clearance.numel():
        return None
    sweeps = model.sweep_clearance(z0) if cfg.swept_map == "sweeps" else None
    return SweptClearance(clearance, cfg, sweeps)


def imagined_step(model: ImaginationModel, z: torch.Tensor, waypoint: torch.Tensor, action: torch.Tensor,
                  weights: tuple[float, float, float], cfg: RiderConfig,
                  generator: torch.Generator | None,
                  swept: SweptClearance | None = None, after: torch.Tensor | None = None
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None, torch.Tensor, dict]:
    """One rehearsal step from (z, waypoint) under `action` -> (z', waypoint', after', reward,
    terms): what `imagine` and `held_command_returns` both advance by. `swept`, the rehearsal's
    start map (`start_map`), is advanced too, and its contact joins the arc danger. `after`, the
    route's continuation past the waypoint (`route_ahead`), is moved by the same displacement and
    takes the waypoint's place once it is passed (`pass_waypoint`); None stays None."""
    displacement = model.displacement(z, action)
    next_wp = move_waypoint(waypoint, displacement)
    z_next = model.step(z, action, generator)
    # only the clearance margin reads the clearance head (a third of the heads' cost)
    next_heads = model.reward_heads(z_next, with_clearance=cfg.clearance_contact_margin > 0)
    danger = arc_danger(model, z, action, cfg)
    if swept is not None:
        contact = swept.advance(displacement)
        danger = contact if danger is None else 1.0 - (1.0 - danger) * (1.0 - contact)
    reward, terms = step_reward(waypoint, next_wp, next_heads, weights, cfg, danger)
    if after is not None:
        after = move_waypoint(after, displacement)
        next_wp = pass_waypoint(next_wp, after, cfg)
    return z_next, next_wp, after, reward, terms


def weighted_parts(terms: dict[str, torch.Tensor], weights: tuple[float, float, float],
                   cfg: RiderConfig) -> dict[str, torch.Tensor]:
    """The step reward's summands from `step_reward`'s terms: eq. (2)'s weighted terms ("goal",
    "align", "obstacle") and the expected failure penalty ("failure")."""
    return {"goal": weights[0] * terms["r_goal"], "align": weights[1] * terms["r_align"],
            "obstacle": weights[2] * terms["r_obs"],
            "failure": -failure_cost(weights, cfg) * (1.0 - terms["continuation"])}


def failure_cost(weights: tuple[float, float, float], cfg: RiderConfig) -> float:
    """Reward lost at a predicted failure: `fail_penalty_horizons` horizons of full-speed progress
    at the current goal weight (so the curriculum cannot make failing cheap or standing still
    the best plan), or the fixed `fail_penalty` when that is 0."""
    if cfg.fail_penalty_horizons <= 0:
        return cfg.fail_penalty
    per_step = cfg.max_speed if cfg.goal_reward_per_second else cfg.max_speed / cfg.model_hz
    return cfg.fail_penalty_horizons * weights[0] * per_step * cfg.horizon


def imagine(model: ImaginationModel, actor: Actor, z0: torch.Tensor, waypoint0: torch.Tensor,
            weights: tuple[float, float, float], cfg: RiderConfig,
            generator: torch.Generator | None, differentiable: bool = False) -> Rollout:
    """Roll H steps from encoded start states z0 (N, q) with robot-frame waypoints (N, 2).
    `differentiable` keeps the graph from the actor's reparameterised actions to every reward."""
    with torch.set_grad_enabled(differentiable):
        z, wp, swept = z0, waypoint0, start_map(model, z0, cfg)
        after = trained_continuation(waypoint0, cfg)
        zs, goals, pres, rewards, conts = [z], [goal_features(wp, cfg.goal_feature_range)], [], [], []
        entropies: list[torch.Tensor] = []
        terms: dict[str, list[torch.Tensor]] = {}
        for _ in range(cfg.horizon):
            pre, entropy = actor.rsample(z, goals[-1], generator)
            z_next, next_wp, after, reward, step_terms = imagined_step(model, z, wp, torch.tanh(pre), weights,
                                                                       cfg, generator, swept, after)
            for k, v in step_terms.items():
                terms.setdefault(k, []).append(v)
            pres.append(pre)
            entropies.append(entropy)
            rewards.append(reward)
            conts.append(step_terms["continuation"])
            z, wp = z_next, next_wp
            zs.append(z)
            goals.append(goal_features(wp, cfg.goal_feature_range))
        return Rollout(z=torch.stack(zs), goal=torch.stack(goals), pre_action=torch.stack(pres),
                       reward=torch.stack(rewards), continuation=torch.stack(conts),
                       terms={k: torch.stack(v) for k, v in terms.items()}, entropy=torch.stack(entropies))


@torch.no_grad()
def held_command_returns(model: ImaginationModel, actor: Actor, z0: torch.Tensor, waypoint0: torch.Tensor,
                         commands: torch.Tensor, holds: torch.Tensor, weights: tuple[float, float, float],
                         cfg: RiderConfig, critic: Critic | None = None,
                         continuation_discount: bool = True,
                         breakdown: dict[str, torch.Tensor] | None = None,
                         end: dict[str, torch.Tensor] | None = None,
                         waypoint_after0: torch.Tensor | None = None) -> torch.Tensor:
    """Imagined H-step return from each start z0 (N, q), waypoint0 (N, 2): commands[i] (normalised,
    (N, 2)) held for holds[i] model steps, then the actor's mean. Return = sum_t gamma^t alive_t r_t,
    plus gamma^H alive_H V(z_H, g_H) with a critic; alive_t is the product of the continuation so
    far (a predicted contact ends the return after its penalty), or 1 without
    `continuation_discount`. -> (N,). Used to plan at execution and by the diagnostics.
    `breakdown`, a dict, receives the same discounted sum split by term (N,) each: "goal",
    "align", "obstacle" (eq. (2)'s weighted terms), "failure" (the penalty) and "critic". `end`, a
    dict, receives "waypoint" (N, 2): the goal waypoint in the robot frame where each rollout ends.
    `waypoint_after0` (N, 2), when given, is the waypoint the route continues to: it takes the
    goal's place once the imagined robot has come within the switching radius of the goal,
    measured along the route as the harness measures it (`pass_waypoint`); left out, it is the
    continuation the model's training rehearsals assumed (`trained_continuation`)."""
    return held_command_rollout(model, actor, z0, waypoint0, commands, holds, weights, cfg, critic,
                                continuation_discount, breakdown, end, waypoint_after0)[0]


@torch.no_grad()
def held_command_rollout(model: ImaginationModel, actor: Actor, z0: torch.Tensor, waypoint0: torch.Tensor,
                         commands: torch.Tensor, holds: torch.Tensor, weights: tuple[float, float, float],
                         cfg: RiderConfig, critic: Critic | None = None,
                         continuation_discount: bool = True,
                         breakdown: dict[str, torch.Tensor] | None = None,
                         end: dict[str, torch.Tensor] | None = None,
                         waypoint_after0: torch.Tensor | None = None
                         ) -> tuple[torch.Tensor, torch.Tensor]:
    """`held_command_returns`, and alive_H (N,): the product of every step's survival over the
    horizon, the rehearsal's chance that the plan meets no predicted failure (all ones without
    `continuation_discount`). An arc danger that looks past the step counts one obstacle on several
    steps, so 1 - alive_H reads risk high rather than low."""
    z, wp, swept = z0, waypoint0, start_map(model, z0, cfg)
    # scored as the model was trained: diagnostics of a route-ahead checkpoint see the route go on
    after = trained_continuation(waypoint0, cfg) if waypoint_after0 is None else waypoint_after0
    total, alive = torch.zeros(len(z0)), torch.ones(len(z0))
    for t in range(cfg.horizon):
        goal = goal_features(wp, cfg.goal_feature_range)
        held = (holds > t)[:, None]
        action = commands if bool(held.all()) else torch.where(held, commands, actor.mode(z, goal))
        z_next, next_wp, after, reward, terms = imagined_step(model, z, wp, action, weights, cfg, None, swept,
                                                              after)
        total += alive * cfg.gamma ** t * reward
        if breakdown is not None:
            for name, part in weighted_parts(terms, weights, cfg).items():
                breakdown[name] = breakdown.get(name, 0.0) + alive * cfg.gamma ** t * part
        if continuation_discount:
            alive = alive * terms["continuation"]
        z, wp = z_next, next_wp
    if critic is not None:
        end_value = alive * cfg.gamma ** cfg.horizon * critic(z, goal_features(wp, cfg.goal_feature_range))
        total += end_value
        if breakdown is not None:
            breakdown["critic"] = end_value
    if end is not None:
        end["waypoint"] = wp
    return total, alive


def route_ahead(waypoint: torch.Tensor, metres: float) -> torch.Tensor:
    """(N, 2) the point `metres` beyond each waypoint (N, 2), on the line from the robot through
    it: where a rehearsal assumes the route goes on (`pass_waypoint`), since a planner sees only
    the next waypoint."""
    return waypoint + metres * waypoint / waypoint.norm(dim=-1, keepdim=True).clamp_min(1e-6)


def trained_continuation(waypoint: torch.Tensor, cfg: RiderConfig) -> torch.Tensor | None:
    """The route's continuation that training rehearsals assume past each waypoint (N, 2):
    `route_ahead` by `cfg.route_ahead_m`, or None (the route ends at the waypoint) when that is 0."""
    return route_ahead(waypoint, cfg.route_ahead_m) if cfg.route_ahead_m > 0 else None


def pass_waypoint(waypoint: torch.Tensor, after: torch.Tensor, cfg: RiderConfig) -> torch.Tensor:
    """The imagined goal (N, 2), robot frame, once the route's next waypoint `after` (N, 2) is
    known. The harness passes a waypoint when the robot's arc length along the route comes within
    the switching radius of it (`RouteTracker`); here the route is the line from `waypoint` to
    `after`, so the waypoint is passed where its distance ahead along that line is within
    `cfg.waypoint_radius`, and `after` takes its place. Without it every plan through a waypoint
    loses progress and alignment once past it, and rider-select stood 1.1-1.3 m short of
    waypoints (docs/rider.md, "Measured: planning with the steps model")."""
    along = after - waypoint
    ahead = (waypoint * along).sum(-1, keepdim=True) / along.norm(dim=-1, keepdim=True).clamp_min(1e-6)
    reached = ahead <= cfg.waypoint_radius
    return torch.where(reached, after, waypoint)


def lambda_returns(reward: torch.Tensor, value: torch.Tensor, continuation: torch.Tensor, gamma: float,
                   lam: float) -> torch.Tensor:
    """R_t = r_t + gamma c_t ((1 - lam) V_{t+1} + lam R_{t+1}), R_H = V_H. reward (H,N), value (H+1,N)."""
    horizon = reward.shape[0]
    out = torch.empty_like(reward)
    nxt = value[-1]
    for t in reversed(range(horizon)):
        nxt = reward[t] + gamma * continuation[t] * ((1.0 - lam) * value[t + 1] + lam * nxt)
        out[t] = nxt
    return out


class ReturnScale:
    """Running spread of the lambda-returns (5th to 95th percentile), to normalise advantages
    across curriculum stages whose rewards differ in size (DreamerV3's return normalisation)."""

    def __init__(self, decay: float = 0.99) -> None:
        self.decay = decay
        self.value: float | None = None

    def update(self, returns: torch.Tensor) -> float:
        spread = float(torch.quantile(returns.flatten(), 0.95) - torch.quantile(returns.flatten(), 0.05))
        self.value = spread if self.value is None else self.decay * self.value + (1 - self.decay) * spread
        return max(1.0, self.value)


def _alive_discount(continuation: torch.Tensor, gamma: float) -> torch.Tensor:
    """(H, N) gamma^t times the probability of still being alive at t (a failed rollout stops counting)."""
    alive = torch.cat([torch.ones_like(continuation[:1]), torch.cumprod(continuation[:-1], dim=0)], dim=0)
    return alive * gamma ** torch.arange(continuation.shape[0], dtype=torch.float32)[:, None]


def _losses(policy: torch.Tensor, entropy_bonus: torch.Tensor, value: torch.Tensor, returns: torch.Tensor,
            discount: torch.Tensor, rollout: Rollout, cfg: RiderConfig) -> dict[str, torch.Tensor]:
    """Both estimators' named losses and logged numbers: the actor's policy term minus the
    entropy bonus; the critic regresses on the returns."""
    returns = returns.detach()
    return {
        "actor": policy - cfg.actor_entropy * entropy_bonus,
        "critic": 0.5 * (discount * (value - returns).pow(2)).mean(),
        "policy": policy.detach(), "action_entropy": entropy_bonus.detach(),
        "critic_value": value.detach().mean(), "imagined_return": rollout.reward.detach().sum(0).mean(),
        "lambda_return": returns.mean(),
    }


def actor_critic_losses(rollout: Rollout, actor: Actor, critic: Critic, target_critic: Critic,
                        scale: ReturnScale, cfg: RiderConfig) -> dict[str, torch.Tensor]:
    """Eq. (3): sum_t gamma^t ln p(a_t) (R_t - Rbar_t) + entropy, with R_t the lambda-return and
    Rbar_t the critic's baseline; the critic regresses on the lambda-returns."""
    with torch.no_grad():
        target_values = target_critic(rollout.z, rollout.goal)  # (H+1, N)
        returns = lambda_returns(rollout.reward, target_values, rollout.continuation, cfg.gamma, cfg.lam)
        discount = _alive_discount(rollout.continuation, cfg.gamma)
        baseline = critic(rollout.z[:-1], rollout.goal[:-1])
        advantage = (returns - baseline) / scale.update(returns)
    log_prob, entropy = actor.log_prob_entropy(rollout.z[:-1], rollout.goal[:-1], rollout.pre_action)
    policy = -(discount * log_prob * advantage).mean()
    entropy_bonus = (discount * entropy).mean()
    value = critic(rollout.z[:-1], rollout.goal[:-1])
    return _losses(policy, entropy_bonus, value, returns, discount, rollout, cfg)


def dynamics_actor_critic_losses(rollout: Rollout, critic: Critic, target_critic: Critic,
                                 scale: ReturnScale, cfg: RiderConfig) -> dict[str, torch.Tensor]:
    """The "dynamics" estimator: the actor maximises the discounted lambda-return of a
    differentiable rollout (bootstrapped by the target critic, whose weights it does not move)
    plus action entropy; the critic regresses on the same returns, detached."""
    target_values = target_critic(rollout.z, rollout.goal)  # gradient flows through z only
    returns = lambda_returns(rollout.reward, target_values, rollout.continuation, cfg.gamma, cfg.lam)
    with torch.no_grad():
        discount = _alive_discount(rollout.continuation, cfg.gamma)
        spread = scale.update(returns.detach())
    policy = -(discount * returns).mean() / spread
    entropy_bonus = (discount * rollout.entropy).mean()
    value = critic(rollout.z[:-1].detach(), rollout.goal[:-1].detach())
    return _losses(policy, entropy_bonus, value, returns, discount, rollout, cfg)
