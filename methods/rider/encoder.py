"""T_u, the traversability encoder: (RGB-D image, elevation grid, robot state) -> Gaussian z.

Convolutions over the 48x64 RGB-D image (4 channels) and the 32x32 elevation grid (height and
known-mask channels), an MLP over the robot state, fused by fully connected layers into a
Gaussian over z, as the paper's section III-A describes. With `cfg.grid_coordinates` the grid
has three constant channels more: each cell's robot-frame x and y and its distance to the
footprint (CoordConv, Liu et al. 2018; docs/rider.md, "Close range"). With
`cfg.grid_sector_distances` the fused features also get, per 45-degree sector, the distance from
the footprint to the nearest known cell taller than `TALL_CELL` (a fixed geometric reading of
the robot's own elevation map, not a label). With `cfg.grid_local_clearance` the fused
features get 8 such read-outs from a learned `LocalClearance`: 3x3 convolutions score each grid
cell as obstacle or not and the same geometric read-out turns the scores into 8 clearances,
fitted to the clearance labels by their own loss (losses.world_model_losses). On a supervised
proxy it read close obstacles on the eval map that the flattened features misread
(docs/rider.md, "Close range"). `cfg.grid_steps` adds the steps of the map (`step_heights`: the
rise within each cell's 3x3 window of known cells) as a channel after the known-mask ("beside")
or puts them in the heights' place ("instead"); the conv stack and LocalClearance read them. A
trench lip and a wall's foot are both a step, where in heights one lies below the ground and the
other above (docs/rider.md, "the first marsh trench").
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from rider_bench.planner import STATE_DIM
from rider_bench.sim.danger import HALF_LENGTH, HALF_WIDTH

from .config import RiderConfig
from .free_space import cell_centres
from .latent import Gaussian, GaussianLayer


def _conv_stack(in_ch: int, width: int) -> nn.Sequential:
    """Three stride-2 convs (width, 2*width, 2*width): 48x64 -> 6x8, 32x32 -> 4x4."""
    return nn.Sequential(
        nn.Conv2d(in_ch, width, 4, stride=2, padding=1), nn.ELU(),
        nn.Conv2d(width, 2 * width, 4, stride=2, padding=1), nn.ELU(),
        nn.Conv2d(2 * width, 2 * width, 4, stride=2, padding=1), nn.ELU(),
        nn.Flatten(),
    )


def footprint_coordinates() -> torch.Tensor:
    """(3, 32, 32): each elevation cell's robot-frame x and y and its centre's distance to the
    footprint box, in units of 8 m (the grid's half-width). A convolution sees a cell and its
    neighbours, not where they are; with these it can tell a tall cell beside the bumper from
    one 2 m away."""
    xx, yy = cell_centres()
    gap = torch.hypot((xx.abs() - HALF_LENGTH).clamp_min(0), (yy.abs() - HALF_WIDTH).clamp_min(0))
    return torch.stack([xx, yy, gap]) / 8.0


TALL_CELL = 0.3  # metres above the ground under the robot: taller cells count as obstacles
SECTORS = 8


def sector_of_cells() -> torch.Tensor:
    """(8, 32*32) bool: which 45-degree sector (centred on k*45 deg ccw from forward, as the
    clearance labels) each elevation cell's centre lies in, seen from the robot's centre."""
    xx, yy = cell_centres()
    width = 2 * torch.pi / SECTORS
    sector = torch.floor(((torch.atan2(yy, xx) + width / 2) % (2 * torch.pi)) / width).long() % SECTORS
    return sector.reshape(1, -1) == torch.arange(SECTORS).reshape(-1, 1)


def sector_readout(dist: torch.Tensor, in_sector: torch.Tensor, cap: float) -> torch.Tensor:
    """(N, 32*32) per-cell distances in metres -> (N, 8) in [0, 1]: each sector's nearest, over cap."""
    outside = torch.full_like(dist[:, None, :], cap)
    return torch.where(in_sector[None], dist[:, None, :], outside).min(-1).values.clamp(max=cap) / cap


def grid_sector_distances(grid: torch.Tensor, gap: torch.Tensor, in_sector: torch.Tensor, cap: float,
                          tall: float) -> torch.Tensor:
    """(N, 8) in [0, 1]: per sector, the footprint distance (`gap`, 32x32 metres) of the nearest
    known cell of the encoder's grid input (N, 2+, 32, 32) taller than `tall` (in the grid's
    units), over `cap`; 1 where there is none."""
    obstacle = ((grid[:, 0] > tall) & (grid[:, 1] > 0)).flatten(1)
    gap = gap.flatten()
    return sector_readout(torch.where(obstacle, gap, torch.full_like(gap, cap)), in_sector, cap)


def step_heights(grid: torch.Tensor) -> torch.Tensor:
    """(N, 2+, 32, 32) grid (height, known-mask, ...) -> (N, 1, 32, 32): max - min of the known
    heights in each known cell's 3x3 window, clipped to [0, 2] grid units; 0 where unknown. A
    fixed reading of the robot's own map, like the heights themselves."""
    height, known = grid[:, :1], grid[:, 1:2] > 0
    far = torch.full_like(height, 1e3)
    hi = F.max_pool2d(torch.where(known, height, -far), 3, 1, 1)
    lo = -F.max_pool2d(torch.where(known, -height, -far), 3, 1, 1)
    return torch.where(known, (hi - lo).clamp(0.0, 2.0), torch.zeros_like(height))


def map_channels(grid: torch.Tensor, steps: str) -> torch.Tensor:
    """encoder_inputs' (N, 2, 32, 32) grid -> the map channels for `cfg.grid_steps`: "off" height,
    known-mask; "beside" height, known-mask, steps; "instead" steps, known-mask."""
    if steps == "beside":
        return torch.cat([grid[:, :2], step_heights(grid)], dim=1)
    if steps == "instead":
        return torch.cat([step_heights(grid), grid[:, 1:2]], dim=1)
    return grid


class LocalClearance(nn.Module):
    """(N, 2+, 32, 32) grid -> (N, 8) clearance / cap per sector: per-cell obstacle scores p from
    stride-1 3x3 convolutions of the height and known channels, then per sector the min over its
    cells of gap + (cap - gap)(1 - p) (a scored cell counts at its footprint distance, an
    unscored one as open ground). The same weights at every cell: what it learns of an obstacle
    in one place holds in every place."""

    def __init__(self, cap: float, width: int = 16, in_channels: int = 2) -> None:
        super().__init__()
        self.in_channels = in_channels  # the grid's first channels it reads (height, known-mask[, steps])
        self.net = nn.Sequential(nn.Conv2d(in_channels, width, 3, padding=1), nn.ELU(),
                                 nn.Conv2d(width, width, 3, padding=1), nn.ELU(), nn.Conv2d(width, 1, 1))
        self.register_buffer("gap", footprint_coordinates()[2].flatten() * 8.0, persistent=False)
        self.register_buffer("in_sector", sector_of_cells(), persistent=False)
        self.cap = cap

    def cell_scores(self, grid: torch.Tensor) -> torch.Tensor:
        """(N, 1, 32, 32) per-cell obstacle scores in [0, 1]."""
        return torch.sigmoid(self.net(grid[:, :self.in_channels]))

    def forward(self, grid: torch.Tensor) -> torch.Tensor:
        p = self.cell_scores(grid).flatten(1)  # (N, 1024)
        dist = self.gap + (self.cap - self.gap).clamp_min(0) * (1 - p)
        return sector_readout(dist, self.in_sector, self.cap)


class TraversabilityEncoder(nn.Module):
    def __init__(self, cfg: RiderConfig) -> None:
        super().__init__()
        self.image_net = _conv_stack(4, cfg.image_channels)
        self.register_buffer("coordinates", footprint_coordinates() if cfg.grid_coordinates else None,
                             persistent=False)
        self.steps = cfg.grid_steps
        map_channels = 3 if cfg.grid_steps == "beside" else 2
        self.grid_net = _conv_stack(map_channels + 3 * int(cfg.grid_coordinates), cfg.elevation_channels)
        self.sector_distances = cfg.grid_sector_distances
        self.local = LocalClearance(cfg.clearance_cap, in_channels=map_channels) if cfg.grid_local_clearance \
            else None
        if cfg.grid_sector_distances:
            self.register_buffer("gap", footprint_coordinates()[2] * 8.0, persistent=False)
            self.register_buffer("in_sector", sector_of_cells(), persistent=False)
            self.cap, self.tall = cfg.clearance_cap, TALL_CELL / cfg.elevation_scale
        self.state_net = nn.Sequential(nn.Linear(STATE_DIM, cfg.state_hidden), nn.ELU())
        image_out = 2 * cfg.image_channels * 6 * 8
        grid_out = 2 * cfg.elevation_channels * 4 * 4
        self.fuse = nn.Sequential(
            nn.Linear(image_out + grid_out + cfg.state_hidden
                      + SECTORS * (int(cfg.grid_sector_distances) + int(cfg.grid_local_clearance)),
                      cfg.embed_dim), nn.LayerNorm(cfg.embed_dim),
            nn.ELU(),
        )
        # T_u starts narrow (std ~ min_std + 5% of the range): with wide posteriors the sample
        # noise drowns the mean and the heads cannot pull information into z.
        self.to_latent = GaussianLayer(cfg.embed_dim, cfg.latent_dim, cfg.min_std, cfg.max_std,
                                       init_std_logit=-3.0)

    def grid_input(self, grid: torch.Tensor) -> torch.Tensor:
        """encoder_inputs' (N, 2, 32, 32) grid -> what the grid branches read: height (or, with
        grid_steps "instead", steps), known-mask, [steps ("beside")], [x, y, footprint distance]."""
        grid = map_channels(grid, self.steps)
        if self.coordinates is not None:
            grid = torch.cat([grid, self.coordinates.expand(len(grid), -1, -1, -1)], dim=1)
        return grid

    def forward(self, image: torch.Tensor, grid: torch.Tensor, state: torch.Tensor,
                with_local: bool = False) -> Gaussian | tuple[Gaussian, torch.Tensor | None]:
        """image (N,4,48,64), grid (N,2,32,32), state (N,15) -> Gaussian over z (N,q); with
        `with_local`, also the LocalClearance read-outs (N, 8) it fused (None without one), for
        their own loss."""
        grid = self.grid_input(grid)
        parts = [self.image_net(image), self.grid_net(grid), self.state_net(state)]
        if self.sector_distances:
            parts.append(grid_sector_distances(grid, self.gap, self.in_sector, self.cap, self.tall))
        local = self.local(grid) if self.local is not None else None
        if local is not None:
            parts.append(local)
        z = self.to_latent(self.fuse(torch.cat(parts, dim=-1)))
        return (z, local) if with_local else z
