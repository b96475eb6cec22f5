"""How well a rehearsal's start map can say which commands hit something, given perfect labels.

RIDER's swept map (`swept_contact_margin` > 0) reads the start frame's 8 footprint clearances
as a map for the whole rehearsal. This script feeds it the simulator's true clearances
(`wedge_clearance`) instead of the head's, drives each of 9 constant commands for one horizon
(2 s) with exact unicycle motion, and compares the map's first contact with the true time to
collision (`time_to_collision`): what the map geometry itself gets wrong, before any learning.

Poses: along the world's route, every `--spacing` metres, with a random lateral offset (up to
`--offset` m) and heading error (up to 0.6 rad); poses already touching an obstacle are skipped.
A command "hits" when its true time to collision is under the horizon; the map "stops" it when
its contact reaches 0.5 at some step. Reported per map reading ("bearing", "points", and "sweeps"
from the 24 sweeps the 8 sectors are minima of): hits
missed, free commands stopped (all poses, and poses with an obstacle within 2 m of the front).

Run: .venv/bin/python benchmarks/rider_map_oracle.py [--world urban] [--section eval]
         [--spacing 2] [--offset 2.5] [--margin 0.5 --margin 0.25]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rider_bench.methods.rider.config import SWEPT_MAPS, RiderConfig  # noqa: E402
from rider_bench.methods.rider.free_space import PointMap, fine_sweep_directions  # noqa: E402
from rider_bench.methods.rider.rehearsal import SweptClearance, advance_pose, point_contact  # noqa: E402
from rider_bench.sim.danger import (  # noqa: E402
    HALF_LENGTH,
    HALF_WIDTH,
    point_gaps,
    sweep_angles,
    sweep_clearance,
    time_to_collision,
    wedge_clearance,
)
from rider_bench.sim.obstacles import ObstacleSet  # noqa: E402
from rider_bench.sim.terrain import TerrainGrid  # noqa: E402
from rider_bench.worlds.generate import load_world  # noqa: E402

COMMANDS = [(v, w) for v in (0.75, 1.5, 3.0) for w in (0.0, 1.0, -1.0)]  # m/s, rad/s (left positive)


def route_poses(route: np.ndarray, spacing: float, offset: float,
                rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """Poses every `spacing` m along the polyline, jittered sideways and in heading."""
    poses = []
    for a, b in zip(route[:-1], route[1:], strict=True):
        seg = b - a
        length = float(np.linalg.norm(seg))
        heading = float(np.arctan2(seg[1], seg[0]))
        normal = np.array([-seg[1], seg[0]]) / max(length, 1e-9)
        for d in np.arange(0.0, length, spacing):
            p = a + seg * (d / length) + normal * rng.uniform(-offset, offset)
            poses.append((float(p[0]), float(p[1]), heading + float(rng.uniform(-0.6, 0.6))))
    return poses


def touching(obstacles: ObstacleSet, x: float, y: float, yaw: float) -> bool:
    """Whether any obstacle overlaps the footprint (interior points too: a thin pole can sit
    wholly inside it, where the edge distances cannot see it)."""
    gx, gy = np.meshgrid(np.linspace(-HALF_LENGTH, HALF_LENGTH, 16), np.linspace(-HALF_WIDTH, HALF_WIDTH, 15))
    c, s = np.cos(yaw), np.sin(yaw)
    pts = np.stack([x + c * gx.ravel() - s * gy.ravel(), y + s * gx.ravel() + c * gy.ravel()], 1)
    idx = obstacles.near(x, y, 2 * HALF_LENGTH)
    return bool(idx.size) and bool((point_gaps(obstacles, pts, idx) <= 0.06).any())


def displacement(v: float, w: float, dt: float) -> torch.Tensor:
    """One step's exact unicycle (dx, dy, dyaw) in the robot frame."""
    if abs(w) < 1e-9:
        return torch.tensor([v * dt, 0.0, 0.0])
    r = v / w
    return torch.tensor([r * np.sin(w * dt), r * (1 - np.cos(w * dt)), w * dt])


def map_stops(clearance: np.ndarray, cfg: RiderConfig) -> list[bool]:
    """For each command, whether the map's contact reaches 0.5 within the horizon."""
    free = torch.as_tensor(clearance, dtype=torch.float32)[None].repeat(len(COMMANDS), 1)
    swept = SweptClearance(free / cfg.clearance_cap, cfg)
    return held_stops(swept.advance, cfg)


