"""With the waypoint straight ahead: which turn RIDER's own model rates best, and which way the
dynamics estimator's gradient pushes the actor's first turn command.

docs/rider.md ("The left bias") quotes these figures. On replay frames of the run's episodes
whose waypoint lies within 0.1 rad of straight ahead and over 4 m away, it prints
(1) the imagined 2-s return (eq. (2) terms, failure penalty, critic at the end) of each constant
command, v in {1.5, 3} m/s and omega in {-1, -0.5, 0, 0.5, 1} rad/s; (2) the gradient of each
term of an actor rollout with respect to its first command's omega, with that first command the
actor's own and with it straight (omega 0), the rest of the rollout the actor's.

Run: .venv/bin/python benchmarks/rider_turn_values.py [--checkpoint methods/checkpoints/rider.pt]
         [--episodes-dir results/scratch/rider_ad_episodes]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _rider_run import checkpoint_and_episodes  # noqa: E402

from rider_bench.methods.rider.behavior import normalise_action  # noqa: E402
from rider_bench.methods.rider.collection import load_episode  # noqa: E402
from rider_bench.methods.rider.diagnostics import episode_latents  # noqa: E402
from rider_bench.methods.rider.features import goal_features  # noqa: E402
from rider_bench.methods.rider.rehearsal import held_command_returns, imagined_step, weighted_parts  # noqa: E402
from rider_bench.rewards import FINAL_WEIGHTS  # noqa: E402


def straight_ahead_frames(nets, paths, episodes: int = 60) -> tuple[torch.Tensor, torch.Tensor]:
    rng = np.random.default_rng(1)
    picked = rng.choice(len(paths), min(episodes, len(paths)), replace=False)
    records = [load_episode(paths[i]) for i in picked]
    with torch.no_grad():
        z = torch.cat([episode_latents(nets, r) for r in records])
    waypoint = torch.as_tensor(np.concatenate([r.arrays["waypoint"] for r in records])).float()
    keep = (torch.atan2(waypoint[:, 1], waypoint[:, 0]).abs() < 0.1) & (waypoint.norm(dim=-1) > 4)
    return z[keep], waypoint[keep]


def held_returns(nets, z, waypoint) -> None:
    cfg = nets.cfg
    for v in (1.5, 3.0):
        for w in (-1.0, -0.5, 0.0, 0.5, 1.0):
            command = normalise_action(v, w, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)
            parts: dict[str, torch.Tensor] = {}
            total = held_command_returns(nets.model, nets.actor, z, waypoint, command[None].expand(len(z), 2),
                                         torch.full((len(z),), cfg.horizon), FINAL_WEIGHTS, cfg,
                                         critic=nets.critic, breakdown=parts)
            terms = ", ".join(f"{k} {float(p.mean()):+.2f}" for k, p in parts.items())
            print(f"held {v} m/s, {w:+.1f} rad/s: return {float(total.mean()):+.2f} ({terms})")


def first_turn_gradient(nets, z, waypoint, straight: bool) -> None:
    cfg = nets.cfg
    nets.model.requires_grad_(False)
    with torch.no_grad():
        first = nets.actor.mode(z, goal_features(waypoint, cfg.goal_feature_range)).clone()
    if straight:
        first[:, 1] = 0.0
    first.requires_grad_(True)
    parts: dict[str, torch.Tensor] = {}
    zt, wp = z, waypoint
    for t in range(cfg.horizon):
        action = first if t == 0 else nets.actor.mode(zt, goal_features(wp, cfg.goal_feature_range))
        zt, wp, _, _, terms = imagined_step(nets.model, zt, wp, action, FINAL_WEIGHTS, cfg, None)
        for k, v in weighted_parts(terms, FINAL_WEIGHTS, cfg).items():
            parts[k] = parts.get(k, 0.0) + cfg.gamma ** t * v
    parts["critic"] = cfg.gamma ** cfg.horizon * nets.critic(zt, goal_features(wp, cfg.goal_feature_range))
    own = float(first[:, 1].mean().detach()) * cfg.max_omega
    label = "straight (omega 0)" if straight else f"the actor's ({own:+.2f} rad/s)"
    grads = []
    for k, v in parts.items():
        (g,) = torch.autograd.grad(v.sum(), first, retain_graph=True)
        grads.append(f"{k} {float(g[:, 1].mean()):+.3f}")
    print(f"first command {label}: d(term)/d(normalised omega), mean per frame: {', '.join(grads)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--episodes-dir", type=Path, default=Path("results/scratch/rider_ad_episodes"))
    args = parser.parse_args()
    nets, paths = checkpoint_and_episodes(args.checkpoint, args.episodes_dir)
    z, waypoint = straight_ahead_frames(nets, paths)
    print(f"{len(z)} replay frames with the waypoint within 0.1 rad of straight ahead")
    with torch.no_grad():
        held_returns(nets, z, waypoint)
    for straight in (False, True):
        first_turn_gradient(nets, z, waypoint, straight)


if __name__ == "__main__":
    main()
