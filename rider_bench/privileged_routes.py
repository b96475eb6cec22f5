"""Training routes drawn from privileged ground truth: for training only, never for scoring.

The benchmark's own routes come from the world generator. Learners that drove one route over and
over overfit it (RIDER's first run drove 60-m stretches of the one train route, each metre about
12 times), so training episodes get fresh routes across the whole section instead: a start on free
ground anywhere (at least `START_CLEARANCE` from every obstacle on the expert's planning grid), a
goal some tens of metres away, the ground-truth A* path between them thinned to waypoints. The
World returned is the section's own (same arrays: a PyBullet scene and the planning grid built
for it stay valid) with the new route and a start heading along it.

Two samplers, kept draw for draw as they were written, so the shipped checkpoints' data can be
regenerated exactly:

* :class:`RouteSampler` (RIDER's collection, ``RiderNavEnv(route_sampling="map")``): one route per
  call, goal 0.6-1.15 x `route_length` away; falls back on a stretch of the section's route.
* :func:`random_routes` (TRAL/ECGM demonstrations and rollouts): `count` routes from one seed, goal
  0.7-1.2 x `route_length` away, detours over `MAX_DETOUR` redrawn; raises when it finds too few.

The planning grid comes from the privileged expert (``rider_bench.methods.expert``), imported when
a sampler is built so that importing this module (and the Gym env) stays light.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from rider_bench.geometry import Polyline
from rider_bench.worlds.world import World

if TYPE_CHECKING:
    from rider_bench.methods.expert.path import ExpertPathConfig, PlanningGrid

WAYPOINT_SPACING = 10.0  # metres between route waypoints (the protocol routes use 15-30 m)
START_CLEARANCE = 1.6  # metres from a start or goal cell to any obstacle (the body is 1.5 x 1.38 m)
GRID_RESOLUTION = 0.5  # coarser than the expert's own 0.25 m: sampling, not driving
MAX_DETOUR = 2.0  # random_routes: A* path length / straight-line distance above which a pair is redrawn


def grid_config() -> ExpertPathConfig:
    from rider_bench.methods.expert.path import ExpertPathConfig

    return ExpertPathConfig(resolution=GRID_RESOLUTION)


def build_grid(world: World) -> PlanningGrid:
    from rider_bench.methods.expert.path import PlanningGrid

    return PlanningGrid.build(world, grid_config())


# -- stretches of the section's own route (the fallback) -------------------------------------------
@dataclass(frozen=True)
class RouteSegment:
    """Which part of a route an episode drives: waypoints `first`..`last` (inclusive)."""

    first: int
    last: int


def sample_segment(route: np.ndarray, length: float, rng: np.random.Generator) -> RouteSegment:
    """A random run of consecutive waypoints covering about `length` metres (at least one leg)."""
    seg = np.linalg.norm(np.diff(route, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    # Starts from which `length` metres of route remain; if none, start at the beginning.
    starts = np.flatnonzero(cum[-1] - cum[:-1] >= length)
    first = int(rng.choice(starts)) if starts.size else 0
    last = int(np.searchsorted(cum, cum[first] + length))
    return RouteSegment(first, min(max(last, first + 1), len(route) - 1))


def world_for_segment(world: World, segment: RouteSegment) -> World:
    """`world.stretch` from waypoint `segment.first` to `segment.last` (its clearance rule may move
    either end a little along the route)."""
    cum = Polyline(world.route).cum
    return world.stretch(float(cum[segment.first]), float(cum[segment.last] - cum[segment.first]))


def _with_route(world: World, route: np.ndarray) -> World:
    d = route[1] - route[0]
    return replace(world, route=route, start_yaw=float(np.arctan2(d[1], d[0])))


# -- RIDER's collection and the Gym env --------------------------------------------------------------
class RouteSampler:
    """Fresh random routes across `world`, one per :meth:`sample`.

    `whole_map=False` (or a section with under 10 free cells, or 8 failed draws) gives a random
    stretch of the section's own route instead.
    """

    def __init__(self, world: World, route_length: float, rng: np.random.Generator,
                 whole_map: bool = True) -> None:
        self.world = world
        self.route_length = route_length
        self.rng = rng
        self.grid = build_grid(world) if whole_map else None
        if self.grid is not None:
            free = np.isfinite(self.grid.cost) & (self.grid.clearance >= START_CLEARANCE)
            self.free_cells = np.argwhere(free)
            self.free_centres = self.grid.centre(self.free_cells[:, 0], self.free_cells[:, 1])
            if len(self.free_cells) < 10:
                self.grid = None

    def sample(self, rng: np.random.Generator | None = None) -> World:
        """The section's world with a fresh random route (and its start heading). `rng` overrides
        the sampler's own generator (the Gym env's is replaced at every seeded reset)."""
        rng = self.rng if rng is None else rng
        if self.grid is not None:
            for _ in range(8):
                route = self._random_route(rng)
                if route is not None:
                    return _with_route(self.world, route)
        return world_for_segment(self.world, sample_segment(self.world.route, self.route_length, rng))

    def _random_route(self, rng: np.random.Generator) -> np.ndarray | None:
        grid = self.grid
        assert grid is not None
        k = int(rng.integers(len(self.free_cells)))
        start = tuple(self.free_cells[k])
        far = np.linalg.norm(self.free_centres - self.free_centres[k], axis=1)
        lo, hi = 0.6 * self.route_length, 1.15 * self.route_length
        candidates = np.flatnonzero((far >= lo) & (far <= hi))
        if candidates.size == 0:
            return None
        goal = tuple(self.free_cells[int(rng.choice(candidates))])
        cells = grid.astar(start, goal, int(10.0 / grid.resolution))
        if cells is None or len(cells) < 4:
            return None
        iy, ix = zip(*cells, strict=True)
        path = grid.centre(np.array(iy), np.array(ix))
        arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
        keep = np.searchsorted(arc, np.arange(0.0, arc[-1], WAYPOINT_SPACING))
        waypoints = np.vstack([path[keep], path[-1:]])
        return waypoints[np.r_[True, np.linalg.norm(np.diff(waypoints, axis=0), axis=1) > 1.0]]


# -- the LfD demonstrations ----------------------------------------------------------------------------
def random_routes(world: World, count: int, route_length: float, seed: int) -> list[World]:
    """`count` copies of `world`, each with its own random route of about `route_length` metres."""
    grid = build_grid(world)
    free = np.argwhere(np.isfinite(grid.cost) & (grid.clearance >= START_CLEARANCE))
    if len(free) < 2:
        raise ValueError(f"{world.name}/{world.section}: no free ground to start random routes on")
    centres = grid.centre(free[:, 0], free[:, 1])
    rng = np.random.default_rng(seed)
    worlds: list[World] = []
    for _ in range(50 * count):
        if len(worlds) == count:
            break
        route = _one_route(grid, free, centres, route_length, rng)
        if route is not None:
            worlds.append(_with_route(world, route))
    if len(worlds) < count:
        raise ValueError(f"{world.name}/{world.section}: found {len(worlds)} of {count} random routes")
    return worlds


def _one_route(grid: PlanningGrid, free: np.ndarray, centres: np.ndarray, length: float,
               rng: np.random.Generator) -> np.ndarray | None:
    k = int(rng.integers(len(free)))
    far = np.linalg.norm(centres - centres[k], axis=1)
    candidates = np.flatnonzero((far >= 0.7 * length) & (far <= 1.2 * length))
    if candidates.size == 0:
        return None
    j = int(rng.choice(candidates))
    cells = grid.astar(tuple(free[k]), tuple(free[j]), int(10.0 / grid.resolution))
    if cells is None:
        return None
    path = grid.centre(*np.asarray(cells).T)
    line = Polyline(path)
    if line.length > MAX_DETOUR * far[j]:
        return None
    n = max(int(np.ceil(line.length / WAYPOINT_SPACING)), 1)
    return np.asarray([line.point_at(s) for s in np.linspace(0.0, line.length, n + 1)], dtype=np.float64)