def fine_map_stops(sweeps: np.ndarray, cfg: RiderConfig, commands=COMMANDS) -> list[bool]:
    """As `map_stops` for the point map of the 24 per-direction sweeps (`swept_map = "sweeps"`)."""
    length = torch.as_tensor(sweeps, dtype=torch.float32)[None].expand(len(commands), -1)
    return held_point_stops(PointMap.from_sweeps(length, fine_sweep_directions(), cfg.clearance_cap), cfg,
                            commands)


def held_point_stops(points: PointMap, cfg: RiderConfig, commands=COMMANDS) -> list[bool]:
    """`held_stops` for a point map held in the start frame (`point_contact` at the config's margin)."""
    pose = torch.zeros(len(commands), 3)

    def advance(step: torch.Tensor) -> torch.Tensor:
        nonlocal pose
        pose = advance_pose(pose, step)
        return point_contact(points, pose, cfg.swept_contact_margin)

    return held_stops(advance, cfg, commands)


def held_stops(advance, cfg: RiderConfig, commands=COMMANDS) -> list[bool]:
    """Hold each (v, omega) command for one horizon through `advance` (one step's displacement ->
    contact); whether its contact reached 0.5."""
    step = torch.stack([displacement(float(v), float(w), 1.0 / cfg.model_hz) for v, w in commands]).float()
    stopped = torch.zeros(len(commands), dtype=torch.bool)
    for _ in range(cfg.horizon):
        stopped |= advance(step) >= 0.5
    return stopped.tolist()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="urban")
    parser.add_argument("--section", default="eval")
    parser.add_argument("--spacing", type=float, default=2.0)
    parser.add_argument("--offset", type=float, default=2.5)
    parser.add_argument("--margin", type=float, action="append", default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    world = load_world(args.world, args.section)
    obstacles = ObstacleSet(world.obstacles, TerrainGrid(world))
    base = RiderConfig()
    horizon_s = base.horizon / base.model_hz
    rng = np.random.default_rng(0)
    rows = []
    for x, y, yaw in route_poses(np.asarray(world.route), args.spacing, args.offset, rng):
        if touching(obstacles, x, y, yaw):
            continue
        clearance = wedge_clearance(obstacles, x, y, yaw, base.clearance_cap)
        sweeps = sweep_clearance(obstacles, x, y, yaw, sweep_angles(), base.clearance_cap)
        hits = [time_to_collision(obstacles, x, y, yaw, v, w, horizon_s) < horizon_s - 1e-6
                for v, w in COMMANDS]
        near = bool(clearance[[0, 1, 7]].min() < 2.0)
        rows.append((clearance, sweeps, hits, near))
    print(f"{args.world} {args.section}: {len(rows)} poses ({sum(r[3] for r in rows)} with an obstacle "
          f"within 2 m of the front), {len(COMMANDS)} commands each, horizon {horizon_s:.1f} s")
    for margin in args.margin or [0.5, 0.25]:
        for geometry in SWEPT_MAPS:  # "sweeps": the same points from the 24 true sweeps
            cfg = dataclasses.replace(base, swept_contact_margin=margin, swept_map=geometry,
                                      sweep_head=geometry == "sweeps")
            counts = {"hit": 0, "missed": 0, "free": 0, "stopped": 0, "near_free": 0, "near_stopped": 0}
            for clearance, sweeps, hits, near in rows:
                stops = fine_map_stops(sweeps, cfg) if geometry == "sweeps" else map_stops(clearance, cfg)
                for hit, stop in zip(hits, stops, strict=True):
                    if hit:
                        counts["hit"] += 1
                        counts["missed"] += not stop
                    else:
                        counts["free"] += 1
                        counts["stopped"] += stop
                        counts["near_free"] += near
                        counts["near_stopped"] += near and stop
            share = lambda a, b, c=counts: f"{100 * c[a] / max(c[b], 1):.0f} %"  # noqa: E731
            print(f"margin {margin} m, {geometry:8s}: hits missed {counts['missed']}/{counts['hit']} "
                  f"({share('missed', 'hit')}); free commands stopped {counts['stopped']}/{counts['free']} "
                  f"({share('stopped', 'free')}), near an obstacle {counts['near_stopped']}/"
                  f"{counts['near_free']} ({share('near_stopped', 'near_free')})")


if __name__ == "__main__":
    main()
