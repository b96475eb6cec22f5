"""Does a RIDER actor that may reverse (`reverse_fraction` > 0) use it, and where?

docs/rider.md ("Measured: a little reverse at gamma 0.99") quotes these figures. Two sources:
- the `rider` planner (as the benchmark executes it: the actor's mean until session 27, a draw
  since) driven on `--variants` worlds of a
  section at the training rates (`stop_diagnosis.drive`, seed 0): the share of its commands with
  v < 0, and how close the nearest obstacle (true front wedge clearance) was when it reversed;
- with `--episodes-dir`, the run's recorded episodes (the rounds' actor, which samples its
  actions, and the seed controllers): the same share by who drove.

Run: .venv/bin/python benchmarks/rider_reverse_use.py --checkpoint results/scratch/s26/rev/rider.pt
         [--section train] [--variants 4] [--seconds 120] [--episodes-dir <run>/rider_episodes [--last N]]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

from rider_bench.methods.rider.behavior import scale_action
from rider_bench.methods.rider.checkpoint import load_checkpoint
from rider_bench.methods.rider.collection import saved_episodes
from rider_bench.methods.rider.diagnostics import front_clearance_label
from rider_bench.methods.rider.stop_diagnosis import drive


def commanded_speeds(action: np.ndarray, cfg) -> np.ndarray:
    """The (T,) commanded speeds (m/s) of an episode's (T, 2) normalised actions."""
    action = torch.from_numpy(np.asarray(action, dtype=np.float32))
    return scale_action(action, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)[:, 0].numpy()


def reverse_summary(speeds: np.ndarray, front: np.ndarray) -> dict:
    """Share of commands with v < 0 and the median true front clearance at them."""
    backwards = speeds < 0.0
    return {"frames": int(speeds.size), "reverse_share": float(backwards.mean()) if speeds.size else 0.0,
            "median_front_clearance_when_reversing_m":
                float(np.median(front[backwards])) if backwards.any() else None,
            "median_front_clearance_otherwise_m":
                float(np.median(front[~backwards])) if (~backwards).any() else None}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--section", default="train")
    parser.add_argument("--variants", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--episodes-dir", default=None)
    parser.add_argument("--last", type=int, default=0, help="only the last N recorded episodes (0: all)")
    args = parser.parse_args(argv)

    torch.set_num_threads(1)
    cfg = load_checkpoint(args.checkpoint).cfg
    for variant in range(args.variants):
        _, rec = drive("urban", args.seconds, args.checkpoint, section=args.section, variant=variant)
        summary = reverse_summary(commanded_speeds(rec.arrays["action"], cfg),
                                  front_clearance_label(rec.arrays["clearance"]))
        print(f"rider, {args.section} world {variant}: {rec.reason}, {rec.progress:.1f} m, {summary}")

    if args.episodes_dir:
        speeds: dict[str, list] = defaultdict(list)
        fronts: dict[str, list] = defaultdict(list)
        for path in saved_episodes(Path(args.episodes_dir))[-args.last:]:
            with np.load(path) as data:  # only the small arrays: the images make whole episodes slow
                policy = json.loads(str(data["meta"]))["policy"]
                speeds[policy].append(commanded_speeds(data["action"], cfg))
                fronts[policy].append(front_clearance_label(data["clearance"]))
        for policy in sorted(speeds):
            summary = reverse_summary(np.concatenate(speeds[policy]), np.concatenate(fronts[policy]))
            print(f"recorded, {policy} ({len(speeds[policy])} episodes): {summary}")


if __name__ == "__main__":
    main()
