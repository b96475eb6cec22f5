"""Danger labels from the simulator's privileged truth: what the robot's body would hit, and when.

Training labels only (RIDER's heads); no benchmark planner sees them. Distances are measured
from the body's footprint, not its centre: the collision box is 1.5 x 1.38 m (the URDF's
`base_link` collision box, the only link that touches obstacles), so a centre distance of
2 m is 1.25 m from the front bumper but only 0.6 m from a side.

* `footprint_distances`: ground-plane gap between the body rectangle and each obstacle.
* `sweep_clearance`: how far the whole footprint can translate toward a direction before
  touching an obstacle (RIDER's finer map label: 24 directions, 15 degrees apart).
* `wedge_clearance`: per 45-degree sector, the nearest of its three sweeps (the sector's centre
  and 15 degrees either side: a footprint-wide sweep over the sector's width). The
  nearest-point-per-sector label it replaces let a car across the path read "free" whenever the
  car's nearest point fell in a side sector.
* `time_to_collision`: seconds until the footprint touches an obstacle when driving a constant
  (v, omega) arc, capped.
"""

from __future__ import annotations

import numpy as np

from rider_bench.sim.obstacles import ObstacleSet

HALF_LENGTH = 0.75  # metres, base_link collision box 1.5 x 1.38 m
HALF_WIDTH = 0.69
SECTORS = 8
PERIMETER_SPACING = 0.12  # metres between sample points on the footprint edge (thin poles are 0.2 m+)
WEDGE_SPREAD = np.radians((-15.0, 0.0, 15.0))  # sweep directions across each 45-degree sector
BODY_CLEARANCE = 0.15  # metres: the body box's underside above the ground (0.15-0.55 m)
TTC_STEP = 0.1  # seconds between footprint checks along a commanded arc


def footprint_points(spacing: float = PERIMETER_SPACING) -> tuple[np.ndarray, np.ndarray]:
    """(P, 2) points on the footprint's edge (robot frame) and their (P, 2) outward normals."""
    pts, normals = [], []
    for sign in (1.0, -1.0):
        n_long = int(np.ceil(2 * HALF_LENGTH / spacing)) + 1
        xs = np.linspace(-HALF_LENGTH, HALF_LENGTH, n_long)
        pts.append(np.stack([xs, np.full_like(xs, sign * HALF_WIDTH)], 1))
        normals.append(np.tile([0.0, sign], (n_long, 1)))
        n_wide = int(np.ceil(2 * HALF_WIDTH / spacing)) + 1
        ys = np.linspace(-HALF_WIDTH, HALF_WIDTH, n_wide)
        pts.append(np.stack([np.full_like(ys, sign * HALF_LENGTH), ys], 1))
        normals.append(np.tile([sign, 0.0], (n_wide, 1)))
    return np.concatenate(pts), np.concatenate(normals)


_POINTS, _NORMALS = footprint_points()


