"""Obstacle geometry as flat numpy arrays: proximity queries and analytic ray hits.

The sensors cast rays against these primitives in numpy instead of PyBullet's
rayTestBatch (which costs several microseconds a ray here); physics uses the very same
boxes and cylinders (scene.py), so what the sensors see is what the robot can hit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rider_bench.sim import kernels
from rider_bench.sim.terrain import TerrainGrid
from rider_bench.worlds.world import Obstacle

SINK = 0.05  # metres an obstacle's bottom sits below the ground at its centre (no floating on slopes)


@dataclass
class RayHits:
    distance: np.ndarray  # (N,) metres, inf where no obstacle is hit
    obstacle: np.ndarray  # (N,) int index into the ObstacleSet, -1 where none
    normal: np.ndarray | None  # (N, 3) world-frame unit normal at the hit (zeros where none)
    axis: np.ndarray | None = None  # (N,) hit face: 0/1 local x/y face or cylinder side, 2 top/bottom


class ObstacleSet:
    """All obstacles of a world, vectorised."""

    use_kernels = True  # False forces the numpy path (used to compare the two)

    def __init__(self, obstacles: tuple[Obstacle, ...], terrain: TerrainGrid) -> None:
        self.items = obstacles
        n = len(obstacles)
        self.count = n
        self.x = np.array([o.x for o in obstacles], dtype=np.float64)
        self.y = np.array([o.y for o in obstacles], dtype=np.float64)
        self.yaw = np.array([o.yaw for o in obstacles], dtype=np.float64)
        self.cos = np.cos(self.yaw)
        self.sin = np.sin(self.yaw)
        self.is_box = np.array([o.shape == "box" for o in obstacles], dtype=bool)
        size = np.array([o.size for o in obstacles], dtype=np.float64).reshape(n, 3)
        # Boxes: half extents; cylinders: radius in hx (hy unused).
        self.hx = np.where(self.is_box, size[:, 0] * 0.5, size[:, 0])
        self.hy = np.where(self.is_box, size[:, 1] * 0.5, size[:, 0])
        self.height = size[:, 2]
        ground = terrain.height(self.x, self.y).astype(np.float64) if n else np.zeros(0)
        self.z0 = ground - SINK
        self.z1 = self.z0 + self.height + SINK
        self.radius = np.where(self.is_box, np.hypot(self.hx, self.hy), self.hx)
        self.color = np.array([o.color for o in obstacles], dtype=np.float32).reshape(n, 3)

    def near(self, x: float, y: float, radius: float) -> np.ndarray:
        """Indices of obstacles whose footprint comes within `radius` of (x, y)."""
        if self.count == 0:
            return np.zeros(0, dtype=np.int64)
        d = np.hypot(self.x - x, self.y - y) - self.radius
        return np.nonzero(d <= radius)[0]

    def surface_distances(self, x: float, y: float, idx: np.ndarray) -> np.ndarray:
        """Ground-plane distance from (x, y) to each obstacle's footprint (0 inside)."""
        dx = x - self.x[idx]
        dy = y - self.y[idx]
        lx = np.abs(self.cos[idx] * dx + self.sin[idx] * dy) - self.hx[idx]
        ly = np.abs(-self.sin[idx] * dx + self.cos[idx] * dy) - self.hy[idx]
        box = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
        cyl = np.maximum(np.hypot(dx, dy) - self.hx[idx], 0.0)
        return np.where(self.is_box[idx], box, cyl)

    def nearest_points(self, x: float, y: float, idx: np.ndarray) -> np.ndarray:
        """(k, 2) closest footprint point of each obstacle to (x, y)."""
        dx = x - self.x[idx]
        dy = y - self.y[idx]
        c, s = self.cos[idx], self.sin[idx]
        lx = np.clip(c * dx + s * dy, -self.hx[idx], self.hx[idx])
        ly = np.clip(-s * dx + c * dy, -self.hy[idx], self.hy[idx])
        box = np.stack([self.x[idx] + c * lx - s * ly, self.y[idx] + s * lx + c * ly], axis=1)
        r = np.maximum(np.hypot(dx, dy), 1e-9)
        cyl = np.stack([self.x[idx] + dx / r * self.hx[idx], self.y[idx] + dy / r * self.hx[idx]], axis=1)
        return np.where(self.is_box[idx, None], box, cyl)

    def cast(self, origin: np.ndarray, dirs: np.ndarray, max_range: float, normals: bool = True,
             bound: np.ndarray | None = None) -> RayHits:
        """First obstacle hit along each unit ray from one origin, within max_range.

        normals=False skips the world normals (the compiled camera shader derives them from `axis`).
        `bound` (per ray) lets the compiled path stop at a known nearer hit, such as the ground;
        hits beyond it may then be missing.
        """
        n = dirs.shape[0]
        dist = np.full(n, np.inf, dtype=np.float64)
        which = np.full(n, -1, dtype=np.int64)
        normal = np.zeros((n, 3), dtype=np.float32)
        idx = self.near(float(origin[0]), float(origin[1]), max_range)
        if idx.size == 0 or n == 0:
            return RayHits(dist, which, normal, np.zeros(n, dtype=np.int64))
        if kernels.AVAILABLE and self.use_kernels:
            limit = np.full(n, float(max_range)) if bound is None else np.minimum(bound, max_range)
            return self._cast_compiled(origin, dirs, limit, idx, normals)
        # Cull ray/obstacle pairs with each obstacle's bounding sphere.
        zc = 0.5 * (self.z0[idx] + self.z1[idx])
        rad = np.hypot(self.radius[idx], 0.5 * (self.z1[idx] - self.z0[idx]))
        rel = np.stack([self.x[idx] - origin[0], self.y[idx] - origin[1], zc - origin[2]], axis=1)  # (k,3)
        along = dirs @ rel.T  # (n, k)
        perp2 = np.sum(rel * rel, axis=1)[None, :] - along * along
        cand = (perp2 <= (rad * rad)[None, :]) & (along >= -rad[None, :])
        ri, kj = np.nonzero(cand)
        if ri.size == 0:
            return RayHits(dist, which, normal)
        oi = idx[kj]
        d = dirs[ri]
        ox = origin[0] - self.x[oi]
        oy = origin[1] - self.y[oi]
        c, s = self.cos[oi], self.sin[oi]
        # Ray in each obstacle's local frame (obstacle yaw only; obstacles stand upright).
        lox, loy = c * ox + s * oy, -s * ox + c * oy
        ldx, ldy = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
        loz, ldz = origin[2] - self.z0[oi], d[:, 2]
        hz = self.z1[oi] - self.z0[oi]
        t_box, ax_box = _slab(lox, loy, loz, ldx, ldy, ldz, self.hx[oi], self.hy[oi], hz)
        t_cyl, ax_cyl = _vertical_cylinder(lox, loy, loz, ldx, ldy, ldz, self.hx[oi], hz)
        box = self.is_box[oi]
        t = np.where(box, t_box, t_cyl)
        ok = np.isfinite(t) & (t <= max_range)
        ri, oi, t, box = ri[ok], oi[ok], t[ok], box[ok]
        ax = np.where(box, ax_box[ok], ax_cyl[ok])
        if ri.size == 0:
            return RayHits(dist, which, normal)
        # Keep the nearest hit per ray: sort by (ray, t) and take each ray's first entry.
        order = np.lexsort((t, ri))
        ri, oi, t, ax, box = ri[order], oi[order], t[order], ax[order], box[order]
        first = np.ones(ri.size, dtype=bool)
        first[1:] = ri[1:] != ri[:-1]
        ri, oi, t, ax = ri[first], oi[first], t[first], ax[first]
        dist[ri] = t
        which[ri] = oi
        normal[ri] = self._normals(origin, dirs[ri], t, oi, ax)
        return RayHits(dist, which, normal)

    def _cast_compiled(self, origin: np.ndarray, dirs: np.ndarray, bound: np.ndarray,
                       idx: np.ndarray, normals: bool) -> RayHits:
        n = dirs.shape[0]
        ox, oy, oz = float(origin[0]), float(origin[1]), float(origin[2])
        near = np.maximum(np.hypot(self.x[idx] - ox, self.y[idx] - oy) - self.radius[idx], 0.0)
        order = np.argsort(near)
        dist = np.empty(n)
        which = np.empty(n, dtype=np.int64)
        axis = np.empty(n, dtype=np.int64)
        kernels.cast_obstacles(ox, oy, oz, np.ascontiguousarray(dirs, dtype=np.float64), bound,
                               idx[order].astype(np.int64), near[order], self.x, self.y, self.cos, self.sin,
                               self.hx, self.hy, self.z0, self.z1, self.is_box, dist, which, axis)
        if not normals:
            return RayHits(dist, which, None, axis)
        normal = np.zeros((n, 3), dtype=np.float32)
        hit = which >= 0
        if hit.any():
            normal[hit] = self._normals(origin, dirs[hit], dist[hit], which[hit], axis[hit])
        return RayHits(dist, which, normal, axis)

    def _normals(self, origin: np.ndarray, d: np.ndarray, t: np.ndarray, oi: np.ndarray,
                 axis: np.ndarray) -> np.ndarray:
        """World normals at hits; `axis` 0/1 = local x/y face (or cylinder side), 2 = top/bottom."""
        p = origin[None, :] + d * t[:, None]
        c, s = self.cos[oi], self.sin[oi]
        dx, dy = p[:, 0] - self.x[oi], p[:, 1] - self.y[oi]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        box = self.is_box[oi]
        # Box faces: the sign of the local coordinate on the hit axis.
        nlx = np.where(axis == 0, np.sign(lx), 0.0)
        nly = np.where(axis == 1, np.sign(ly), 0.0)
        r = np.maximum(np.hypot(lx, ly), 1e-9)
        nlx = np.where(box, nlx, np.where(axis == 2, 0.0, lx / r))
        nly = np.where(box, nly, np.where(axis == 2, 0.0, ly / r))
        nz = np.where(axis == 2, np.sign(p[:, 2] - 0.5 * (self.z0[oi] + self.z1[oi])), 0.0)
        n = np.stack([c * nlx - s * nly, s * nlx + c * nly, nz], axis=1)
        return n.astype(np.float32)


