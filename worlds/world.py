"""The World: what the generator produces and the simulator, map plots and the expert read.

A World is plain data (numpy arrays and frozen dataclasses); it never touches PyBullet.
Grids are indexed [row, col] = [iy, ix]; cell (iy, ix) has its centre at
(origin_x + (ix + 0.5) * resolution, origin_y + (iy + 0.5) * resolution).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TerrainClass:
    """A ground material. Sets per-wheel contact dynamics and the camera colour."""

    name: str  # "concrete", "grass", "mud", "shallow_water", "deep_water", ...
    friction: float  # lateral friction coefficient of a wheel on it
    rolling_resistance: float  # rolling friction coefficient (PyBullet rollingFriction)
    color: tuple[float, float, float]  # RGB in [0, 1]
    deep_water: bool = False  # entering it fails the trial (reason "water")


@dataclass(frozen=True)
class Obstacle:
    """A static rigid obstacle. Contact with any obstacle body is a collision."""

    kind: str  # "house", "wall", "car", "lamp", "tree", "fence", "shrub", ...
    shape: str  # "box" or "cylinder"
    x: float
    y: float
    yaw: float
    size: tuple[float, float, float]  # box: full extents (sx, sy, sz); cylinder: (radius, radius, height)
    color: tuple[float, float, float]
    coarse: bool = False  # large obstacle that the coarse "satellite" route map knows about

    @property
    def footprint_radius(self) -> float:
        """Radius of a circle that covers the obstacle's footprint."""
        if self.shape == "cylinder":
            return self.size[0]
        return 0.5 * float(np.hypot(self.size[0], self.size[1]))


@dataclass(frozen=True)
class World:
    name: str
    section: str
    seed: int
    resolution: float  # metres per grid cell
    origin: tuple[float, float]  # world (x, y) of the grid's lower-left corner
    heights: np.ndarray  # (H, W) float32 ground height in metres
    terrain: np.ndarray  # (H, W) uint8 index into `classes`
    classes: tuple[TerrainClass, ...]
    obstacles: tuple[Obstacle, ...]
    route: np.ndarray  # (N, 2) float64 waypoints, route[0] is the start, route[-1] the goal
    start_yaw: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) in metres."""
        h, w = self.shape
        x0, y0 = self.origin
        return (x0, x0 + w * self.resolution, y0, y0 + h * self.resolution)

    @property
    def route_length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.route, axis=0), axis=1)))

    def cell_of(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Grid (row, col) indices of world points, clipped to the grid."""
        h, w = self.shape
        ix = np.clip(((np.asarray(x) - self.origin[0]) / self.resolution).astype(int), 0, w - 1)
        iy = np.clip(((np.asarray(y) - self.origin[1]) / self.resolution).astype(int), 0, h - 1)
        return iy, ix

    def height_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        iy, ix = self.cell_of(x, y)
        return self.heights[iy, ix]

    def class_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        iy, ix = self.cell_of(x, y)
        return self.terrain[iy, ix]

    def truncated(self, route_length: float) -> World:
        """The same world with the route cut after `route_length` metres (for quick runs).

        The route is the coarse map's, so it may cross small obstacles; a cut that lands in or
        next to one (urban at 60 m ended inside a car) moves on along the route, in steps of
        `CUT_STEP_M`, to the first point `GOAL_CLEARANCE_M` clear of every obstacle.
        """
        from dataclasses import replace

        seg = np.linalg.norm(np.diff(self.route, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        lengths = np.arange(route_length, cum[-1], CUT_STEP_M)  # the cut, then each step on
        k = np.searchsorted(cum, lengths)  # first waypoint past each candidate
        frac = (lengths - cum[k - 1]) / np.maximum(seg[k - 1], 1e-9)
        ends = self.route[k - 1] + frac[:, None] * (self.route[k] - self.route[k - 1])
        clear = np.flatnonzero(self.obstacle_clearance(ends) >= GOAL_CLEARANCE_M)
        if clear.size == 0:
            return self
        first = clear[0]
        return replace(self, route=np.vstack([self.route[:k[first]], ends[first][None]]))

    def obstacle_clearance(self, points: np.ndarray) -> np.ndarray:
        """(n,) distance of each (x, y) point outside the nearest obstacle's footprint circle
        (negative inside one; inf without obstacles)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if not self.obstacles:
            return np.full(len(points), np.inf)
        centres = np.array([(ob.x, ob.y) for ob in self.obstacles])
        radii = np.array([ob.footprint_radius for ob in self.obstacles])
        gaps = np.linalg.norm(points[:, None, :] - centres[None], axis=2) - radii[None]
        return gaps.min(axis=1)

CUT_STEP_M = 0.5
GOAL_CLEARANCE_M = 1.0  # about the robot's half-width: the goal must be reachable, not touched
