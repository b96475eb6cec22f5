"""T_u, the traversability encoder: (RGB-D image, elevation grid, robot state) -> Gaussian z.

Convolutions over the 48x64 RGB-D image (4 channels) and the 32x32 elevation grid (height and
known-mask channels), an MLP over the robot state, fused by fully connected layers into a
Gaussian over z, as the paper's section III-A describes.
"""

from __future__ import annotations

import torch
from torch import nn

from rider_bench.planner import STATE_DIM

from .config import RiderConfig
from .latent import Gaussian, GaussianLayer


def _conv_stack(in_ch: int, width: int) -> nn.Sequential:
    """Three stride-2 convs (width, 2*width, 2*width): 48x64 -> 6x8, 32x32 -> 4x4."""
    return nn.Sequential(
        nn.Conv2d(in_ch, width, 4, stride=2, padding=1), nn.ELU(),
        nn.Conv2d(width, 2 * width, 4, stride=2, padding=1), nn.ELU(),
        nn.Conv2d(2 * width, 2 * width, 4, stride=2, padding=1), nn.ELU(),
        nn.Flatten(),
    )


class TraversabilityEncoder(nn.Module):
    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        self.image_net = _conv_stack(4, cfg.image_channels)
        self.grid_net = _conv_stack(2, cfg.elevation_channels)
        self.state_net = nn.Sequential(nn.Linear(STATE_DIM, cfg.state_hidden), nn.ELU())
        image_out = 2 * cfg.image_channels * 6 * 8
        grid_out = 2 * cfg.elevation_channels * 4 * 4
        self.fuse = nn.Sequential(
            nn.Linear(image_out + grid_out + cfg.state_hidden, cfg.embed_dim), nn.LayerNorm(cfg.embed_dim),
            nn.ELU(),
        )
        # T_u starts narrow (std ~ min_std + 5% of the range): with wide posteriors the sample
        # noise drowns the mean and the heads cannot pull information into z.
        self.to_latent = GaussianLayer(cfg.embed_dim, cfg.latent_dim, cfg.min_std, cfg.max_std,
                                       init_std_logit=-3.0)

    def forward(self, image: torch.Tensor, grid: torch.Tensor, state: torch.Tensor) -> Gaussian:
        """image (N,4,48,64), grid (N,2,32,32), state (N,15) -> Gaussian over z (N,q)."""
        feats = torch.cat([self.image_net(image), self.grid_net(grid), self.state_net(state)], dim=-1)
        return self.to_latent(self.fuse(feats))
