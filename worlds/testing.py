"""Small hand-built worlds for tests: a straight route along +x from (0, 0).

The world generator (generate.py) makes the benchmark's worlds; these exist so the
simulator, sensors and planners can be tested on ground whose every cell is known.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from rider_bench.worlds.world import Obstacle, TerrainClass, World

# Terrain classes of the test worlds. The benchmark worlds declare their own in their TOML.
TEST_CLASSES: tuple[TerrainClass, ...] = (
    TerrainClass("concrete", friction=0.9, rolling_resistance=0.01, color=(0.55, 0.55, 0.55)),
    TerrainClass("grass", friction=0.7, rolling_resistance=0.03, color=(0.30, 0.55, 0.25)),
    TerrainClass("mud", friction=0.45, rolling_resistance=0.12, color=(0.40, 0.30, 0.18)),
    TerrainClass("shallow_water", friction=0.5, rolling_resistance=0.15, color=(0.35, 0.50, 0.70)),
    TerrainClass("deep_water", friction=0.3, rolling_resistance=0.2, color=(0.10, 0.25, 0.55),
                 deep_water=True),
)
CLASS_INDEX = {c.name: i for i, c in enumerate(TEST_CLASSES)}
MARGIN = 10.0  # metres of ground behind the start and past the goal

GridSpec = str | np.ndarray | Callable[[np.ndarray, np.ndarray], np.ndarray]


def flat_world(route_length: float = 30.0, obstacles: Sequence[Obstacle] = (), terrain: GridSpec = "concrete",
               heights: np.ndarray | Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
               width: float = 20.0, resolution: float = 0.25, name: str = "flat",
               waypoint_spacing: float = 10.0) -> World:
    """A `width` x (route_length + 2 MARGIN) metre world; the route runs from (0, 0) to (route_length, 0).

    `terrain` is a class name of TEST_CLASSES, an (H, W) index grid, or f(x, y) -> class index;
    `heights` is an (H, W) grid or f(x, y) -> metres (flat at 0 when None).
    """
    cols = int(round((route_length + 2 * MARGIN) / resolution))
    rows = int(round(width / resolution))
    origin = (-MARGIN, -0.5 * rows * resolution)
    xs = origin[0] + (np.arange(cols) + 0.5) * resolution
    ys = origin[1] + (np.arange(rows) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    h = _grid(heights, gx, gy, np.float32, 0.0)
    if isinstance(terrain, str):
        if terrain not in CLASS_INDEX:
            raise ValueError(f"unknown terrain class '{terrain}' (known: {', '.join(CLASS_INDEX)})")
        t = np.full((rows, cols), CLASS_INDEX[terrain], dtype=np.uint8)
    else:
        t = _grid(terrain, gx, gy, np.uint8, 0)
    n = max(int(np.ceil(route_length / waypoint_spacing)), 1)
    route = np.stack([np.linspace(0.0, route_length, n + 1), np.zeros(n + 1)], axis=1)
    return World(name=name, section="test", seed=0, resolution=resolution, origin=origin, heights=h,
                 terrain=t, classes=TEST_CLASSES, obstacles=tuple(obstacles), route=route, start_yaw=0.0)


def _grid(spec, gx: np.ndarray, gy: np.ndarray, dtype, default) -> np.ndarray:
    if spec is None:
        return np.full(gx.shape, default, dtype=dtype)
    if callable(spec):
        return np.broadcast_to(np.asarray(spec(gx, gy)), gx.shape).astype(dtype)
    arr = np.asarray(spec, dtype=dtype)
    if arr.shape != gx.shape:
        raise ValueError(f"grid shape {arr.shape} does not match the world's {gx.shape}")
    return arr
