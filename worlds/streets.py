"""The urban street grid: straight streets with jittered spacing and widths, and the blocks between them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import Grid
from .spec import RoadSpec


@dataclass(frozen=True)
class Street:
    axis: str  # "x": runs along x (horizontal, fixed y); "y": runs along y (vertical, fixed x)
    centre: float  # the fixed coordinate
    width: float

    def edges(self) -> tuple[float, float]:
        return (self.centre - 0.5 * self.width, self.centre + 0.5 * self.width)


@dataclass(frozen=True)
class Block:
    x0: float
    x1: float
    y0: float
    y1: float
    park: bool  # no houses: open grass, trees, mud

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def depth(self) -> float:
        return self.y1 - self.y0

    def sides(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(start, unit direction, inward normal) of the four sides, counter-clockwise."""
        corners = [
            np.array([self.x0, self.y0]),
            np.array([self.x1, self.y0]),
            np.array([self.x1, self.y1]),
            np.array([self.x0, self.y1]),
        ]
        out = []
        for i in range(4):
            a, b = corners[i], corners[(i + 1) % 4]
            d = (b - a) / np.linalg.norm(b - a)
            out.append((a, d, np.array([-d[1], d[0]])))
        return out


@dataclass(frozen=True)
class StreetMap:
    streets: tuple[Street, ...]
    blocks: tuple[Block, ...]
    road: np.ndarray  # (H, W) bool: the carriageway


def _centres(rng: np.random.Generator, extent: float, spacing: tuple[float, float]) -> list[float]:
    out = []
    pos = rng.uniform(0.3, 0.6) * spacing[0]
    while pos < extent - 0.3 * spacing[0]:
        out.append(float(pos))
        pos += rng.uniform(*spacing)
    return out


def lay_streets(rng: np.random.Generator, grid: Grid, roads: RoadSpec) -> StreetMap:
    w, h = grid.size_m
    streets = [Street("y", c, float(rng.uniform(*roads.width_m))) for c in _centres(rng, w, roads.spacing_m)]
    streets += [Street("x", c, float(rng.uniform(*roads.width_m))) for c in _centres(rng, h, roads.spacing_m)]
    gx, gy = grid.centres()
    road = np.zeros(grid.shape, dtype=bool)
    for s in streets:
        lo, hi = s.edges()
        coord = gx if s.axis == "y" else gy
        road |= (coord >= lo) & (coord <= hi)
    xs = [0.0] + [e for s in streets if s.axis == "y" for e in s.edges()] + [w]
    ys = [0.0] + [e for s in streets if s.axis == "x" for e in s.edges()] + [h]
    blocks = []
    for i in range(0, len(xs), 2):
        for j in range(0, len(ys), 2):
            x0, x1, y0, y1 = xs[i], xs[i + 1], ys[j], ys[j + 1]
            if x1 - x0 > 8.0 and y1 - y0 > 8.0:
                blocks.append(Block(x0, x1, y0, y1, bool(rng.random() < roads.park_fraction)))
    return StreetMap(tuple(streets), tuple(blocks), road)
