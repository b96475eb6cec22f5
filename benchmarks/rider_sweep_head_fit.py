"""Fit RIDER's sweep head (24 footprint sweeps, `sweep_head`) on a checkpoint's frozen T_u.

The start map `swept_map = "sweeps"` reads the sweep head on the start frame's posterior latent,
so the head is fitted where it is read: on T_u's posterior means of recorded frames, T_u and
every other network frozen. The frames need the sweep labels, which episodes record since
20 Dec (`results/scratch/rider_episodes_sweeps/`, written by `rider-bench train rider` or the
background collector). Reports R^2 of the sweeps on the replay and on unseen urban eval
frames (noisy-expert drives and near-miss runs, as `diagnostics` collects them), overall and for
the five forward sweeps (-30 to +30 degrees), and writes the checkpoint with the head.

With `--d-min-body D` the obstacle head is refitted too, the same way, on r_obs relabelled from
each frame's recorded true pose with obstacles counted within D metres of the footprint (eq. (2)'s
d_min, which the paper does not give; `d_min_body`), and the checkpoint keeps D: the episodes
must hold their poses (recorded since 20 Dec, midday).

Run: .venv/bin/python benchmarks/rider_sweep_head_fit.py --out results/scratch/s13/sweeps.pt
         [--checkpoint methods/checkpoints/rider.pt] [--episodes-dir results/scratch/rider_episodes_sweeps]
         [--updates 3000] [--eval-episodes 3 --eval-crashes 10] [--d-min-body 0.75]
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
from rider_bench.methods.rider.data import POSE_KEY  # noqa: E402
from rider_bench.methods.rider.diagnostics import episode_latents, eval_episodes, r_squared  # noqa: E402
from rider_bench.methods.rider.heads import N_SWEEPS, OBSTACLE_REWARD_FLOOR  # noqa: E402
from rider_bench.methods.rider.latent import mlp  # noqa: E402
from rider_bench.rewards import reward_terms  # noqa: E402
from rider_bench.sim.danger import footprint_distances  # noqa: E402
from rider_bench.sim.obstacles import ObstacleSet  # noqa: E402
from rider_bench.sim.terrain import TerrainGrid  # noqa: E402
from rider_bench.worlds.generate import load_world  # noqa: E402

FORWARD_SWEEPS = [22, 23, 0, 1, 2]  # -30 to +30 degrees


@torch.no_grad()
def latents_and_sweeps(nets, recs) -> tuple[torch.Tensor, torch.Tensor]:
    recs = [r for r in recs if r.length and "sweeps" in r.arrays]
    z = torch.cat([episode_latents(nets, r) for r in recs])
    target = torch.cat([torch.as_tensor(r.arrays["sweeps"]).float() for r in recs]) / nets.cfg.clearance_cap
    return z, target.clamp(0.0, 1.0)


def relabel_obstacle(recs, d_min: float) -> None:
    """Each episode's r_obs label recomputed from its recorded poses at `d_min` (in place)."""
    world = load_world("urban", section="train")
    obstacles = ObstacleSet(world.obstacles, TerrainGrid(world))
    for rec in recs:
        poses = rec.arrays[POSE_KEY]
        labels = [reward_terms(0.0, 0.0, 0.0, footprint_distances(obstacles, *map(float, p)), d_min).obstacle
                  for p in poses]
        rec.arrays["obstacle"] = np.maximum(np.asarray(labels, dtype=np.float32), OBSTACLE_REWARD_FLOOR)


def fit_head(head: torch.nn.Module, z: torch.Tensor, target: torch.Tensor, emphasis: torch.Tensor,
             updates: int, seed: int, read) -> None:
    """Adam on MSE of `read(head(z))` against `target`; half of each batch from the `emphasis` rows."""
    gen = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(head.parameters(), lr=1e-3)
    for step in range(updates):
        idx = torch.randint(len(z), (256,), generator=gen)
        if len(emphasis):
            idx = torch.cat([idx, emphasis[torch.randint(len(emphasis), (256,), generator=gen)]])
        loss = F.mse_loss(read(head(z[idx])), target[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % 500 == 0:
            print(json.dumps({"update": step, "loss": round(float(loss.detach()), 5)}), flush=True)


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
    parser.add_argument("--d-min-body", type=float, default=None,
                        help="also refit the obstacle head on r_obs relabelled at this d_min (m)")
    args = parser.parse_args()
    nets, paths = checkpoint_and_episodes(args.checkpoint, args.episodes_dir)
    torch.manual_seed(args.seed)
    cfg = nets.cfg = dataclasses.replace(nets.cfg, sweep_head=True)
    nets.model.heads.sweeps = mlp(cfg.latent_dim, cfg.head_hidden, N_SWEEPS)
    recs = [load_episode(p) for p in paths]
    z, target = latents_and_sweeps(nets, recs)
    if len(z) == 0:
        raise SystemExit(f"error: no frames with sweep labels in {args.episodes_dir}")
    # the frames near obstacles are few (most read the cap): half of each batch comes from them
    near = torch.nonzero(target[:, FORWARD_SWEEPS].min(dim=1).values < 1.0).squeeze(1)
    fit_head(nets.model.heads.sweeps, z, target, near, args.updates, args.seed, torch.sigmoid)
    print(json.dumps({"replay": report(nets, z, target)}))
    if args.d_min_body is not None:
        if not all(POSE_KEY in r.arrays for r in recs if r.length and "sweeps" in r.arrays):
            raise SystemExit(f"error: --d-min-body needs episodes with recorded poses in {args.episodes_dir}")
        kept = [r for r in recs if r.length and "sweeps" in r.arrays]
        relabel_obstacle(kept, args.d_min_body)
        r_obs = torch.cat([torch.as_tensor(r.arrays["obstacle"]) for r in kept]).float()
        nets.cfg = cfg = dataclasses.replace(cfg, d_min_body=args.d_min_body)
        fit_head(nets.model.heads.obstacle, z, r_obs[:, None], torch.nonzero(r_obs < 0).squeeze(1),
                 args.updates, args.seed, lambda out: -F.softplus(out))
        with torch.no_grad():
            pred = -F.softplus(nets.model.heads.obstacle(z)).squeeze(1).numpy()
        print(json.dumps({"obstacle_head_d_min": args.d_min_body, "frames_with_r_obs": int((r_obs < 0).sum()),
                          "r2_replay": round(r_squared(pred, r_obs.numpy()), 3)}))
    drives, crashes = eval_episodes(load_world("urban", section="eval"), cfg, args.eval_episodes,
                                    args.eval_crashes, int(25 * cfg.model_hz), np.random.default_rng(7))
    recs = drives + crashes
    print(json.dumps({"urban_eval": report(nets, *latents_and_sweeps(nets, recs))}))
    save_checkpoint(nets, args.out)
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