def _slab(ox, oy, oz, dx, dy, dz, hx, hy, hz):
    """Entry distance of rays into boxes [-hx,hx]x[-hy,hy]x[0,hz]; inf where missed; entry axis."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.stack([dx, dy, dz])
        lo = np.stack([-hx, -hy, np.zeros_like(hz)])
        hi = np.stack([hx, hy, hz])
        o = np.stack([ox, oy, oz])
        t1 = (lo - o) * inv
        t2 = (hi - o) * inv
        tmin = np.fmin(t1, t2)
        tmax = np.fmax(t1, t2)
    # A zero direction component gives nan only when the origin lies on a face; treat as inside.
    tmin = np.nan_to_num(tmin, nan=-np.inf)
    tmax = np.nan_to_num(tmax, nan=np.inf)
    enter = tmin.max(axis=0)
    axis = tmin.argmax(axis=0)
    leave = tmax.min(axis=0)
    hit = (enter <= leave) & (leave >= 0.0)
    t = np.where(hit, np.maximum(enter, 0.0), np.inf)
    return t, axis


def _vertical_cylinder(ox, oy, oz, dx, dy, dz, r, hz):
    """Entry distance of rays into upright cylinders of radius r, z in [0, hz]; entry axis (0 side, 2 cap)."""
    a = dx * dx + dy * dy
    b = ox * dx + oy * dy
    c = ox * ox + oy * oy - r * r
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.maximum(disc, 0.0))
        side_in = np.where(a > 1e-12, (-b - sq) / a, np.where(c <= 0, -np.inf, np.inf))
        side_out = np.where(a > 1e-12, (-b + sq) / a, np.where(c <= 0, np.inf, -np.inf))
        z_a = (0.0 - oz) / dz
        z_b = (hz - oz) / dz
    z_in = np.where(np.abs(dz) > 1e-12, np.fmin(z_a, z_b), np.where((oz >= 0) & (oz <= hz), -np.inf, np.inf))
    z_out = np.where(np.abs(dz) > 1e-12, np.fmax(z_a, z_b), np.where((oz >= 0) & (oz <= hz), np.inf, -np.inf))
    side_ok = (disc >= 0) | (a <= 1e-12)
    enter = np.maximum(side_in, z_in)
    leave = np.minimum(side_out, z_out)
    hit = side_ok & (enter <= leave) & (leave >= 0.0)
    t = np.where(hit, np.maximum(enter, 0.0), np.inf)
    axis = np.where(z_in > side_in, 2, 0)
    return t, axis
