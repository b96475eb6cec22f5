"""Prediction heads on z for the reward terms (an addition to the paper).

A reconstruction-free latent trained by KL alone collapses to a constant; these heads put
targets on z that reach the encoder, and they are what lets eq. (2) be computed inside the
latent space during emulated rehearsals:

* motion (z, a) -> the robot's own displacement over one control step (dx, dy, dyaw in the
  robot frame): moving the waypoint by it gives goal progress r_goal and heading r_align;
* clearance z -> nearest obstacle surface distance in 8 robot-frame sectors;
* sweeps z -> the footprint's free travel toward 24 directions (with `sweep_head`);
* obstacle z -> the eq. (2) obstacle term r_obs (sum of -1/d_i within d_min);
* continuation z -> logit that no contact (collision, flip, water) follows within N model steps;
* time to collision (z, a) -> seconds until the body touches an obstacle on that command's arc;
* speed z -> ground speed (keeps the robot's motion in z).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch
from torch import nn
from torch.nn import functional as F

from .config import RiderConfig
from .dynamics import ACTION_DIM
from .latent import mlp

N_SECTORS = 8
N_SWEEPS = 24  # rider_bench.sim.danger.SWEEPS
FRONT_SECTORS = [7, 0, 1]  # front-right, front, front-left: the three the robot drives into
OBSTACLE_REWARD_FLOOR = -10.0  # eq. (2)'s r_obs labels are clipped here (a touching obstacle gives -10)


@dataclass
class HeadOutputs:
    clearance: torch.Tensor  # (..., 8) in [0, 1]: clearance / clearance_cap
    obstacle: torch.Tensor  # (...,) predicted r_obs, <= 0
    continuation_logit: torch.Tensor  # (...,)
    speed: torch.Tensor  # (...,) speed / max_speed
    sweeps: torch.Tensor | None = None  # (..., 24) in [0, 1]: sweep clearance / clearance_cap (sweep_head)


class RewardHeads(nn.Module):
    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        q, h = cfg.latent_dim, cfg.head_hidden
        self.motion = mlp(q + ACTION_DIM, h, 3)
        self.clearance = mlp(q, h, N_SECTORS)
        self.obstacle = mlp(q, h, 1)
        self.continuation = mlp(q, h, 1)
        self.speed = mlp(q, h, 1)
        self.ttc = mlp(q + ACTION_DIM, h, 1)
        self.sweeps = mlp(q, h, N_SWEEPS) if cfg.sweep_head else None

    def reward_heads(self, z: torch.Tensor, with_clearance: bool = False) -> HeadOutputs:
        """Only what the imagined reward reads (obstacle, continuation, and clearance when
        `with_clearance`, which `clearance_contact_margin` needs; speed left empty): what
        rehearsals need, in training and when planning at execution. The clearance head costs
        about a third of the others, on every imagined step, so it is left out unless asked."""
        empty = z.new_empty(0)
        return HeadOutputs(clearance=torch.sigmoid(self.clearance(z)) if with_clearance else empty,
                           obstacle=-F.softplus(self.obstacle(z)).squeeze(-1),
                           continuation_logit=self.continuation(z).squeeze(-1), speed=empty)

    def state_heads(self, z: torch.Tensor) -> HeadOutputs:
        return replace(self.reward_heads(z, with_clearance=True), speed=self.speed(z).squeeze(-1),
                       sweeps=self.sweep_clearance(z))

    def sweep_clearance(self, z: torch.Tensor) -> torch.Tensor | None:
        """(..., 24) sweep clearance / cap, or None without `sweep_head`: read only by the start map
        (`swept_map = "sweeps"`) and the losses, never on an imagined step."""
        return torch.sigmoid(self.sweeps(z)) if self.sweeps is not None else None

    def motion_step(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """(..., 3) normalised displacement (dx, dy in max_speed*dt units, dyaw in max_omega*dt)."""
        return self.motion(torch.cat([z, action], dim=-1))

    def time_to_collision(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """(...,) time to collision along the command's arc, as a fraction of the cap, in [0, 1]."""
        return torch.sigmoid(self.ttc(torch.cat([z, action], dim=-1))).squeeze(-1)