def _to_world(points: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    px, py = points[..., 0], points[..., 1]
    return np.stack([x + c * px - s * py, y + s * px + c * py], -1)


def footprint_distances(obstacles: ObstacleSet, x: float, y: float, yaw: float,
                        radius: float = 10.0) -> np.ndarray:
    """Gap (m, 0 when touching) between the body rectangle and every obstacle within `radius`
    of it. Points inside the rectangle are not sampled, so an obstacle that swallowed the whole
    footprint reads as its edge distance; the episode ends at contact long before that."""
    idx = obstacles.near(x, y, radius + HALF_LENGTH + HALF_WIDTH)
    if idx.size == 0:
        return np.zeros(0)
    gaps = body_gaps(obstacles, x, y, yaw, idx)
    return gaps[gaps <= radius]


def body_gaps(obstacles: ObstacleSet, x: float, y: float, yaw: float, idx: np.ndarray) -> np.ndarray:
    """(k,) gap (m) between the body rectangle at (x, y, yaw) and each obstacle in `idx`."""
    return point_gaps(obstacles, _to_world(_POINTS, x, y, yaw), idx).min(axis=0)


def point_gaps(obstacles: ObstacleSet, points: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(M, k) ground-plane distance from each of M world points to the footprint of each
    obstacle in `idx` (0 inside): `ObstacleSet.surface_distances` for many points at once."""
    dx = points[:, 0, None] - obstacles.x[idx]
    dy = points[:, 1, None] - obstacles.y[idx]
    c, s = obstacles.cos[idx], obstacles.sin[idx]
    lx = np.abs(c * dx + s * dy) - obstacles.hx[idx]
    ly = np.abs(-s * dx + c * dy) - obstacles.hy[idx]
    box = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
    cyl = np.maximum(np.hypot(dx, dy) - obstacles.hx[idx], 0.0)
    return np.where(obstacles.is_box[idx], box, cyl)


SWEEPS = 24  # footprint sweeps every 15 degrees: the three across each sector, shared by neighbours


def sweep_angles() -> np.ndarray:
    """(24,) the sweeps' directions, radians counter-clockwise from forward: sweep j at j x 15 deg."""
    return np.arange(SWEEPS) * (2 * np.pi / SWEEPS)


SWEEP_SECTOR = np.round(np.arange(SWEEPS) / 3).astype(int) % SECTORS  # the sector each sweep lies in


def sectors_of_sweeps(sweeps: np.ndarray) -> np.ndarray:
    """(..., 24) sweep clearances -> (..., 8) wedge clearances: sector k is the nearest of the
    sweeps at k x 45 deg and 15 deg either side (`WEDGE_SPREAD`)."""
    k = np.arange(SECTORS) * 3
    return np.minimum(np.minimum(sweeps[..., (k - 1) % SWEEPS], sweeps[..., k]), sweeps[..., k + 1])


def wedge_clearance(obstacles: ObstacleSet, x: float, y: float, yaw: float,
                    cap: float = 5.0) -> np.ndarray:
    """(8,) free travel of the whole footprint toward each sector (sector k centred k*45 deg
    counter-clockwise from forward), capped at `cap`: the nearest of `sweep_clearance` at three
    angles across the sector."""
    return sectors_of_sweeps(sweep_clearance(obstacles, x, y, yaw, sweep_angles(), cap))


def sweep_clearance(obstacles: ObstacleSet, x: float, y: float, yaw: float, angles: np.ndarray,
                    cap: float = 5.0) -> np.ndarray:
    """(D,) free travel of the whole footprint translating toward each of `angles` (radians, robot
    frame, counter-clockwise from forward), capped at `cap`: 2-D rays from every leading point of
    the footprint's edge against every obstacle's footprint."""
    idx = obstacles.near(x, y, cap + HALF_LENGTH + HALF_WIDTH)
    idx = idx[obstacles.height[idx] > BODY_CLEARANCE]  # lower ones pass under the body
    if idx.size == 0:
        return np.full(len(angles), cap)
    dirs = np.stack([np.cos(angles), np.sin(angles)], 1)
    leading = dirs @ _NORMALS.T > -1e-9  # (D, P): only edge points facing the travel direction lead
    # Rays in each obstacle's frame: origins (P, k), directions (D, k).
    pts = _to_world(_POINTS, x, y, yaw)
    c, s = obstacles.cos[idx], obstacles.sin[idx]
    ox, oy = pts[:, 0, None] - obstacles.x[idx], pts[:, 1, None] - obstacles.y[idx]
    lox, loy = c * ox + s * oy, -s * ox + c * oy
    wx, wy = np.cos(yaw + angles)[:, None], np.sin(yaw + angles)[:, None]
    ldx, ldy = c * wx + s * wy, -s * wx + c * wy
    hx, hy = obstacles.hx[idx], obstacles.hy[idx]
    t_box = _ray_box(lox[None], loy[None], ldx[:, None], ldy[:, None], hx, hy)  # (D, P, k)
    t_cyl = _ray_circle(lox[None], loy[None], ldx[:, None], ldy[:, None], hx)
    t = np.where(obstacles.is_box[idx], t_box, t_cyl).min(axis=2)  # (D, P)
    t = np.where(leading, t, np.inf).min(axis=1)
    return np.minimum(t, cap)


def _ray_box(ox, oy, dx, dy, hx, hy) -> np.ndarray:
    """Entry distance of 2-D rays into axis-aligned boxes of half extents (hx, hy); 0 inside, inf on
    a miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_x = 1.0 / np.where(np.abs(dx) < 1e-12, 1e-12, dx)
        inv_y = 1.0 / np.where(np.abs(dy) < 1e-12, 1e-12, dy)
    tx1, tx2 = (-hx - ox) * inv_x, (hx - ox) * inv_x
    ty1, ty2 = (-hy - oy) * inv_y, (hy - oy) * inv_y
    near = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
    far = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
    return np.where((far >= np.maximum(near, 0.0)), np.maximum(near, 0.0), np.inf)


def _ray_circle(ox, oy, dx, dy, r) -> np.ndarray:
    """Entry distance of 2-D unit rays into circles of radius r at the origin; 0 inside, inf on a miss."""
    b = ox * dx + oy * dy
    cc = ox * ox + oy * oy - r * r
    disc = b * b - cc
    root = np.sqrt(np.maximum(disc, 0.0))
    t = -b - root
    t = np.where(cc <= 0.0, 0.0, t)
    return np.where((disc >= 0.0) & (-b + root >= 0.0), t, np.inf)


def time_to_collision(obstacles: ObstacleSet, x: float, y: float, yaw: float, v: float, omega: float,
                      horizon: float = 3.0) -> float:
    """Seconds until the footprint first touches an obstacle on the constant (v, omega) arc from
    (x, y, yaw), checked every TTC_STEP s (exact for a unicycle); `horizon` when it never does."""
    t = np.arange(1, int(round(horizon / TTC_STEP)) + 1) * TTC_STEP
    reach = abs(v) * horizon + HALF_LENGTH + HALF_WIDTH
    idx = obstacles.near(x, y, reach)
    if idx.size == 0:
        return float(horizon)
    heading = yaw + omega * t
    if abs(omega) < 1e-6:
        px, py = x + v * t * np.cos(yaw), y + v * t * np.sin(yaw)
    else:
        r = v / omega
        px = x + r * (np.sin(heading) - np.sin(yaw))
        py = y - r * (np.cos(heading) - np.cos(yaw))
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]  # (T, 1) against (P,) edge points
    wx = px[:, None] + c * _POINTS[:, 0] - s * _POINTS[:, 1]
    wy = py[:, None] + s * _POINTS[:, 0] + c * _POINTS[:, 1]
    touching = point_gaps(obstacles, np.stack([wx.ravel(), wy.ravel()], 1), idx).min(axis=1) <= 0.0
    hit_steps = np.flatnonzero(touching.reshape(len(t), -1).any(axis=1))
    return float(t[hit_steps[0]]) if hit_steps.size else float(horizon)
