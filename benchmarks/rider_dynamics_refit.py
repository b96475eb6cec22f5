"""Refit RIDER's D_v on T_u's frozen latents (methods/rider/dynamics_refit.py) and measure it on
held-out episodes: the figures of docs/rider.md, "Three tries at D_v's foresight", item 2.

It needs the episodes of the run that wrote the checkpoint (by default that run's folder,
`trainer.episode_folder`: `results/scratch/rider_episodes/` for the shipped one; not in git). One
episode in 20 is held out; every other one is encoded once and D_v is fitted on latent windows, the
heads frozen. It prints the held-out open-loop losses (512 fixed windows) of the checkpoint's D_v,
then of the refitted one every 250 updates, and saves the result (with --save; then
`benchmarks/rider_actor_refit.py --checkpoint OUT` gives it the final behaviour fit, and `python -m
rider_bench.methods.rider.diagnostics --checkpoint OUT` measures it on eval frames).

Run: .venv/bin/python benchmarks/rider_dynamics_refit.py [--updates 2500] [--direct] [--save OUT.pt]
  (16 Dec: residual 2,500 updates, and --direct 1,000 updates: the residual/direct comparison)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _rider_run import checkpoint_and_episodes  # noqa: E402

from rider_bench.methods.rider import dynamics_refit as refit  # noqa: E402
from rider_bench.methods.rider.checkpoint import save_checkpoint  # noqa: E402
from rider_bench.methods.rider.collection import load_episode  # noqa: E402
from rider_bench.methods.rider.data import ReplayBuffer  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--episodes-dir", type=Path, default=None,
                        help="default: the episode folder of the run that wrote --checkpoint")
    parser.add_argument("--updates", type=int, default=2500)
    parser.add_argument("--direct", action="store_true", help="a fresh direct (non-residual) D_v")
    parser.add_argument("--save", type=Path, default=None)
    args = parser.parse_args()
    nets, paths = checkpoint_and_episodes(args.checkpoint, args.episodes_dir)
    train, held = ReplayBuffer(10**7), ReplayBuffer(10**7)
    for i, path in enumerate(paths):
        (held if i % 20 == 0 else train).add(load_episode(path))
    start = time.time()
    replay = refit.LatentReplay(nets, train)
    held_replay = refit.LatentReplay(nets, held, spread=replay.spread)
    print(f"encoded {len(train.episodes)} + {len(held.episodes)} held-out episodes "
          f"in {time.time() - start:.0f} s")
    print("checkpoint's D_v, held out:", json.dumps(refit.held_out_report(nets, held_replay, 512)))
    if args.direct:
        nets.cfg = dataclasses.replace(nets.cfg, dynamics_residual=False)
        nets.model.cfg = nets.cfg
    else:
        refit.residual_config(nets)
    rng = np.random.default_rng(0)
    for done in range(0, args.updates, 250):
        refit.refit_dynamics(nets, replay, min(250, args.updates - done), rng, fresh=done == 0)
        print(f"{done + 250} updates, held out:", json.dumps(refit.held_out_report(nets, held_replay, 512)),
              flush=True)
    if args.save:
        save_checkpoint(nets, args.save)
        print(f"saved {args.save}")


if __name__ == "__main__":
    main()
