"""B_w, the behaviour generation network: actor and critic over (z, g).

g is the next route waypoint in the robot frame, given as unit bearing and clipped distance.
The actor is a tanh-squashed Gaussian over normalised (v, omega); `scale_action` maps it to
the robot's limits (v in [-reverse_fraction * max_speed, max_speed], omega in +-max_omega).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from .config import RiderConfig
from .dynamics import ACTION_DIM
from .features import GOAL_FEATURES, MIRROR_PLANE
from .latent import mlp

LOG_STD_MIN, LOG_STD_MAX = -4.0, 0.5


class Actor(nn.Module):
    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        self.net = mlp(cfg.latent_dim + GOAL_FEATURES, cfg.actor_hidden, 2 * ACTION_DIM)

    def forward(self, z: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """-> (mean, log_std) of the pre-tanh Gaussian."""
        mean, log_std = self.net(torch.cat([z, goal], dim=-1)).chunk(2, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, z: torch.Tensor, goal: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        """-> pre-tanh action sample (no gradient); the action is tanh of it."""
        with torch.no_grad():
            return self.rsample(z, goal, generator)[0]

    def rsample(self, z: torch.Tensor, goal: torch.Tensor,
                generator: torch.Generator | None) -> tuple[torch.Tensor, torch.Tensor]:
        """-> (pre-tanh action sample, entropy of the pre-tanh Gaussian), with gradient where
        enabled (reparameterised: the return's gradient reaches the actor through the action)."""
        mean, log_std = self(z, goal)
        return mean + log_std.exp() * torch.randn(mean.shape, generator=generator), gaussian_entropy(log_std)

    def log_prob_entropy(self, z: torch.Tensor, goal: torch.Tensor,
                         pre: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """log p(tanh(pre)) and the pre-tanh Gaussian's entropy, both with gradient."""
        mean, log_std = self(z, goal)
        return squashed_log_prob(pre, mean, log_std.exp()), gaussian_entropy(log_std)

    def mode(self, z: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        mean, _ = self(z, goal)
        return torch.tanh(mean)


def mirror_asymmetry(actor: Actor, z: torch.Tensor, goal: torch.Tensor, z_mirror: torch.Tensor,
                     goal_mirror: torch.Tensor) -> torch.Tensor:
    """Mean squared gap between the actor's pre-tanh mean at a mirrored frame and the mirror of
    its mean at the frame itself (same speed, opposite turn): 0 for a left-right symmetric policy.
    z_mirror is T_u's latent of the mirrored observation (`features.mirror_inputs`), goal_mirror
    the goal features of the mirrored waypoint."""
    mean, _ = actor(z, goal)
    mean_mirror, _ = actor(z_mirror, goal_mirror)
    return (mean_mirror - mean * MIRROR_PLANE).pow(2).sum(-1).mean()


def gaussian_entropy(log_std: torch.Tensor) -> torch.Tensor:
    """Entropy of a diagonal Gaussian from its log-std (..., d) -> (...)."""
    return (log_std + 0.5 * math.log(2 * math.pi * math.e)).sum(-1)


def squashed_log_prob(pre: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """log p(tanh(pre)) of a tanh-squashed diagonal Gaussian, summed over action dims."""
    gauss = -0.5 * ((pre - mean) / std).pow(2) - std.log() - 0.5 * math.log(2 * math.pi)
    jacobian = 2.0 * (math.log(2.0) - pre - nn.functional.softplus(-2.0 * pre))
    return (gauss - jacobian).sum(-1)


class Critic(nn.Module):
    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        self.net = mlp(cfg.latent_dim + GOAL_FEATURES, cfg.critic_hidden, 1)

    def forward(self, z: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([z, goal], dim=-1)).squeeze(-1)


def scale_action(action: torch.Tensor, max_speed: float, max_omega: float,
                 reverse_fraction: float) -> torch.Tensor:
    """Normalised (..., 2) in [-1, 1] -> (v m/s, omega rad/s)."""
    lo = -reverse_fraction * max_speed
    v = lo + (action[..., 0] + 1.0) * 0.5 * (max_speed - lo)
    return torch.stack([v, action[..., 1] * max_omega], dim=-1)


def normalise_action(v: float | torch.Tensor, omega: float | torch.Tensor, max_speed: float,
                     max_omega: float, reverse_fraction: float) -> torch.Tensor:
    """Inverse of `scale_action` (clipped to [-1, 1]); what D_v and the motion head read."""
    lo = -reverse_fraction * max_speed
    v_n = 2.0 * (torch.as_tensor(v, dtype=torch.float32) - lo) / (max_speed - lo) - 1.0
    w_n = torch.as_tensor(omega, dtype=torch.float32) / max_omega
    return torch.stack([v_n, w_n], dim=-1).clamp(-1.0, 1.0)
