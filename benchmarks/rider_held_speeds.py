"""Held straight speeds in RIDER checkpoints' own models: which speed does each model rate best?

docs/rider.md ("Measured: a little reverse at gamma 0.99") quotes these figures. One checkpoint
(`--driver`) drives `--seconds` on a train-section world at the training rates
(`stop_diagnosis.drive`, seed 0); from its frames (after the first 20), each checkpoint in
`--checkpoints` rates constant straight commands of `--speeds` m/s held over its horizon (2 s),
with eq. (2)'s final weights: the imagined return by term and the critic's end value
(`rehearsal.held_command_returns`), and how far its motion head moves the waypoint towards the
robot against the kinematic v * horizon. Checkpoints of one run share the world model, so their
terms agree and only the critic differs.

Run: .venv/bin/python benchmarks/rider_held_speeds.py --driver <run>/rider_candidates/candidate_0.pt
         --checkpoints <run>/rider_candidates/candidate_0.pt <run>/rider_candidates/candidate_1.pt
         [--speeds -0.3 0 0.75 1.5 3] [--seconds 60] [--variant 0]
"""

from __future__ import annotations

import argparse
import json

import torch

from rider_bench.methods.rider.behavior import normalise_action
from rider_bench.methods.rider.checkpoint import load_checkpoint
from rider_bench.methods.rider.diagnostics import episode_latents
from rider_bench.methods.rider.features import goal_features
from rider_bench.methods.rider.rehearsal import held_command_returns
from rider_bench.methods.rider.stop_diagnosis import drive
from rider_bench.rewards import FINAL_WEIGHTS

SKIP_FRAMES = 20  # the first frames, before the robot has reached speed


@torch.no_grad()
def held_speed_scores(nets, z0: torch.Tensor, waypoint0: torch.Tensor, speed: float) -> dict:
    """One straight command of `speed` m/s held from every start latent z0 (N, q), waypoint0 (N, 2)."""
    cfg = nets.cfg
    command = normalise_action(speed, 0.0, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)
    command = command[None].expand(len(z0), 2)
    parts: dict[str, torch.Tensor] = {}
    end: dict[str, torch.Tensor] = {}  # the one rollout's end waypoint (the command is held throughout)
    total = held_command_returns(nets.model, nets.actor, z0, waypoint0, command,
                                 torch.full((len(z0),), cfg.horizon), FINAL_WEIGHTS, cfg,
                                 critic=nets.critic, breakdown=parts, end=end)
    waypoint = end["waypoint"]
    return {"return_with_critic": round(float(total.mean()), 2),
            **{name: round(float(part.mean()), 2) for name, part in parts.items()},
            "waypoint_approach_m": round(float((waypoint0.norm(dim=-1) - waypoint.norm(dim=-1)).mean()), 2),
            "kinematic_m": round(speed * cfg.horizon / cfg.model_hz, 2)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--driver", required=True)
    parser.add_argument("--checkpoints", nargs="+", required=True)
    parser.add_argument("--speeds", nargs="+", type=float, default=[-0.3, 0.0, 0.75, 1.5, 3.0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--variant", type=int, default=0)
    args = parser.parse_args(argv)

    torch.set_num_threads(1)
    _, rec = drive("urban", args.seconds, args.driver, section="train", variant=args.variant)
    print(f"frames of {args.driver}: {rec.reason}, {rec.progress:.1f} m, {rec.length} frames")
    for path in args.checkpoints:
        nets = load_checkpoint(path)
        z = episode_latents(nets, rec)[SKIP_FRAMES:]
        waypoint = torch.as_tensor(rec.arrays["waypoint"][SKIP_FRAMES:]).float()
        actor = nets.actor.mode(z, goal_features(waypoint, nets.cfg.goal_feature_range)).mean(0)
        print(f"{path}: actor mean (normalised) {[round(x, 3) for x in actor.tolist()]}")
        for speed in args.speeds:  # the frames are encoded once per checkpoint, above
            print(f"  {speed:+.2f} m/s {json.dumps(held_speed_scores(nets, z, waypoint, speed))}")


if __name__ == "__main__":
    main()
