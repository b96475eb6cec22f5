"""How far off a RIDER checkpoint reads close obstacles, by the kind of obstacle nearest the body.

The diagnostics' close-range table (`python -m rider_bench.methods.rider.diagnostics`) bins the
front-clearance error by distance and by whether the camera sees; this splits the same frames by
what is there. It drives the diagnostics' episodes on a world's eval section (the noisy expert,
then the near-miss controller that does not react), and for every frame whose true front
clearance is under `--near` metres takes the obstacle whose footprint comes closest to the body
(from the recorded true pose; taller than the body's underside) and compares the clearance head's
front reading with the truth.

Run: .venv/bin/python benchmarks/rider_close_range_by_kind.py --checkpoint <ckpt>
         [--world urban] [--episodes 3] [--crashes 20] [--near 1.0]
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

from rider_bench.methods.rider.checkpoint import load_checkpoint
from rider_bench.methods.rider.data import POSE_KEY
from rider_bench.methods.rider.diagnostics import eval_episodes, front_clearance_read
from rider_bench.sim.danger import BODY_CLEARANCE, body_gaps
from rider_bench.sim.obstacles import ObstacleSet
from rider_bench.sim.terrain import TerrainGrid


def nearest_kind(obstacles, pose: np.ndarray, radius: float = 3.0) -> str:
    """The kind of the obstacle whose footprint comes closest to the body at `pose` (x, y, yaw)."""
    x, y, yaw = (float(v) for v in pose)
    idx = obstacles.near(x, y, radius)
    idx = idx[obstacles.height[idx] > BODY_CLEARANCE]  # lower ones pass under the body
    if idx.size == 0:
        return f"none within {radius:g} m"
    return obstacles.items[int(idx[body_gaps(obstacles, x, y, yaw, idx).argmin()])].kind


def main() -> None:
    from rider_bench.worlds.generate import load_world

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--world", default="urban")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--crashes", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=15.0)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--near", type=float, default=1.0, help="true front clearance under this (m)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    nets = load_checkpoint(args.checkpoint)
    cfg = nets.cfg
    world = load_world(args.world, section="eval")
    drives, crashes = eval_episodes(world, cfg, args.episodes, args.crashes, int(args.seconds * cfg.model_hz),
                                    np.random.default_rng(args.seed))
    episodes = drives + crashes
    obstacles = ObstacleSet(world.obstacles, TerrainGrid(world))  # the truth the labels were cast on
    errors: dict[str, list[float]] = defaultdict(list)
    for rec in episodes:
        if rec.length < 1:
            continue
        true, read = front_clearance_read(nets, rec)
        for t in np.flatnonzero(true < args.near):
            errors[nearest_kind(obstacles, rec.arrays[POSE_KEY][t])].append(float(read[t] - true[t]))
    print(f"{args.checkpoint}: {args.world} eval, {len(episodes)} episodes, frames with true front "
          f"clearance under {args.near} m, by the nearest obstacle's kind")
    for kind, err in sorted(errors.items(), key=lambda kv: -len(kv[1])):
        e = np.asarray(err)
        print(f"{kind:16s} {e.size:4d} frames: median error {np.median(e):+.2f} m, "
              f"read >= 0.5 m too far {100 * np.mean(e >= 0.5):3.0f} %, "
              f">= 1 m {100 * np.mean(e >= 1.0):3.0f} %")


if __name__ == "__main__":
    main()
