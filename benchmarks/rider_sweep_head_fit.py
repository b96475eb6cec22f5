"""Fit RIDER's sweep head (24 footprint sweeps, `sweep_head`) on a checkpoint's frozen T_u.

The start map `swept_map = "sweeps"` reads the sweep head on the start frame's posterior latent,
so the head is fitted where it is read: on T_u's posterior means of recorded frames, T_u and
every other network frozen. The frames need the sweep labels, which episodes record since
20 Dec (`results/scratch/rider_episodes_sweeps/`, written by `rider-bench train rider` or the
background collector). Reports R^2 of the sweeps on the replay and on unseen urban eval
frames (noisy-expert drives and near-miss runs, as `diagnostics` collects them), overall and for
the five forward sweeps (-30 to +30 degrees), and writes the checkpoint with the head.

Run: .venv/bin/python benchmarks/rider_sweep_head_fit.py --out results/scratch/s13/sweeps.pt
         [--checkpoint methods/checkpoints/rider.pt] [--episodes-dir results/scratch/rider_episodes_sweeps]
         [--updates 3000] [--eval-episodes 3 --eval-crashes 10]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional as F

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _rider_run import checkpoint_and_episodes  # noqa: E402

from rider_bench.methods.rider.checkpoint import save_checkpoint  # noqa: E402
from rider_bench.methods.rider.collection import load_episode  # noqa: E402
from rider_bench.methods.rider.data import Collector, NearMissPolicy, NoisyExpertPolicy  # noqa: E402
from rider_bench.methods.rider.diagnostics import episode_latents, r_squared  # noqa: E402
from rider_bench.methods.rider.heads import N_SWEEPS  # noqa: E402
from rider_bench.methods.rider.latent import mlp  # noqa: E402
from rider_bench.rewards import FINAL_WEIGHTS  # noqa: E402
from rider_bench.worlds.generate import load_world  # noqa: E402

FORWARD_SWEEPS = [22, 23, 0, 1, 2]  # -30 to +30 degrees


@torch.no_grad()
def latents_and_sweeps(nets, recs) -> tuple[torch.Tensor, torch.Tensor]:
    recs = [r for r in recs if r.length and "sweeps" in r.arrays]
    z = torch.cat([episode_latents(nets, r) for r in recs])
    target = torch.cat([torch.as_tensor(r.arrays["sweeps"]).float() for r in recs]) / nets.cfg.clearance_cap
    return z, target.clamp(0.0, 1.0)


def report(nets, z: torch.Tensor, target: torch.Tensor) -> dict:
    with torch.no_grad():
        pred = torch.sigmoid(nets.model.heads.sweeps(z)).numpy()
    t = target.numpy()
    cap = nets.cfg.clearance_cap
    return {"frames": len(t), "r2_all": round(r_squared(pred.ravel(), t.ravel()), 3),
            "r2_forward": round(r_squared(pred[:, FORWARD_SWEEPS].ravel(), t[:, FORWARD_SWEEPS].ravel()), 3),
            "forward_mae_m_under_2m": round(float(np.abs(pred - t)[:, FORWARD_SWEEPS][
                t[:, FORWARD_SWEEPS] < 2.0 / cap].mean() * cap), 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--episodes-dir", type=Path, default=Path("results/scratch/rider_episodes_sweeps"))
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--updates", type=int, default=3000)
    parser.add_argument("--eval-episodes", type=int, default=3)
    parser.add_argument("--eval-crashes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    nets, paths = checkpoint_and_episodes(args.checkpoint, args.episodes_dir)
    torch.manual_seed(args.seed)
    cfg = nets.cfg = dataclasses.replace(nets.cfg, sweep_head=True)
    nets.model.heads.sweeps = mlp(cfg.latent_dim, cfg.head_hidden, N_SWEEPS)
    z, target = latents_and_sweeps(nets, [load_episode(p) for p in paths])
    if len(z) == 0:
        raise SystemExit(f"error: no frames with sweep labels in {args.episodes_dir}")
    # the frames near obstacles are few (most read the cap): half of each batch comes from them
    near = torch.nonzero(target[:, FORWARD_SWEEPS].min(dim=1).values < 1.0).squeeze(1)
    gen = torch.Generator().manual_seed(args.seed)
    opt = torch.optim.Adam(nets.model.heads.sweeps.parameters(), lr=1e-3)
    for step in range(args.updates):
        idx = torch.randint(len(z), (256,), generator=gen)
        if len(near):
            idx = torch.cat([idx, near[torch.randint(len(near), (256,), generator=gen)]])
        loss = F.mse_loss(torch.sigmoid(nets.model.heads.sweeps(z[idx])), target[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % 500 == 0:
            print(json.dumps({"update": step, "loss": round(float(loss.detach()), 5)}), flush=True)
    print(json.dumps({"replay": report(nets, z, target)}))
    rng = np.random.default_rng(7)
    world = load_world("urban", section="eval")
    collector = Collector(world, cfg, 60.0, rng)
    frames = int(25 * cfg.model_hz)
    policy = NoisyExpertPolicy(world, rng)
    recs = [collector.collect(policy, frames, FINAL_WEIGHTS) for _ in range(args.eval_episodes)]
    rammer = NearMissPolicy(collector.episode.obstacles, rng, reactions=("none",))
    recs += [collector.collect(rammer, frames, FINAL_WEIGHTS) for _ in range(args.eval_crashes)]
    collector.close()
    print(json.dumps({"urban_eval": report(nets, *latents_and_sweeps(nets, recs))}))
    save_checkpoint(nets, args.out)
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
