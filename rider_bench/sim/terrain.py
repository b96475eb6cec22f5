"""The ground as the sensors and the wheel dynamics see it: lookups on the World's grids.

Heights are sampled at cell centres, exactly where the PyBullet heightfield puts its
vertices (see scene.py), so a ray marched here hits the same ground the wheels drive on
to within the triangle interpolation between vertices.
"""

from __future__ import annotations

import numpy as np

from rider_bench.worlds.world import World


class TerrainGrid:
    """Vectorised nearest-cell lookups of height, terrain class and ground normal."""

    def __init__(self, world: World) -> None:
        self.resolution = float(world.resolution)
        self.inv_resolution = 1.0 / self.resolution
        self.origin_x, self.origin_y = (float(world.origin[0]), float(world.origin[1]))
        self.rows, self.cols = world.shape
        self.heights = np.ascontiguousarray(world.heights, dtype=np.float32)
        self.flat_heights = self.heights.ravel()
        self.flat_terrain = np.ascontiguousarray(world.terrain, dtype=np.uint8).ravel()
        self.classes = world.classes
        self.class_colors = np.array([c.color for c in world.classes], dtype=np.float32)
        self.deep_water = np.array([c.deep_water for c in world.classes], dtype=bool)
        # Unit ground normals per cell from central differences, for camera shading.
        gy, gx = np.gradient(self.heights, self.resolution)
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        self.flat_normals = (n / np.linalg.norm(n, axis=-1, keepdims=True)).reshape(-1, 3).astype(np.float32)
        self.min_height = float(self.heights.min())
        self.max_height = float(self.heights.max())

    def flat_index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Row-major cell index of world points, clipped to the grid."""
        ix = ((x - self.origin_x) * self.inv_resolution).astype(np.int32)
        iy = ((y - self.origin_y) * self.inv_resolution).astype(np.int32)
        np.clip(ix, 0, self.cols - 1, out=ix)
        np.clip(iy, 0, self.rows - 1, out=iy)
        return iy * self.cols + ix

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self.flat_heights[self.flat_index(x, y)]

    def class_index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self.flat_terrain[self.flat_index(x, y)]

    def class_at_point(self, x: float, y: float) -> int:
        """Scalar version without numpy overhead (called for every wheel on every physics tick)."""
        ix = min(max(int((x - self.origin_x) * self.inv_resolution), 0), self.cols - 1)
        iy = min(max(int((y - self.origin_y) * self.inv_resolution), 0), self.rows - 1)
        return int(self.flat_terrain[iy * self.cols + ix])

    def height_at_point(self, x: float, y: float) -> float:
        ix = min(max(int((x - self.origin_x) * self.inv_resolution), 0), self.cols - 1)
        iy = min(max(int((y - self.origin_y) * self.inv_resolution), 0), self.rows - 1)
        return float(self.flat_heights[iy * self.cols + ix])

    def local_max_height(self, x: float, y: float, radius: float) -> float:
        """Highest ground within a square of half-width `radius` around (x, y)."""
        r = int(np.ceil(radius * self.inv_resolution))
        ix = int((x - self.origin_x) * self.inv_resolution)
        iy = int((y - self.origin_y) * self.inv_resolution)
        window = self.heights[max(iy - r, 0): max(min(iy + r + 1, self.rows), 1),
                              max(ix - r, 0): max(min(ix + r + 1, self.cols), 1)]
        return float(window.max()) if window.size else self.max_height

    def raymarch(self, origin: np.ndarray, dirs: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """Distance along each unit ray to its first ground crossing (inf where none).

        `samples` are increasing distances at which the ray is tested against the ground;
        the crossing is refined by linear interpolation between the last sample above the
        ground and the first one below it.
        """
        n = dirs.shape[0]
        if n == 0:
            return np.empty(0, dtype=np.float32)
        t = samples[None, :]
        px = origin[0] + dirs[:, 0:1] * t
        py = origin[1] + dirs[:, 1:2] * t
        pz = origin[2] + dirs[:, 2:3] * t
        gap = pz - self.flat_heights[self.flat_index(px, py)]  # > 0 above ground
        below = gap <= 0.0
        first = below.argmax(axis=1)
        hit = below[np.arange(n), first]
        result = np.full(n, np.inf, dtype=np.float32)
        rows = np.nonzero(hit)[0]
        k = first[rows]
        g1 = gap[rows, k]
        kp = np.maximum(k - 1, 0)
        g0 = gap[rows, kp]
        t0 = samples[kp]
        t1 = samples[k]
        denom = np.where(g0 - g1 > 1e-9, g0 - g1, 1.0)
        frac = np.where(k > 0, g0 / denom, 0.0)
        result[rows] = t0 + (t1 - t0) * frac
        return result
