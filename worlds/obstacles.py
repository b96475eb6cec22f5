"""Obstacle placement. Each placement rule of the spec (``placement = ...``) is one function here.

* ``block``: houses in rows of lots inside each non-park street block, set back from the road.
* ``block_edge``: walls along block edges, broken by openings.
* ``roadside``: a slot every ``spacing_m`` along both edges of every street (lamps on the kerb,
  parked cars inside the carriageway), each filled with probability ``density``.
* ``scatter``: ``density`` per 1000 m^2 of the allowed terrain classes.
* ``route``: ``density`` per 100 m of route, ``offset_m`` to either side of the straight legs.
* ``route_crossing``: lines of segments (fences) across the legs, with an opening ``offset_m``
  from where the route crosses.

No obstacle overlaps another, stands in deep water, or comes within the spec's clearances of
the start, the goal or a waypoint, so a local planner always has a way around.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from .grid import Grid, footprint
from .spec import ObstacleSpec, RouteSpec
from .streets import StreetMap
from .world import Obstacle

GAP_BETWEEN_M = 0.3  # the least free space kept between two obstacles


@dataclass
class Site:
    """What placement rules read, and the obstacles placed so far."""

    grid: Grid
    terrain: np.ndarray
    class_names: tuple[str, ...]
    deep: np.ndarray  # bool
    route_spec: RouteSpec
    streets: StreetMap | None = None
    road_class: int | None = None
    waypoints: np.ndarray | None = None
    obstacles: list[Obstacle] = field(default_factory=list)
    taken: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.taken = np.zeros(self.grid.shape, dtype=bool)

    def clear_of_route(self, ob: Obstacle) -> bool:
        if self.waypoints is None:
            return True
        d = np.linalg.norm(self.waypoints - np.array([ob.x, ob.y]), axis=1) - ob.footprint_radius
        ends = min(d[0], d[-1])
        return bool(
            d.min() >= self.route_spec.waypoint_clearance_m and ends >= self.route_spec.goal_clearance_m
        )

    def try_add(self, group: list[Obstacle], gap: float = GAP_BETWEEN_M) -> bool:
        """Add the obstacles (all or none) if they stay inside the map, clear of each other, of
        deep water and of the route's keep-clear circles."""
        for ob in group:
            if not self.grid.contains(ob.x, ob.y, ob.footprint_radius):
                return False
            centre = self.grid.cell(ob.x, ob.y)
            if self.taken[centre] or self.deep[centre] or not self.clear_of_route(ob):
                return False
            rows, cols, mask = footprint(self.grid, ob, max(gap, GAP_BETWEEN_M))
            if np.any(self.taken[rows, cols] & mask):
                return False
        for ob in group:
            rows, cols, mask = footprint(self.grid, ob)
            self.taken[rows, cols] |= mask
        self.obstacles.extend(group)
        return True


def _make(
    kind: str,
    spec: ObstacleSpec,
    rng: np.random.Generator,
    x: float,
    y: float,
    yaw: float,
    length: float | None = None,
) -> Obstacle:
    height = float(rng.uniform(*spec.height_m))
    if spec.shape == "cylinder":
        r = float(rng.uniform(*spec.radius_m))
        size = (r, r, height)
    else:
        size = (
            float(length if length is not None else rng.uniform(*spec.length_m)),
            float(rng.uniform(*spec.width_m)),
            height,
        )
    # a little colour variation so the camera sees textures, not flat blobs
    tint = np.clip(np.array(spec.color) * rng.uniform(0.9, 1.1), 0.0, 1.0)
    return Obstacle(
        kind,
        spec.shape,
        float(x),
        float(y),
        float(yaw),
        size,
        (float(tint[0]), float(tint[1]), float(tint[2])),
        spec.coarse,
    )


