"""The privileged expert's global path: A* over the ground-truth fine grid of a World.

Blocked: cells within the robot's half-width plus a margin of any obstacle, deep water, and
cells steeper than the robot can climb. Cost per metre: 1 / (terrain speed factor), plus a
penalty that grows as the clearance to obstacles falls below a comfortable distance, so the
expert keeps away from poles and trunks when it can and squeezes past only when it must.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from rider_bench.geometry import to_frame
from rider_bench.worlds.world import Obstacle, World

# Fraction of full speed the expert drives on each terrain class; unknown classes fall back on friction.
TERRAIN_SPEED = {
    "concrete": 1.0, "asphalt": 1.0, "road": 1.0, "gravel": 0.8, "grass": 0.8, "dirt": 0.75,
    "wet_grass": 0.65, "sand": 0.6, "mud": 0.45, "shallow_water": 0.4, "rough": 0.55, "rock": 0.55,
    "deep_water": 0.0,
}


@dataclass(frozen=True)
class ExpertPathConfig:
    resolution: float = 0.25  # metres per planning cell (the world grid is resampled onto it)
    half_width: float = 0.7  # robot half-width (the Warthog-like base is 1.38 m wide), metres
    margin: float = 0.3  # extra clearance kept from every obstacle, metres
    comfort: float = 1.5  # clearance under which the proximity penalty starts, metres
    proximity_cost: float = 3.0  # extra cost per metre at zero clearance (linear to 0 at `comfort`)
    max_slope: float = 0.45  # rise over run the robot may drive up (about 24 degrees)
    step_slope: float = 0.12  # rise over run of a curb or step edge: costly (it scrapes the base)
    step_cost: float = 6.0  # extra cost per metre over such an edge
    search_margin: float = 12.0  # metres around a segment's bounding box that A* may explore


def terrain_speed_factor(world: World) -> np.ndarray:
    """(n_classes,) speed factor in [0, 1] for each terrain class of `world`."""
    out = []
    for c in world.classes:
        if c.deep_water:
            out.append(0.0)
        elif c.name in TERRAIN_SPEED:
            out.append(TERRAIN_SPEED[c.name])
        else:
            out.append(float(np.clip(c.friction, 0.3, 1.0)) * float(np.clip(1.0 - 5.0 * c.rolling_resistance,
                                                                             0.3, 1.0)))
    return np.asarray(out)


def _rasterize_obstacle(ob: Obstacle, xs: np.ndarray, ys: np.ndarray, grow: float) -> np.ndarray:
    """Cells whose centre lies inside the footprint grown by `grow` (half a cell: thin poles show)."""
    if ob.shape == "cylinder":
        dx, dy = xs - ob.x, ys - ob.y
        return dx * dx + dy * dy <= (ob.size[0] + grow) ** 2
    lx, ly = to_frame(xs, ys, ob.x, ob.y, ob.yaw)
    return (np.abs(lx) <= 0.5 * ob.size[0] + grow) & (np.abs(ly) <= 0.5 * ob.size[1] + grow)


@dataclass
class PlanningGrid:
    """The world resampled to the planning resolution, with costs and obstacle clearance."""

    origin: tuple[float, float]
    resolution: float
    cost: np.ndarray  # (H, W) cost per metre; inf where blocked
    clearance: np.ndarray  # (H, W) metres from the cell centre to the nearest obstacle cell
    speed: np.ndarray  # (H, W) terrain speed factor

    @staticmethod
    def build(world: World, cfg: ExpertPathConfig) -> PlanningGrid:
        x0, x1, y0, y1 = world.extent
        res = cfg.resolution
        w, h = int(np.ceil((x1 - x0) / res)), int(np.ceil((y1 - y0) / res))
        xs = x0 + (np.arange(w) + 0.5) * res
        ys = y0 + (np.arange(h) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        terrain = world.class_at(gx, gy)
        speed = terrain_speed_factor(world)[terrain]

        occupied = np.zeros((h, w), dtype=bool)
        for ob in world.obstacles:
            r = ob.footprint_radius + 0.5
            ix0, ix1 = np.searchsorted(xs, [ob.x - r, ob.x + r])
            iy0, iy1 = np.searchsorted(ys, [ob.y - r, ob.y + r])
            if ix1 <= ix0 or iy1 <= iy0:
                continue
            occupied[iy0:iy1, ix0:ix1] |= _rasterize_obstacle(ob, gx[iy0:iy1, ix0:ix1], gy[iy0:iy1, ix0:ix1],
                                                                    0.5 * res)
        # Slope from the world's height grid (its own resolution), sampled onto the planning grid.
        gy_h, gx_h = np.gradient(world.heights.astype(np.float64), world.resolution)
        slope_world = np.hypot(gx_h, gy_h)
        iy, ix = world.cell_of(gx, gy)
        slope = slope_world[iy, ix]
        # Ground too steep to drive is kept clear of like an obstacle: blocking only the centre's
        # cell let plans run along a trench's lip with the wheels 0.7 m to the side over it
        # (docs/worlds.md, "Generated variants the privileged expert finishes").
        occupied |= slope > cfg.max_slope

        no_obstacle = np.full((h, w), 1e3)
        clearance = ndimage.distance_transform_edt(~occupied) * res if occupied.any() else no_obstacle

        blocked = (clearance < cfg.half_width + cfg.margin) | (speed <= 0.0) | (slope > cfg.max_slope)
        prox = cfg.proximity_cost * np.clip(1.0 - (clearance - cfg.half_width) / cfg.comfort, 0.0, 1.0)
        cost = 1.0 / np.maximum(speed, 0.05) + prox + 2.0 * slope + cfg.step_cost * (slope > cfg.step_slope)
        cost[blocked] = np.inf
        return PlanningGrid(origin=(x0, y0), resolution=res, cost=cost, clearance=clearance, speed=speed)

    def cell(self, p: np.ndarray) -> tuple[int, int]:
        h, w = self.cost.shape
        ix = int(np.clip((p[0] - self.origin[0]) / self.resolution, 0, w - 1))
        iy = int(np.clip((p[1] - self.origin[1]) / self.resolution, 0, h - 1))
        return iy, ix

    def centre(self, iy: np.ndarray, ix: np.ndarray) -> np.ndarray:
        return np.c_[self.origin[0] + (np.asarray(ix) + 0.5) * self.resolution,
                     self.origin[1] + (np.asarray(iy) + 0.5) * self.resolution]

    def nearest_free(self, p: np.ndarray, radius: float = 4.0) -> tuple[int, int] | None:
        """The free cell nearest to `p` within `radius` metres (None if there is none)."""
        iy, ix = self.cell(p)
        if np.isfinite(self.cost[iy, ix]):
            return iy, ix
        r = int(np.ceil(radius / self.resolution))
        h, w = self.cost.shape
        y0, y1, x0, x1 = max(iy - r, 0), min(iy + r + 1, h), max(ix - r, 0), min(ix + r + 1, w)
        free = np.isfinite(self.cost[y0:y1, x0:x1])
        if not free.any():
            return None
        yy, xx = np.nonzero(free)
        k = int(np.argmin((yy + y0 - iy) ** 2 + (xx + x0 - ix) ** 2))
        return int(yy[k] + y0), int(xx[k] + x0)

    def astar(self, start: tuple[int, int], goal: tuple[int, int],
              margin_cells: int) -> list[tuple[int, int]] | None:
        """8-connected A* inside the bounding box of start and goal grown by `margin_cells`."""
        h, w = self.cost.shape
        y0 = max(min(start[0], goal[0]) - margin_cells, 0)
        y1 = min(max(start[0], goal[0]) + margin_cells + 1, h)
        x0 = max(min(start[1], goal[1]) - margin_cells, 0)
        x1 = min(max(start[1], goal[1]) + margin_cells + 1, w)
        cost = self.cost[y0:y1, x0:x1]
        bh, bw = cost.shape
        sy, sx = start[0] - y0, start[1] - x0
        ty, tx = goal[0] - y0, goal[1] - x0
        g = np.full(bh * bw, np.inf)
        parent = np.full(bh * bw, -1, dtype=np.int64)
        closed = np.zeros(bh * bw, dtype=bool)
        flat_cost = cost.ravel()
        min_cost = float(np.min(cost[np.isfinite(cost)])) if np.isfinite(cost).any() else 1.0
        start_i, goal_i = sy * bw + sx, ty * bw + tx
        g[start_i] = 0.0
        steps = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
        step_len = [float(np.hypot(a, b)) for a, b in steps]
        heap = [(0.0, start_i)]
        while heap:
            _, i = heapq.heappop(heap)
            if closed[i]:
                continue
            if i == goal_i:
                break
            closed[i] = True
            cy, cx = divmod(i, bw)
            gi = g[i]
            for (dy, dx), length in zip(steps, step_len, strict=True):
                ny, nx = cy + dy, cx + dx
                if ny < 0 or ny >= bh or nx < 0 or nx >= bw:
                    continue
                j = ny * bw + nx
                cj = flat_cost[j]
                if closed[j] or cj == np.inf:
                    continue
                ng = gi + length * 0.5 * (flat_cost[i] + cj)
                if ng < g[j]:
                    g[j] = ng
                    parent[j] = i
                    hdist = np.hypot(ny - ty, nx - tx) * min_cost
                    heapq.heappush(heap, (ng + hdist, j))
        if not np.isfinite(g[goal_i]):
            return None
        path = []
        i = goal_i
        while i != -1:
            cy, cx = divmod(int(i), bw)
            path.append((cy + y0, cx + x0))
            i = parent[i]
        return path[::-1]


def plan_route_path(grid: PlanningGrid, start: np.ndarray, waypoints: np.ndarray,
                    cfg: ExpertPathConfig) -> np.ndarray:
    """A world-frame path (M, 2) from `start` through every waypoint, segment by segment.

    A waypoint inside an obstacle's inflated footprint is replaced by the nearest free cell; a
    segment A* cannot solve (should not happen: the generator checks a fine path exists) falls
    back on a straight line so the expert still drives on.
    """
    margin = int(np.ceil(cfg.search_margin / cfg.resolution))
    points = [np.asarray(start, dtype=float)]
    current = grid.nearest_free(points[0])
    for wp in np.asarray(waypoints, dtype=float):
        target = grid.nearest_free(wp)
        cells = None
        if current is not None and target is not None:
            cells = grid.astar(current, target, margin)
            if cells is None:
                cells = grid.astar(current, target, 4 * margin)
        if cells is None:
            points.append(wp)
        else:
            iy, ix = zip(*cells, strict=True)
            points.extend(grid.centre(np.array(iy), np.array(ix))[1:])
        current = target if target is not None else current
    path = np.vstack(points)
    keep = np.r_[True, np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-6]
    return smooth_path(path[keep])


def smooth_path(path: np.ndarray, passes: int = 3) -> np.ndarray:
    """Light moving-average smoothing of the grid staircase; ends stay fixed."""
    p = path.copy()
    if len(p) < 5:
        return p
    for _ in range(passes):
        p[1:-1] = 0.25 * p[:-2] + 0.5 * p[1:-1] + 0.25 * p[2:]
    return p
