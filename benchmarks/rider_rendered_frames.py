"""What RIDER's rendered frames cost, and how much close range they cover against physics episodes.

`methods/rider/rendered.py` casts approaches to obstacles on the urban train map without physics
(`RiderConfig.rendered_frames`). This renders `--frames` of them on one thread and times it, then
compares the true front clearance (the nearest of the three front sectors' footprint sweeps) of the
rendered frames with that of the frames in a run's physics episodes (`--episodes`, the folder a
`--budget full` run writes beside its checkpoint; every `--stride`-th episode file). docs/rider.md
("Rendered frames") quotes the figures.

Run: .venv/bin/python benchmarks/rider_rendered_frames.py --frames 2000 \
         --episodes results/scratch/s22/full/rider_episodes
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.heads import FRONT_SECTORS
from rider_bench.methods.rider.rendered import render_frames
from rider_bench.worlds.generate import load_world

BINS = (0.25, 0.5, 1.0, 2.0)  # metres of true front clearance


def shares(front: np.ndarray) -> str:
    return ", ".join(f"< {b} m {100 * np.mean(front < b):.1f} %" for b in BINS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=Path, default=None, help="a run's physics episode folder")
    parser.add_argument("--stride", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    world = load_world("urban", section="train")
    cfg = RiderConfig()
    render_frames(world, cfg, 20, seed=args.seed + 1)  # compile the sensor kernels outside the timing
    start = time.perf_counter()
    rendered = render_frames(world, cfg, args.frames, seed=args.seed)
    seconds = time.perf_counter() - start
    per_frame = seconds / rendered.frames
    size = sum(v.nbytes for v in rendered.arrays.values()) / rendered.frames
    print(f"rendered {rendered.frames} frames in {seconds:.1f} s: {1000 * per_frame:.2f} ms a frame, "
          f"{size / 1024:.1f} KiB a frame (100,000 frames: {100_000 * per_frame / 60:.1f} min, "
          f"{100_000 * size / 2**30:.2f} GiB)")
    front = rendered.arrays["clearance"][:, FRONT_SECTORS].min(axis=1)
    print(f"rendered front clearance: {shares(front)}")
    if args.episodes is not None:
        files = sorted(args.episodes.glob("*.npz"))[::args.stride]
        fronts = []
        for path in files:
            with np.load(path) as f:
                fronts.append(f["clearance"][:, FRONT_SECTORS].min(axis=1))
        physics = np.concatenate(fronts) if fronts else np.zeros(0)
        print(f"physics front clearance ({len(files)} episodes, {physics.size} frames): {shares(physics)}")


if __name__ == "__main__":
    main()