def place_block(site: Site, rng: np.random.Generator, kind: str, spec: ObstacleSpec) -> None:
    """Houses in rows of lots inside each non-park block (inset by the setback `offset_m`):
    rows run along the block's long side, `spacing_m` apart, each lot built with probability
    `density`."""
    assert site.streets is not None
    depth = spec.width_m[1]
    for block in site.streets.blocks:
        if block.park:
            continue
        setback = rng.uniform(*spec.offset_m)
        x0, x1, y0, y1 = block.x0 + setback, block.x1 - setback, block.y0 + setback, block.y1 - setback
        along_x = (x1 - x0) >= (y1 - y0)
        long_lo, long_hi, short_lo, short_hi = (x0, x1, y0, y1) if along_x else (y0, y1, x0, x1)
        rows = int((short_hi - short_lo + spec.spacing_m[0]) // (depth + spec.spacing_m[0]))
        if rows < 1:
            continue
        pitch = (short_hi - short_lo - depth) / max(rows - 1, 1)  # spread rows over the block
        for r in range(rows):
            row_mid = short_lo + 0.5 * depth + r * pitch
            t = long_lo + rng.uniform(0.0, spec.spacing_m[1])
            while True:
                ob = _make(kind, spec, rng, 0.0, 0.0, 0.0 if along_x else 0.5 * np.pi)
                length, width = ob.size[0], ob.size[1]
                if t + length > long_hi:
                    break
                mid = t + 0.5 * length
                across = row_mid + rng.uniform(-0.5, 0.5) * (depth - width)
                x, y = (mid, across) if along_x else (across, mid)
                if rng.random() < spec.density:
                    site.try_add([replace(ob, x=float(x), y=float(y))])
                t += length + rng.uniform(*spec.spacing_m)


def place_block_edge(site: Site, rng: np.random.Generator, kind: str, spec: ObstacleSpec) -> None:
    assert site.streets is not None
    for block in site.streets.blocks:
        for start, d, n in block.sides():
            if rng.random() >= spec.density:
                continue
            side = block.width if abs(d[0]) > 0.5 else block.depth
            inset = rng.uniform(*spec.offset_m)
            t = inset + rng.uniform(*spec.gap_m)
            yaw = float(np.arctan2(d[1], d[0]))
            while True:
                length = rng.uniform(*spec.length_m)
                if t + length > side - inset:
                    break
                centre = start + d * (t + 0.5 * length) + n * inset
                site.try_add([_make(kind, spec, rng, centre[0], centre[1], yaw, length)])
                t += length + rng.uniform(*spec.gap_m)


def place_roadside(site: Site, rng: np.random.Generator, kind: str, spec: ObstacleSpec) -> None:
    assert site.streets is not None
    w, h = site.grid.size_m
    streets = site.streets.streets
    for street in streets:
        extent = w if street.axis == "x" else h
        crossing = [s for s in streets if s.axis != street.axis]
        for edge, outward in (
            (street.centre - 0.5 * street.width, -1.0),
            (street.centre + 0.5 * street.width, 1.0),
        ):
            along = rng.uniform(0.0, spec.spacing_m[0])
            while along < extent:
                offset = rng.uniform(*spec.offset_m)
                across = edge + outward * offset
                along_j = along + rng.uniform(-1.0, 1.0)
                x, y = (along_j, across) if street.axis == "x" else (across, along_j)
                yaw = 0.0 if street.axis == "x" else 0.5 * np.pi
                ob = _make(kind, spec, rng, x, y, yaw)
                reach = ob.footprint_radius + 1.0
                # keep slots out of intersections: no kerb post or parked car in a crossing street
                in_crossing = any(abs(along_j - s.centre) < 0.5 * s.width + reach for s in crossing)
                if not in_crossing and rng.random() < spec.density:
                    site.try_add([ob])
                along += rng.uniform(*spec.spacing_m)


def _allowed_cells(site: Site, spec: ObstacleSpec) -> np.ndarray:
    if spec.terrains:
        idx = [site.class_names.index(t) for t in spec.terrains]
        return np.isin(site.terrain, idx) & ~site.deep
    banned = [i for i, n in enumerate(site.class_names) if "water" in n]
    if site.road_class is not None:
        banned.append(site.road_class)
    return ~np.isin(site.terrain, banned) & ~site.deep


def place_scatter(site: Site, rng: np.random.Generator, kind: str, spec: ObstacleSpec) -> None:
    allowed = np.flatnonzero(_allowed_cells(site, spec).ravel())
    if allowed.size == 0:
        return
    res = site.grid.resolution
    count = int(round(spec.density * allowed.size * res * res / 1000.0))
    cells = rng.choice(allowed, size=count, replace=True)
    iy, ix = np.divmod(cells, site.grid.shape[1])
    xs = (ix + rng.uniform(0, 1, count)) * res + site.grid.origin[0]
    ys = (iy + rng.uniform(0, 1, count)) * res + site.grid.origin[1]
    for x, y in zip(xs, ys, strict=True):
        site.try_add([_make(kind, spec, rng, x, y, rng.uniform(0, np.pi))])


def _route_legs(waypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    return seg, np.concatenate([[0.0], np.cumsum(seg)])


def point_on_route(waypoints: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """Point at arc length s along the polyline, and the unit direction of its leg."""
    seg, cum = _route_legs(waypoints)
    k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
    d = (waypoints[k + 1] - waypoints[k]) / max(seg[k], 1e-9)
    return waypoints[k] + (s - cum[k]) * d, d


def crossing_point(rng: np.random.Generator, waypoints: np.ndarray) -> tuple[np.ndarray, float]:
    """A point in the middle part of a random leg and an angle roughly across that leg."""
    seg, cum = _route_legs(waypoints)
    k = int(rng.integers(len(seg)))
    p, d = point_on_route(waypoints, cum[k] + rng.uniform(0.3, 0.7) * seg[k])
    angle = float(np.arctan2(d[1], d[0]) + 0.5 * np.pi + rng.uniform(-0.5, 0.5))
    return p, angle


def place_route(site: Site, rng: np.random.Generator, kind: str, spec: ObstacleSpec) -> None:
    assert site.waypoints is not None
    _, cum = _route_legs(site.waypoints)
    allowed = _allowed_cells(site, spec) if spec.terrains else ~site.deep
    count = int(round(spec.density * cum[-1] / 100.0))
    placed = 0
    for _ in range(count * 8):
        if placed == count:
            break
        p, d = point_on_route(site.waypoints, rng.uniform(0.0, cum[-1]))
        normal = np.array([-d[1], d[0]])
        q = p + normal * rng.choice([-1.0, 1.0]) * rng.uniform(*spec.offset_m)
        if not allowed[site.grid.cell(*q)]:
            continue
        placed += site.try_add([_make(kind, spec, rng, q[0], q[1], rng.uniform(0, np.pi))])


def place_route_crossing(site: Site, rng: np.random.Generator, kind: str, spec: ObstacleSpec) -> None:
    assert site.waypoints is not None
    _, cum = _route_legs(site.waypoints)
    count = int(round(spec.density * cum[-1] / 100.0))
    placed = 0
    for _ in range(count * 10):
        if placed == count:
            break
        p, angle = crossing_point(rng, site.waypoints)
        u = np.array([np.cos(angle), np.sin(angle)])
        total = rng.uniform(*spec.line_m)
        cross_at = rng.uniform(-0.25, 0.25) * total
        gap = rng.uniform(*spec.gap_m)
        gap_at = cross_at + rng.choice([-1.0, 1.0]) * rng.uniform(*spec.offset_m)
        gap_at = float(np.clip(gap_at, -0.5 * total + gap, 0.5 * total - gap))
        seg_len = 0.5 * (spec.length_m[0] + spec.length_m[1])
        group = []
        t = -0.5 * total
        while t + seg_len <= 0.5 * total + 1e-6:
            mid = t + 0.5 * seg_len
            if abs(mid - gap_at) > 0.5 * (gap + seg_len):
                c = p + (mid - cross_at) * u
                group.append(_make(kind, spec, rng, c[0], c[1], angle, seg_len))
            t += seg_len
        placed += bool(group) and site.try_add(group)


PLACE: dict[str, Callable[[Site, np.random.Generator, str, ObstacleSpec], None]] = {
    "block": place_block,
    "block_edge": place_block_edge,
    "roadside": place_roadside,
    "scatter": place_scatter,
    "route": place_route,
    "route_crossing": place_route_crossing,
}
