"""RIDER's actor's turn commands against the waypoint's bearing, and what turning does in its data.

docs/rider.md ("The actor now steers"; for warthog-1's run "Why the actor turned left everywhere")
quotes these figures. It needs the run's episodes (`results/scratch/rider_w2_episodes/` for the
shipped checkpoint, `rider_local_episodes/` for warthog-1's; not in git) and the close-range eval
set (`benchmarks/rider_encoder_generalisation.py --collect-eval 30`).

Prints, on every `--every`-th replay episode and on the eval set: the actor's mean turn command
(rad/s) and the share of frames turning left, per waypoint-bearing bin; then, per controller of
the replay, the commanded turn rate against the yaw rate the robot then made (the motion label).

Run: .venv/bin/python benchmarks/rider_turn_commands.py [--checkpoint methods/checkpoints/rider.pt]
         [--episodes-dir results/scratch/rider_w2_episodes] [--every 40]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _rider_run import checkpoint_and_episodes  # noqa: E402

from rider_bench.methods.rider.collection import load_episode, saved_episodes  # noqa: E402
from rider_bench.methods.rider.diagnostics import episode_latents  # noqa: E402
from rider_bench.methods.rider.features import goal_features  # noqa: E402

EVAL_SET = Path("results/scratch/encoder_eval_frames")
BEARING_BINS = [(-np.pi, -0.5), (-0.5, -0.1), (-0.1, 0.1), (0.1, 0.5), (0.5, np.pi)]


@torch.no_grad()
def turn_by_bearing(nets, records) -> list[str]:
    cfg = nets.cfg
    omegas, bearings = [], []
    for rec in records:
        if rec.length < 2:
            continue
        waypoint = torch.as_tensor(rec.arrays["waypoint"]).float()
        mean, _ = nets.actor(episode_latents(nets, rec), goal_features(waypoint, cfg.goal_feature_range))
        omegas.append(torch.tanh(mean[:, 1]).numpy() * cfg.max_omega)
        bearings.append(np.arctan2(waypoint[:, 1].numpy(), waypoint[:, 0].numpy()))
    omega, bearing = np.concatenate(omegas), np.concatenate(bearings)
    lines = []
    for lo, hi in BEARING_BINS:
        m = (bearing >= lo) & (bearing < hi)
        lines.append(f"waypoint bearing {lo:+.1f}..{hi:+.1f} rad: {m.sum()} frames, actor omega mean "
                     f"{omega[m].mean():+.2f} rad/s, share turning left {np.mean(omega[m] > 0):.2f}")
    return lines


def command_against_yaw(paths: list[Path], cfg) -> list[str]:
    by_controller: dict[str, tuple[list, list]] = {}
    for path in paths:
        rec = load_episode(path)
        if rec.length < 3:
            continue
        a, moved = rec.arrays, rec.arrays["motion_mask"] > 0
        commanded = a["action"][moved, 1] * cfg.max_omega
        yaw_rate = a["motion"][moved, 2] * cfg.max_omega  # normalised per-step dyaw -> rad/s
        lists = by_controller.setdefault(rec.policy, ([], []))  # the controller that drove it
        lists[0].append(commanded)
        lists[1].append(yaw_rate)
    lines = []
    for name, (commanded, yaw_rate) in by_controller.items():
        c, y = np.concatenate(commanded), np.concatenate(yaw_rate)
        lines.append(f"{name}: {len(c)} frames, commanded omega mean {c.mean():+.2f} (share > 0 "
                     f"{np.mean(c > 0):.2f}), yaw rate mean {y.mean():+.2f}, "
                     f"correlation {np.corrcoef(c, y)[0, 1]:.2f}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=Path("methods/checkpoints/rider.pt"))
    parser.add_argument("--episodes-dir", type=Path, default=Path("results/scratch/rider_w2_episodes"))
    parser.add_argument("--every", type=int, default=40, help="every n-th replay episode for the actor")
    args = parser.parse_args()
    nets, paths = checkpoint_and_episodes(args.checkpoint, args.episodes_dir)
    for line in turn_by_bearing(nets, [load_episode(p) for p in paths[::args.every]]):
        print("replay:", line)
    for line in turn_by_bearing(nets, [load_episode(p) for p in saved_episodes(EVAL_SET)]):
        print("eval set:", line)
    for line in command_against_yaw(paths[::10], nets.cfg):
        print("replay, every 10th episode:", line)


if __name__ == "__main__":
    main()
