"""Refit RIDER's time-to-collision head on a checkpoint's frozen T_u latents with every true-TTC
band weighted alike, and show how it reads each band before and after.

docs/rider.md ("Measured: eighteen refits", the TTC head) quotes these figures. With plain MSE
the head regresses to the 3-s cap, which most commands read (88 % of the held-out ones): on
the shipped run's replay, commands whose true TTC is under 0.25 s read 0.88 s, 0.5-1 s 1.54 s.
Each band (< 0.5, 0.5-1, 1-2, 2-3 s, the cap) carries the same total weight in the loss. It needs the
episodes of the run that wrote the checkpoint (`results/scratch/rider_ad_episodes/`, not in git):
300 episodes to fit, 60 others to measure on.

Run: .venv/bin/python benchmarks/rider_ttc_refit.py [--checkpoint methods/checkpoints/rider.pt]
         [--episodes-dir results/scratch/rider_ad_episodes] [--steps 1500] --save OUT.pt
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _rider_run import checkpoint_and_episodes  # noqa: E402

from rider_bench.methods.rider.checkpoint import save_checkpoint  # noqa: E402
from rider_bench.methods.rider.collection import load_episode  # noqa: E402
from rider_bench.methods.rider.diagnostics import episode_latents  # noqa: E402
from rider_bench.methods.rider.losses import TTC_BAND_EDGES  # noqa: E402

BANDS = [(0.0, 0.25), (0.25, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 2.99), (2.99, 3.01)]  # seconds


@torch.no_grad()
def pairs(nets, paths: list[Path]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(z, command, TTC / cap) for every probe command and every taken command of the episodes."""
    zs, commands, ttcs = [], [], []
    for path in paths:
        rec = load_episode(path)
        z = episode_latents(nets, rec)
        probes = torch.as_tensor(rec.arrays["probe_action"]).float()
        k = probes.shape[1]
        zs += [z[:, None].expand(-1, k, -1).reshape(-1, z.shape[-1]), z]
        commands += [probes.reshape(-1, 2), torch.as_tensor(rec.arrays["action"]).float()]
        ttcs += [torch.as_tensor(rec.arrays["probe_ttc"]).float().reshape(-1),
                 torch.as_tensor(rec.arrays["ttc"]).float()]
    return torch.cat(zs), torch.cat(commands), torch.cat(ttcs)


@torch.no_grad()
def report(nets, z, command, ttc, label: str) -> None:
    cap = nets.cfg.ttc_cap
    read = nets.model.time_to_collision(z, command) * cap
    true = ttc * cap
    for lo, hi in BANDS:
        band = (true >= lo) & (true < hi)
        if band.any():
            under = float((read[band] < 0.8).float().mean())
            print(f"{label}: true TTC {lo:.2f}-{hi:.2f} s, {int(band.sum())} commands: head mean "
                  f"{float(read[band].mean()):.2f} s, read under 0.8 s {under:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--episodes-dir", type=Path, default=Path("results/scratch/rider_ad_episodes"))
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--save", type=Path, required=True)
    args = parser.parse_args()
    torch.manual_seed(0)
    nets, paths = checkpoint_and_episodes(args.checkpoint, args.episodes_dir)
    order = np.random.default_rng(0).permutation(len(paths))
    z, command, ttc = pairs(nets, [paths[i] for i in order[:300]])
    held_out = pairs(nets, [paths[i] for i in order[300:360]])
    at_cap = float((held_out[2] > 0.997).float().mean())
    print(f"held out: {len(held_out[2])} commands, {at_cap:.1%} at the cap")
    report(nets, *held_out, "before")
    edges = torch.tensor(TTC_BAND_EDGES) / nets.cfg.ttc_cap
    band = torch.bucketize(ttc, edges)
    weight = 1.0 / torch.bincount(band, minlength=len(edges) + 1).float()[band]
    weight = weight / weight.mean()
    head = nets.model.heads
    opt = torch.optim.Adam(head.ttc.parameters(), lr=1e-3)
    for _ in range(args.steps):
        i = torch.randint(0, len(z), (4096,))
        loss = (weight[i] * (head.time_to_collision(z[i], command[i]) - ttc[i]).pow(2)).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    report(nets, *held_out, "after")
    save_checkpoint(nets, args.save)
    print(f"saved {args.save}")


if __name__ == "__main__":
    main()
