"""Diagonal Gaussians over the traversability representation z (what T_u and D_v output)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn


@dataclass
class Gaussian:
    mean: torch.Tensor  # (..., q)
    std: torch.Tensor  # (..., q), bounded in [min_std, max_std]

    def sample(self, generator: torch.Generator | None = None) -> torch.Tensor:
        """Reparameterised sample; the noise comes from `generator`, never the global RNG."""
        noise = torch.randn(self.mean.shape, generator=generator, dtype=self.mean.dtype)
        return self.mean + self.std * noise

    def entropy(self) -> torch.Tensor:
        """(...,) entropy summed over the latent dimensions."""
        return (0.5 * math.log(2 * math.pi * math.e) + self.std.log()).sum(-1)

    def detach(self) -> Gaussian:
        return Gaussian(self.mean.detach(), self.std.detach())


def kl_divergence(p: Gaussian, q: Gaussian) -> torch.Tensor:
    """(...,) KL(p || q) summed over the latent dimensions."""
    var_ratio = (p.std / q.std).pow(2)
    mahal = ((p.mean - q.mean) / q.std).pow(2)
    return 0.5 * (var_ratio + mahal - 1.0 - var_ratio.log()).sum(-1)


class GaussianLayer(nn.Module):
    """Linear map to (mean, std) with the std squashed into [min_std, max_std]."""

    def __init__(self, in_dim: int, latent_dim: int, min_std: float, max_std: float,
                 init_std_logit: float = 0.0) -> None:
        super().__init__()
        self.linear = nn.Linear(in_dim, 2 * latent_dim)
        with torch.no_grad():
            self.linear.bias[latent_dim:].fill_(init_std_logit)
        self.min_std = min_std
        self.max_std = max_std

    def forward(self, x: torch.Tensor) -> Gaussian:
        mean, raw = self.linear(x).chunk(2, dim=-1)
        std = self.min_std + (self.max_std - self.min_std) * torch.sigmoid(raw)
        return Gaussian(mean, std)


def mlp(in_dim: int, hidden: int, out_dim: int, layers: int = 2) -> nn.Sequential:
    """A plain ELU MLP with LayerNorm (small, fast on one thread)."""
    mods: list[nn.Module] = []
    dim = in_dim
    for _ in range(layers):
        mods += [nn.Linear(dim, hidden), nn.ELU()]
        dim = hidden
    mods.append(nn.Linear(dim, out_dim))
    return nn.Sequential(*mods)
