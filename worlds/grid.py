"""The fine grid every generator stage writes into, and how shapes are rasterised onto it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .world import Obstacle


@dataclass(frozen=True)
class Grid:
    """Cell (iy, ix) has its centre at (origin + (ix + 0.5) * res, origin + (iy + 0.5) * res)."""

    resolution: float
    origin: tuple[float, float]
    shape: tuple[int, int]  # (rows, cols)

    @classmethod
    def covering(cls, size_m: tuple[float, float], resolution: float) -> Grid:
        cols = int(round(size_m[0] / resolution))
        rows = int(round(size_m[1] / resolution))
        return cls(resolution, (0.0, 0.0), (rows, cols))

    @property
    def size_m(self) -> tuple[float, float]:
        return (self.shape[1] * self.resolution, self.shape[0] * self.resolution)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, Y) arrays of cell-centre coordinates, each of `shape`."""
        xs = self.origin[0] + (np.arange(self.shape[1]) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(self.shape[0]) + 0.5) * self.resolution
        return np.meshgrid(xs, ys)

    def window(self, x: float, y: float, radius: float) -> tuple[slice, slice, np.ndarray, np.ndarray]:
        """Row/col slices of the cells within `radius` (box) of (x, y), with their centre
        coordinates as a (rows, 1) column and a (1, cols) row that broadcast together."""
        r = self.resolution
        c0 = max(math.floor((x - radius - self.origin[0]) / r), 0)
        c1 = max(min(math.ceil((x + radius - self.origin[0]) / r) + 1, self.shape[1]), c0)
        r0 = max(math.floor((y - radius - self.origin[1]) / r), 0)
        r1 = max(min(math.ceil((y + radius - self.origin[1]) / r) + 1, self.shape[0]), r0)
        gx = (self.origin[0] + (np.arange(c0, c1) + 0.5) * r)[None, :]
        gy = (self.origin[1] + (np.arange(r0, r1) + 0.5) * r)[:, None]
        return slice(r0, r1), slice(c0, c1), gx, gy

    def cell(self, x: float, y: float) -> tuple[int, int]:
        ix = min(max(int((x - self.origin[0]) / self.resolution), 0), self.shape[1] - 1)
        iy = min(max(int((y - self.origin[1]) / self.resolution), 0), self.shape[0] - 1)
        return iy, ix

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        w, h = self.size_m
        x0, y0 = self.origin
        return x0 + margin <= x <= x0 + w - margin and y0 + margin <= y <= y0 + h - margin


def footprint(grid: Grid, obstacle: Obstacle, grow: float = 0.0) -> tuple[slice, slice, np.ndarray]:
    """Cells covered by the obstacle's footprint grown by `grow` metres.

    The cell holding the obstacle's centre is always covered, so a 0.1 m pole still
    shows on a 0.5 m grid.
    """
    reach = obstacle.footprint_radius + grow + grid.resolution
    rows, cols, gx, gy = grid.window(obstacle.x, obstacle.y, reach)
    dx, dy = gx - obstacle.x, gy - obstacle.y
    if obstacle.shape == "cylinder":
        mask = dx * dx + dy * dy <= (obstacle.size[0] + grow) ** 2  # (rows, cols) by broadcasting
    else:
        c, s = np.cos(obstacle.yaw), np.sin(obstacle.yaw)
        along = c * dx + s * dy
        across = -s * dx + c * dy
        mask = (np.abs(along) <= 0.5 * obstacle.size[0] + grow) & (
            np.abs(across) <= 0.5 * obstacle.size[1] + grow
        )
    iy, ix = grid.cell(obstacle.x, obstacle.y)
    if rows.start <= iy < rows.stop and cols.start <= ix < cols.stop:
        mask[iy - rows.start, ix - cols.start] = True
    return rows, cols, mask
