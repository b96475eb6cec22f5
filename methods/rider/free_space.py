"""Where a frame's footprint clearances put obstacles, as a rehearsal's start map (`PointMap`).

Each sweep label (`rider_bench.sim.danger.sweep_clearance`) says how far the whole footprint can
translate toward one direction before it touches something; the 8 sector clearances are each the
nearest of three sweeps (the sector's centre and +-15 degrees). So every footprint pose on those
sweeps is free (their union is the free space the numbers prove), and a sweep short of the cap
has an obstacle somewhere on the leading edge of its stopped footprint. `PointMap.from_sweeps`
keeps the leading-edge points of every stopped sweep that no sweep proves free: where the
labels can put an obstacle (`from_sectors` gives each sector's value to its three sweeps;
`from_cells` takes scored elevation-grid cells instead). An imagined footprint that comes
within the margin of one of them is a contact (`rehearsal.point_contact`).

Why not look the clearance up by the travel's bearing (`swept_map = "bearing"`): around a car
1.4 m ahead, the travel of a left turn keeps a forward bearing for its first metre, so every way
past the car read as contact, while the true time to collision of that turn was 3 s (free) and
the 17 Dec actor stood in front of the car (docs/rider.md, "the swept-clearance run"). How the
readings compare, on true labels and on recorded frames: docs/rider.md, "what a start map can say".
"""

from __future__ import annotations

import torch

from rider_bench.planner import ELEVATION_RESOLUTION, ELEVATION_SHAPE
from rider_bench.sim.danger import (
    HALF_LENGTH,
    HALF_WIDTH,
    SWEEP_SECTOR,
    footprint_points,
    sweep_angles,
)

EDGE_SPACING = 0.25  # metres between candidate points on a sweep's leading edge
INSIDE_TOLERANCE = 0.05  # metres a candidate must lie inside another sweep to count as proven free
_AXIS = 1e-6  # a direction component below this is taken as exactly 0


def fine_sweep_directions() -> torch.Tensor:
    """(24, 2) unit directions of the sweep labels (`sim.danger.sweep_angles`), sweep j at j x 15 deg."""
    a = torch.as_tensor(sweep_angles()).float()
    return torch.stack([torch.cos(a), torch.sin(a)], -1)


