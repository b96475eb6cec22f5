"""Collect RIDER training episodes with a checkpoint's actor, without training: the replay the
offline refits (`rider_actor_refit.py`, `rider_sweep_head_fit.py`) read.

It runs the trainer's own background collector (`collection.start_background`) on the urban
train section with the full budget's route length and episode length: half the episodes are the
checkpoint's actor (once its meta says the actor is ready), half the seed controllers (noisy
expert, near-miss runs, noisy waypoint steering), each frame with its labels, sweep labels and
true pose. It stops once the folder holds `--episodes` episodes; a folder that already holds
some is continued.

Run: .venv/bin/python benchmarks/rider_collect.py --out results/scratch/rider_episodes_pose
         [--checkpoint methods/checkpoints/rider.pt] [--episodes 150] [--seed 21]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rider_bench.methods.rider.checkpoint import load_checkpoint  # noqa: E402
from rider_bench.methods.rider.collection import saved_episodes, start_background, stop_background  # noqa: E402
from rider_bench.methods.rider.config import get_budget  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--episodes", type=int, default=150)
    parser.add_argument("--seed", type=int, default=21)
    args = parser.parse_args()
    if not args.checkpoint.is_file():
        parser.error(f"no checkpoint at {args.checkpoint}")
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    cfg = load_checkpoint(args.checkpoint).cfg
    budget = get_budget("full")
    (args.out / "STOP").unlink(missing_ok=True)  # left by a previous collection into the same folder
    proc = start_background("urban", "train", cfg, budget.route_length, budget.episode_seconds, args.out,
                            args.checkpoint, args.seed)
    try:
        while len(saved_episodes(args.out)) < args.episodes:
            if not proc.is_alive():
                raise SystemExit("error: the collector stopped (see its output above)")
            time.sleep(2.0)
            print(f"\r{len(saved_episodes(args.out))} / {args.episodes} episodes", end="", flush=True)
    finally:
        stop_background(proc, args.out)
    print(f"\n{len(saved_episodes(args.out))} episodes in {args.out}")


if __name__ == "__main__":
    main()
