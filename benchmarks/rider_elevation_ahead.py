"""The robot-centric elevation grid a planner sees at a pose, cast along an approach path.

Prints the LiDAR elevation map (metres relative to the robot's ground, '?' where nothing was
seen) in front of the last pose of `--path`, the obstacles near it and the terrain heights under
robot and obstacle. Written for the marsh shrub that stands in a trench (docs/rider.md, "Why the
four marsh trials of rider-select end at the same shrub"):

    python benchmarks/rider_elevation_ahead.py --world marsh \
        --path 96.4,83.5 95.5,83.4 94.6,83.3 93.9,83.3 93.0,83.3 --yaw-deg 177 --near 91.1,84.4

The path is cast at 0.5 s a pose, as the map fuses scans over `elevation_memory_s`.
"""

from __future__ import annotations

import argparse

import numpy as np

from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.rendered import RENDERED_KEYS, ApproachRenderer
from rider_bench.planner import ELEVATION_SHAPE
from rider_bench.sim.danger import footprint_distances
from rider_bench.worlds.variants import load_variant


def point(text: str) -> tuple[float, float]:
    """'x,y' -> (x, y), for argparse."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected x,y in metres, got {text!r}") from err
    return x, y


def grid_lines(elevation: np.ndarray, known: np.ndarray, cell_xy: np.ndarray, ahead_m: float,
               side_m: float) -> list[str]:
    """The grid's cells from `ahead_m` in front down to the robot, left (+y) to right (-y);
    `cell_xy` (rows * cols, 2) is the mapper's own robot-frame cell centres."""
    rows, cols = ELEVATION_SHAPE
    centres = cell_xy.reshape(rows, cols, 2)
    x_of, y_of = centres[:, 0, 0], centres[0, :, 1]
    picked_rows = [i for i in range(rows - 1, -1, -1) if 0 <= x_of[i] <= ahead_m]
    picked_cols = [j for j in range(cols - 1, -1, -1) if abs(y_of[j]) <= side_m]
    lines = ["x ahead | " + " ".join(f"{y_of[j]:+5.2f}" for j in picked_cols) + "   (y, m; + left)"]
    for i in picked_rows:
        cells = " ".join(f"{elevation[i, j]:+5.1f}" if known[i, j] else "   ? " for j in picked_cols)
        lines.append(f"{x_of[i]:+6.2f}  | {cells}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="marsh")
    parser.add_argument("--section", default="eval", choices=["train", "eval"])
    parser.add_argument("--variant", type=int, default=0, help="the section's world (0: its own route)")
    parser.add_argument("--path", type=point, nargs="+", required=True, help="poses x,y (m), last one read")
    parser.add_argument("--yaw-deg", type=float, required=True, help="heading along the path (deg)")
    parser.add_argument("--near", type=point, default=None, help="list obstacles within 1 m of x,y")
    parser.add_argument("--ahead", type=float, default=6.0, help="metres of grid ahead to print")
    parser.add_argument("--side", type=float, default=2.0, help="metres of grid either side to print")
    args = parser.parse_args()
    world = load_variant(args.world, args.section, args.variant)
    renderer = ApproachRenderer(world, RiderConfig(), np.random.default_rng(0))
    frames: dict[str, list] = {k: [] for k in RENDERED_KEYS}
    yaw = np.radians(args.yaw_deg)
    for t, (x, y) in enumerate(args.path):
        gaps = footprint_distances(renderer.obstacles, x, y, yaw)
        renderer.record(frames, t * 0.5, x, y, yaw, 0.3, 0.0, gaps, np.array(args.path[-1]))
    x, y = args.path[-1]
    print(f"{args.world} {args.section} world {args.variant}, robot at ({x:.1f}, {y:.1f}), "
          f"heading {args.yaw_deg:.0f} deg; elevation (m) relative to the robot's ground, '?' not seen")
    print("\n".join(grid_lines(frames["elevation"][-1], frames["known"][-1], renderer.sensors.mapper.cell_xy,
                               args.ahead, args.side)))
    here = [(x, y, "robot")]
    if args.near is not None:
        for o in world.obstacles:
            if np.hypot(o.x - args.near[0], o.y - args.near[1]) < 1.0:
                print(f"obstacle: {o}")
        here.append((*args.near, "near point"))
    heights = renderer.terrain.height(np.array([p[0] for p in here]), np.array([p[1] for p in here]))
    named = zip([name for _, _, name in here], heights, strict=True)
    print("terrain height: " + ", ".join(f"{name} {h:+.2f} m" for name, h in named))


if __name__ == "__main__":
    main()
