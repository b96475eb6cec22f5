"""The learned world model: T_u, D_v and the reward heads, with the geometry that moves g.

`WorldModel` is what emulated rehearsals roll forward (see `rehearsal.ImaginationModel`).
"""

from __future__ import annotations

import torch
from torch import nn

from .config import RiderConfig
from .dynamics import DynamicsInference
from .encoder import TraversabilityEncoder
from .heads import HeadOutputs, RewardHeads
from .latent import Gaussian


def motion_scale(cfg: RiderConfig) -> torch.Tensor:
    """Physical size of one normalised motion unit: (m, m, rad) per control step at full command."""
    dt = 1.0 / cfg.model_hz
    return torch.tensor([cfg.max_speed * dt, cfg.max_speed * dt, cfg.max_omega * dt])


def move_waypoint(waypoint: torch.Tensor, displacement: torch.Tensor) -> torch.Tensor:
    """Waypoint (..., 2) in the old robot frame -> in the new one, after the robot moved by
    displacement (..., 3) = (dx, dy, dyaw) expressed in the old frame."""
    rel = waypoint - displacement[..., :2]
    c, s = torch.cos(displacement[..., 2]), torch.sin(displacement[..., 2])
    return torch.stack([c * rel[..., 0] + s * rel[..., 1], -s * rel[..., 0] + c * rel[..., 1]], dim=-1)


class WorldModel(nn.Module):
    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = TraversabilityEncoder(cfg)
        self.dynamics = DynamicsInference(cfg)
        self.heads = RewardHeads(cfg)
        self.register_buffer("motion_units", motion_scale(cfg), persistent=False)

    def encode(self, image: torch.Tensor, grid: torch.Tensor, state: torch.Tensor) -> Gaussian:
        return self.encoder(image, grid, state)

    # --- the ImaginationModel interface ---
    def step(self, z: torch.Tensor, action: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        """D_v's mean: z is read as its mean everywhere (heads, actor, critic, execution); the
        shipped run's samples kept about half of what a linear probe found in the mean."""
        del generator
        return self.dynamics(z, action).mean

    def displacement(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """(..., 3) physical (dx m, dy m, dyaw rad) of the robot over one control step."""
        return self.heads.motion_step(z, action) * self.motion_units

    def state_heads(self, z: torch.Tensor) -> HeadOutputs:
        return self.heads.state_heads(z)

    def reward_heads(self, z: torch.Tensor, with_clearance: bool = False) -> HeadOutputs:
        return self.heads.reward_heads(z, with_clearance)

    def sweep_clearance(self, z: torch.Tensor) -> torch.Tensor | None:
        return self.heads.sweep_clearance(z)

    def time_to_collision(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.heads.time_to_collision(z, action)