def _axis_interval(p: torch.Tensor, d: torch.Tensor, half: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The t for which p - t d lies within [-half, half] on one axis -> (low, high); all t or none
    when d is 0 on this axis."""
    safe = torch.where(d.abs() < _AXIS, torch.ones_like(d), d)
    a, b = (p - half) / safe, (p + half) / safe
    low, high = torch.minimum(a, b), torch.maximum(a, b)
    inside = p.abs() <= half
    low = torch.where(d.abs() < _AXIS, torch.where(inside, -torch.inf, torch.inf), low)
    high = torch.where(d.abs() < _AXIS, torch.where(inside, torch.inf, -torch.inf), high)
    return low, high


def sweep_depth(points: torch.Tensor, directions: torch.Tensor, length: torch.Tensor) -> torch.Tensor:
    """(N, M, 2) points, (D, 2) directions, (N, D) sweep lengths -> (N, M, D) how deep (metres along
    the direction, negative outside) each point lies inside the footprint's sweep of that length."""
    px, py = points[..., 0, None], points[..., 1, None]
    lx, hx = _axis_interval(px, directions[:, 0], HALF_LENGTH)
    ly, hy = _axis_interval(py, directions[:, 1], HALF_WIDTH)
    low = torch.maximum(lx, ly).clamp_min(0.0)
    high = torch.minimum(torch.minimum(hx, hy), length[:, None, :])
    return high - low


def footprint_gap(points: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
    """(N, M, 2) points and (N, 3) footprint poses, one frame -> (N, M) ground distance from each
    point to the footprint rectangle (0 inside)."""
    rel = points - pose[:, None, :2]
    c, s = torch.cos(pose[:, None, 2]), torch.sin(pose[:, None, 2])
    along = (c * rel[..., 0] + s * rel[..., 1]).abs() - HALF_LENGTH
    across = (-s * rel[..., 0] + c * rel[..., 1]).abs() - HALF_WIDTH
    return safe_norm(along.clamp_min(0.0), across.clamp_min(0.0))


def safe_norm(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """sqrt(a^2 + b^2) with a finite gradient at 0 (torch.hypot's is NaN there, and rehearsals
    backpropagate through it: the actor came out NaN)."""
    return torch.sqrt(a * a + b * b + 1e-12) - 1e-6


class PointMap:
    """Points of the start frame where something may stand (N, M, 2 metres) and how sure the map
    is of each (N, M, in [0, 1]); `inflate` metres is how far from its point an obstacle may
    reach (half a grid cell for cell centres, 0 for the leading edges of sweeps)."""

    def __init__(self, points: torch.Tensor, weight: torch.Tensor, inflate: float = 0.0) -> None:
        self.points, self.weight, self.inflate = points, weight, inflate

    @classmethod
    def from_sweeps(cls, length: torch.Tensor, directions: torch.Tensor, cap: float) -> PointMap:
        """The points where footprint sweeps of `length` (N, D metres; at `cap` free) toward
        `directions` (D, 2 unit vectors) can put an obstacle: the leading edge of each stopped
        sweep, less what another sweep proves free."""
        edge, normals = (torch.as_tensor(a).float() for a in footprint_points(EDGE_SPACING))
        leading = directions @ normals.T > 1e-6  # (D, P): edge points facing the sweep lead it
        # (N, D, P, 2): each edge point at the end of each sweep
        ends = edge[None, None] + length[..., None, None] * directions[None, :, None, :]
        points = ends.reshape(len(length), -1, 2)
        stopped = (length < 0.999 * cap)[..., None] & leading[None]  # (N, D, P)
        proven_free = (sweep_depth(points, directions, length) > INSIDE_TOLERANCE).any(dim=-1)
        return cls(points, (stopped.reshape(len(length), -1) & ~proven_free).float())

    @classmethod
    def from_sectors(cls, clearance: torch.Tensor, cap: float) -> PointMap:
        """From the 8 sector clearances (N, 8 metres): each sector's value stands for its three sweeps."""
        return cls.from_sweeps(clearance[..., torch.as_tensor(SWEEP_SECTOR)], fine_sweep_directions(), cap)

    @classmethod
    def from_cells(cls, score: torch.Tensor) -> PointMap:
        """From per-cell obstacle scores of the elevation grid (N, 32, 32 in [0, 1]; rows x forward):
        every cell centre, weighted by its score."""
        xx, yy = cell_centres()
        points = torch.stack([xx, yy], -1).reshape(1, -1, 2).expand(len(score), -1, -1)
        return cls(points, score.flatten(1), inflate=ELEVATION_RESOLUTION / 2)

    def contact(self, pose: torch.Tensor, margin: float) -> torch.Tensor:
        """(N, 3) footprint poses in the start frame -> (N,) the largest weight x closeness over the
        points: closeness 1 where the footprint reaches a point's obstacle, falling linearly to 0
        at `margin` beyond it."""
        gap = footprint_gap(self.points, pose) - self.inflate
        return (self.weight * (1.0 - gap / margin).clamp(0.0, 1.0)).amax(dim=-1)


def cell_centres() -> tuple[torch.Tensor, torch.Tensor]:
    """(32, 32) robot-frame x and y in metres of each elevation cell's centre (rows: x forward)."""
    rows, cols = ELEVATION_SHAPE
    x = (torch.arange(rows) - (rows - 1) / 2) * ELEVATION_RESOLUTION
    y = (torch.arange(cols) - (cols - 1) / 2) * ELEVATION_RESOLUTION
    return torch.meshgrid(x, y, indexing="ij")


def edge_travel(pose: torch.Tensor) -> torch.Tensor:
    """(N, 3) pose in the start frame -> (N,) an upper bound on how far any edge point has moved
    from where it started (a turn on the spot moves the corners too)."""
    corner = (HALF_LENGTH ** 2 + HALF_WIDTH ** 2) ** 0.5
    return safe_norm(pose[:, 0], pose[:, 1]) + pose[:, 2].abs() * corner
