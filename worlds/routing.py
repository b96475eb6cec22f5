"""The route: A* on a coarse "satellite" map that knows only large obstacles, then waypoints.

The coarse map sees houses (obstacles marked ``coarse``) and deep water, nothing else: lamps,
trees, fences, trenches and slopes are left for the local planner. After the rest of the world
is laid out, :func:`check_route` confirms on the fine grid that every leg between waypoints can
be driven by a robot of the spec's radius; the generator tries the next seed if not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .grid import Grid, footprint
from .spec import RouteSpec
from .world import World


class RouteError(RuntimeError):
    """No acceptable route for this seed (the generator moves on to the next seed)."""


@dataclass(frozen=True)
class CoarseMap:
    resolution: float
    shape: tuple[int, int]
    cost: np.ndarray  # (h, w) route cost per metre of each cell
    blocked: np.ndarray  # (h, w) bool: obstacle or water, grown by the A* margin, plus the border
    clearance: np.ndarray  # (h, w) metres from the nearest obstacle or water cell

    def centre(self, flat: np.ndarray) -> np.ndarray:
        iy, ix = np.divmod(flat, self.shape[1])
        return np.stack([(ix + 0.5) * self.resolution, (iy + 0.5) * self.resolution], axis=-1)

    def flat_index(self, x: float, y: float) -> int:
        ix = int(np.clip(x / self.resolution, 0, self.shape[1] - 1))
        iy = int(np.clip(y / self.resolution, 0, self.shape[0] - 1))
        return iy * self.shape[1] + ix


def coarse_map(grid: Grid, cost_fine: np.ndarray, hard_fine: np.ndarray, route: RouteSpec) -> CoarseMap:
    """Pool the fine grid into coarse cells: mean cost; blocked if any fine cell is hard."""
    k = max(int(round(route.coarse_resolution_m / grid.resolution)), 1)
    h, w = grid.shape[0] // k, grid.shape[1] // k
    cost = cost_fine[: h * k, : w * k].reshape(h, k, w, k).mean(axis=(1, 3))
    hard = hard_fine[: h * k, : w * k].reshape(h, k, w, k).any(axis=(1, 3))
    res = k * grid.resolution
    clearance = ndimage.distance_transform_edt(~hard) * res
    blocked = clearance < route.coarse_margin_m
    edge = int(np.ceil(route.edge_margin_m / res))
    blocked[:edge, :] = blocked[-edge:, :] = True
    blocked[:, :edge] = blocked[:, -edge:] = True
    return CoarseMap(res, (h, w), cost, blocked, clearance)


def _grid_graph(cmap: CoarseMap, penalty: np.ndarray) -> coo_matrix:
    """8-connected graph over free cells; edge weight = length x mean cell cost x penalty."""
    h, w = cmap.shape
    idx = np.arange(h * w).reshape(h, w)
    weight = cmap.cost * penalty
    free = ~cmap.blocked
    rows, cols, vals = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        ys = slice(0, h - dy)
        xs = slice(max(-dx, 0), w - max(dx, 0))
        ys2 = slice(dy, h)
        xs2 = slice(max(dx, 0), w + min(dx, 0))
        ok = free[ys, xs] & free[ys2, xs2]
        if dx and dy:  # no corner cutting past a blocked cell
            ok &= free[ys, xs2] & free[ys2, xs]
        a, b = idx[ys, xs][ok], idx[ys2, xs2][ok]
        length = cmap.resolution * np.hypot(dx, dy)
        wgt = length * 0.5 * (weight[ys, xs][ok] + weight[ys2, xs2][ok])
        rows += [a, b]
        cols += [b, a]
        vals += [wgt, wgt]
    n = h * w
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def _backtrack(pred: np.ndarray, target: int) -> list[int]:
    out = [target]
    while pred[out[-1]] >= 0:
        out.append(int(pred[out[-1]]))
    return out[::-1]


def plan_coarse_path(rng: np.random.Generator, cmap: CoarseMap, route: RouteSpec) -> np.ndarray:
    """A winding coarse path: shortest-cost legs through random via points, each leg steered away
    from the path so far, until the path is comfortably longer than the target route."""
    free = ~cmap.blocked
    labels, n = ndimage.label(free, structure=np.ones((3, 3)))
    if n == 0:
        raise RouteError("no free space on the coarse map")
    sizes = np.bincount(labels.ravel())[1:]
    main = np.flatnonzero((labels == 1 + int(np.argmax(sizes))).ravel())
    current = int(rng.choice(main))
    path = cmap.centre(np.array([current]))
    length = 0.0
    near_penalty_m = 8.0
    for _leg in range(40):
        if length >= 1.5 * route.length_m:
            break
        # cells near the path so far cost more, so the next leg does not retrace it
        seen = np.zeros(cmap.shape, dtype=bool)
        iy = (path[:, 1] / cmap.resolution).astype(int)
        ix = (path[:, 0] / cmap.resolution).astype(int)
        seen[iy, ix] = True
        near = ndimage.distance_transform_edt(~seen) * cmap.resolution < near_penalty_m
        graph = _grid_graph(cmap, np.where(near, 6.0, 1.0)).tocsr()
        dist, pred = dijkstra(graph, indices=current, return_predecessors=True)
        reach = np.flatnonzero(np.isfinite(dist))
        here = cmap.centre(np.array([current]))[0]
        d = np.linalg.norm(cmap.centre(reach) - here, axis=1)
        cands = reach[(d >= route.leg_m[0]) & (d <= route.leg_m[1])]
        if cands.size == 0:
            raise RouteError("no via point in reach")
        cands = rng.choice(cands, size=min(40, cands.size), replace=False)
        pts = cmap.centre(cands)
        spread = np.min(np.linalg.norm(pts[:, None, :] - path[None, ::4, :], axis=2), axis=1)
        nxt = int(cands[int(np.argmax(spread + rng.uniform(0, 10.0, spread.size)))])
        leg = cmap.centre(np.array(_backtrack(pred, nxt)))
        length += float(np.sum(np.linalg.norm(np.diff(leg, axis=0), axis=1)))
        path = np.vstack([path, leg[1:]])
        current = nxt
    if length < route.length_m:
        raise RouteError(f"coarse path only {length:.0f} m long")
    return path


def _chord_clear(cmap: CoarseMap, a: np.ndarray, b: np.ndarray, clearance: float) -> bool:
    n = max(int(np.linalg.norm(b - a) / (0.5 * cmap.resolution)), 2)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    ix = np.clip((pts[:, 0] / cmap.resolution).astype(int), 0, cmap.shape[1] - 1)
    iy = np.clip((pts[:, 1] / cmap.resolution).astype(int), 0, cmap.shape[0] - 1)
    return bool(np.all(cmap.clearance[iy, ix] >= clearance))


def waypoints_along(
    rng: np.random.Generator, cmap: CoarseMap, path: np.ndarray, route: RouteSpec
) -> np.ndarray:
    """Waypoints on the coarse path, 15-30 m apart (spec spacing), whose straight legs keep clear of
    houses and water; the route is cut where its polyline reaches the target length."""
    lo, hi = route.spacing_m
    wps = [path[0]]
    i = 0
    total = 0.0
    clear = min(route.coarse_margin_m, 1.5)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    while True:
        want = rng.uniform(lo, hi)
        chord = np.linalg.norm(path[i + 1 :] - path[i], axis=1)
        if chord.size == 0 or chord.max() < lo:
            raise RouteError("coarse path ran out before the target length")
        # only points soon along the path: a chord must not skip a loop of the path
        soon = arc[i + 1 :] - arc[i] <= 2.0 * hi
        js = np.flatnonzero((chord >= lo) & (chord <= hi) & soon) + i + 1
        if js.size == 0:
            js = np.array([i + 1 + int(np.argmax(chord >= lo))])
        # prefer the one nearest the wanted spacing whose leg is clear; walk back if needed
        order = js[np.argsort(np.abs(np.linalg.norm(path[js] - path[i], axis=1) - want))]
        j = next((int(j) for j in order if _chord_clear(cmap, path[i], path[j], clear)), int(js.min()))
        step = float(np.linalg.norm(path[j] - path[i]))
        if total + step >= route.length_m:
            remain = route.length_m - total
            if remain < 0.35 * lo:  # a stub of a leg: end at the last waypoint instead
                break
            k = i + 1 + int(np.argmax(chord >= remain))
            wps.append(path[k])
            break
        wps.append(path[j])
        total += step
        i = j
    return np.array(wps, dtype=np.float64)


# ---------------------------------------------------------------- fine-grid feasibility


def step_heights(heights: np.ndarray) -> np.ndarray:
    """Largest height difference from each cell to a 4-neighbour (metres)."""
    step = np.zeros_like(heights)
    dx = np.abs(np.diff(heights, axis=1))
    dy = np.abs(np.diff(heights, axis=0))
    step[:, 1:] = np.maximum(step[:, 1:], dx)
    step[:, :-1] = np.maximum(step[:, :-1], dx)
    step[1:, :] = np.maximum(step[1:, :], dy)
    step[:-1, :] = np.maximum(step[:-1, :], dy)
    return step


def drivable(grid: Grid, hard: np.ndarray, heights: np.ndarray, route: RouteSpec) -> np.ndarray:
    """Cells the robot's centre can occupy: at least robot_radius from any obstacle, deep water
    or cell steeper than max_slope."""
    steep = step_heights(heights) / grid.resolution > route.max_slope
    blocked = hard | steep
    return ndimage.distance_transform_edt(~blocked) * grid.resolution > route.robot_radius_m


def check_route(grid: Grid, free: np.ndarray, waypoints: np.ndarray, route: RouteSpec) -> str | None:
    """None if every leg is drivable within its box grown by detour_window_m, else what failed."""
    eight = np.ones((3, 3), dtype=bool)
    for k in range(len(waypoints) - 1):
        a, b = waypoints[k], waypoints[k + 1]
        ca, cb = grid.cell(*a), grid.cell(*b)
        for name, c in ((f"waypoint {k}", ca), (f"waypoint {k + 1}", cb)):
            if not free[c]:
                return f"{name} at {tuple(np.round(waypoints[k if c is ca else k + 1], 1))} is not drivable"
        pad = int(np.ceil(route.detour_window_m / grid.resolution))
        r0, r1 = max(min(ca[0], cb[0]) - pad, 0), min(max(ca[0], cb[0]) + pad + 1, grid.shape[0])
        c0, c1 = max(min(ca[1], cb[1]) - pad, 0), min(max(ca[1], cb[1]) + pad + 1, grid.shape[1])
        labels, _ = ndimage.label(free[r0:r1, c0:c1], structure=eight)
        if labels[ca[0] - r0, ca[1] - c0] != labels[cb[0] - r0, cb[1] - c0]:
            return f"no drivable way from waypoint {k} to {k + 1}"
    return None


def world_drivable(world: World, route: RouteSpec) -> np.ndarray:
    """The drivable mask of a finished World (deep water, obstacle footprints and steps), for checks."""
    grid = Grid(world.resolution, world.origin, world.shape)
    deep_ids = [i for i, c in enumerate(world.classes) if c.deep_water]
    hard = np.isin(world.terrain, deep_ids)
    for ob in world.obstacles:
        rows, cols, mask = footprint(grid, ob)
        hard[rows, cols] |= mask
    return drivable(grid, hard, world.heights.astype(np.float64), route)
