"""Height and terrain-class fields: smooth noise, open ground, patches, ponds, trenches and ridges."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RectBivariateSpline

from .grid import Grid
from .spec import GroundSpec, PatchSpec, ReliefSpec, WaterSpec


def smooth_noise(rng: np.random.Generator, grid: Grid, wavelength: float) -> np.ndarray:
    """Zero-mean, unit-std smooth noise whose features are about `wavelength` metres across.

    White noise on a lattice of spacing wavelength/2, interpolated by a bicubic spline.
    """
    step = max(wavelength / 2.0, grid.resolution)
    w, h = grid.size_m
    nx, ny = int(np.ceil(w / step)) + 4, int(np.ceil(h / step)) + 4
    lattice = rng.standard_normal((nx, ny))
    lx = grid.origin[0] + (np.arange(nx) - 1.5) * step
    ly = grid.origin[1] + (np.arange(ny) - 1.5) * step
    spline = RectBivariateSpline(lx, ly, lattice, kx=3, ky=3)
    xs = grid.origin[0] + (np.arange(grid.shape[1]) + 0.5) * grid.resolution
    ys = grid.origin[1] + (np.arange(grid.shape[0]) + 0.5) * grid.resolution
    field = spline(xs, ys).T  # spline is indexed (x, y); grids are (row=y, col=x)
    field -= field.mean()
    return field / max(float(field.std()), 1e-9)


def ground_heights(rng: np.random.Generator, grid: Grid, ground: GroundSpec) -> np.ndarray:
    heights = np.zeros(grid.shape)
    if ground.hill_amplitude_m > 0:
        heights += ground.hill_amplitude_m * smooth_noise(rng, grid, ground.hill_wavelength_m)
    if ground.roughness_m > 0:
        heights += ground.roughness_m * smooth_noise(rng, grid, ground.roughness_wavelength_m)
    return heights


def lay_patches(
    rng: np.random.Generator,
    grid: Grid,
    terrain: np.ndarray,
    heights: np.ndarray,
    open_ground: np.ndarray,
    patch: PatchSpec,
    class_index: int,
) -> None:
    """Turn the `coverage` fraction of open ground with the highest noise value into `class_index`."""
    if patch.coverage <= 0 or not open_ground.any():
        return
    field = smooth_noise(rng, grid, patch.wavelength_m)
    threshold = np.quantile(field[open_ground], 1.0 - patch.coverage)
    mask = open_ground & (field >= threshold)
    terrain[mask] = class_index
    if patch.sink_m:
        # sink smoothly from the patch edge so the hollow has no cliff
        depth = np.clip((field - threshold) / 0.3, 0.0, 1.0)
        heights -= patch.sink_m * np.where(mask, depth, 0.0)


@dataclass(frozen=True)
class Pond:
    x: float
    y: float
    radius: float  # mean radius of the deep part
    margin: float  # width of the shallow rim


def pond_shape(rng: np.random.Generator, grid: Grid, pond: Pond) -> tuple[slice, slice, np.ndarray]:
    """Normalised radius rho (deep where rho < 1) of an irregular pond in its window."""
    reach = 1.4 * pond.radius + pond.margin
    rows, cols, gx, gy = grid.window(pond.x, pond.y, reach)
    dx, dy = gx - pond.x, gy - pond.y
    angle = np.arctan2(dy, dx)
    wobble = np.ones_like(angle)
    for k in (2, 3, 5):  # a few angular harmonics make the shoreline irregular
        wobble += rng.uniform(0.04, 0.12) * np.sin(k * angle + rng.uniform(0, 2 * np.pi))
    rho = np.hypot(dx, dy) / (pond.radius * wobble)
    return rows, cols, rho


def lay_ponds(
    rng: np.random.Generator,
    grid: Grid,
    terrain: np.ndarray,
    heights: np.ndarray,
    water: WaterSpec,
    deep_index: int,
    shallow_index: int,
    edge_margin: float,
) -> list[Pond]:
    """Deep water with a shallow rim, sunk into a smooth basin; ponds do not touch each other."""
    ponds: list[Pond] = []
    w, h = grid.size_m
    for _ in range(water.count * 20):
        if len(ponds) == water.count:
            break
        radius = rng.uniform(*water.radius_m)
        margin = rng.uniform(*water.shallow_margin_m)
        lo = edge_margin + radius * 0.5
        x, y = rng.uniform(lo, w - lo), rng.uniform(lo, h - lo)
        if any(
            np.hypot(x - p.x, y - p.y) < 1.4 * (radius + p.radius) + margin + p.margin + 8.0 for p in ponds
        ):
            continue
        ponds.append(Pond(float(x), float(y), float(radius), float(margin)))
    for pond in ponds:
        rows, cols, rho = pond_shape(rng, grid, pond)
        rim = 1.0 + pond.margin / pond.radius
        sub_t, sub_h = terrain[rows, cols], heights[rows, cols]
        sub_t[rho < rim] = shallow_index
        sub_t[rho < 1.0] = deep_index
        # basin: shallow slope across the rim, deepest in the middle
        depth = water.depth_m * np.clip((rim - rho) / rim, 0.0, 1.0) ** 0.7
        sub_h -= depth
    return ponds


@dataclass(frozen=True)
class Relief:
    """A trench or ridge: a straight band with steep sides, tapered ends and one ground-level gap."""

    profile: str  # "trench" | "ridge"
    x: float  # centre
    y: float
    angle: float  # direction of its length
    length: float
    width: float
    height: float
    gap_at: float  # along-band coordinate of the gap centre (0 = band centre)
    gap_width: float

    @property
    def direction(self) -> np.ndarray:
        return np.array([np.cos(self.angle), np.sin(self.angle)])

    def endpoints(self) -> tuple[np.ndarray, np.ndarray]:
        c, d = np.array([self.x, self.y]), self.direction
        return c - 0.5 * self.length * d, c + 0.5 * self.length * d


WALL_M = 0.4  # horizontal run of a trench wall / ridge flank: steep enough to stop a wheel
END_TAPER_M = 5.0  # the band's depth ramps from zero over this at each end: a shallow end
GAP_TAPER_M = 1.0


def carve_relief(grid: Grid, heights: np.ndarray, relief: Relief) -> None:
    reach = 0.5 * relief.length + relief.width + 1.0
    rows, cols, gx, gy = grid.window(relief.x, relief.y, reach)
    c, s = np.cos(relief.angle), np.sin(relief.angle)
    dx, dy = gx - relief.x, gy - relief.y
    along = c * dx + s * dy
    across = -s * dx + c * dy
    side = np.clip((0.5 * relief.width - np.abs(across)) / WALL_M, 0.0, 1.0)
    ends = np.clip((0.5 * relief.length - np.abs(along)) / END_TAPER_M, 0.0, 1.0)
    gap = np.clip((np.abs(along - relief.gap_at) - 0.5 * relief.gap_width) / GAP_TAPER_M, 0.0, 1.0)
    sign = -1.0 if relief.profile == "trench" else 1.0
    heights[rows, cols] += sign * relief.height * side * ends * gap


def draw_relief(rng: np.random.Generator, spec: ReliefSpec, x: float, y: float, angle: float) -> Relief:
    """A band along `angle` passing through (x, y) somewhere in its middle half.

    The gap lies `gap_offset_m` from (x, y), so a planner that drives straight through (x, y)
    (where the route crosses) meets the band, and must find the gap or an end.
    """
    length = float(rng.uniform(*spec.length_m))
    cross_at = float(rng.uniform(-0.25, 0.25) * length)  # where (x, y) lies along the band
    d = np.array([np.cos(angle), np.sin(angle)])
    cx, cy = np.array([x, y]) - cross_at * d
    half = 0.5 * length - END_TAPER_M
    side = float(rng.choice([-1.0, 1.0]))
    gap_at = float(np.clip(cross_at + side * rng.uniform(*spec.gap_offset_m), -half, half))
    return Relief(
        spec.profile,
        float(cx),
        float(cy),
        float(angle),
        length,
        float(rng.uniform(*spec.width_m)),
        float(rng.uniform(*spec.height_m)),
        gap_at,
        float(rng.uniform(*spec.gap_m)),
    )
