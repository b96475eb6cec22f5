"""What RIDER's model rates where a stored trial ended: held commands' imagined 2-s returns against
the actor's own command, frame by frame over the trial's last path points (docs/rider.md,
"Measured: planning with the steps model").

The sensors are cast at the trial's stored path points (every 0.5 s; yaw from successive points,
kinematic at 0.3 m/s), so it reads the place, not a replay. The goal is the route waypoint the
harness had then (`RouteTracker` along the path). Per frame it prints the footprint's true gap to
the nearest obstacle, the waypoint in the robot frame, the actor's mean (normalised v, omega) and
the model's front clearance read (the nearest of the three front sectors, from its clearance head)
beside the label the simulator gives, its P(contact within the failure horizon), and the return,
with the critic, of standing, creeping at 0.3 m/s, 1 m/s straight, turning in place
left and right, and a 0.5 m/s arc either way.

Run: .venv/bin/python benchmarks/rider_pocket_probe.py --db STORE --world marsh --trial 0
     [--planner rider] [--checkpoint PATH] [--frames 9]
"""

from __future__ import annotations

import argparse
import json
import sqlite3

import numpy as np
import torch

from rider_bench.methods.rider.behavior import normalise_action
from rider_bench.methods.rider.checkpoint import load_checkpoint
from rider_bench.methods.rider.diagnostics import (
    failure_probability,
    front_clearance_head,
    front_clearance_label,
)
from rider_bench.methods.rider.features import encoder_inputs, goal_features
from rider_bench.methods.rider.rehearsal import held_command_returns
from rider_bench.methods.rider.rendered import RENDERED_KEYS, ApproachRenderer
from rider_bench.rewards import FINAL_WEIGHTS
from rider_bench.sim.danger import footprint_distances
from rider_bench.sim.route import RouteTracker
from rider_bench.worlds.variants import load_variant

PROBE_SPEED = 0.3  # m/s the frames are cast at: the creep the trials ended in


def held_commands(max_omega: float) -> dict[str, tuple[float, float]]:
    """(v m/s, omega rad/s) of each command held over the horizon."""
    return {"stand": (0.0, 0.0), "creep0.3": (0.3, 0.0), "v1.0": (1.0, 0.0), "spinL": (0.0, max_omega),
            "spinR": (0.0, -max_omega), "arcL": (0.5, 0.6 * max_omega), "arcR": (0.5, -0.6 * max_omega)}


def trial_path(db: str, world: str, planner: str, trial: int, variant: int) -> tuple[np.ndarray, str]:
    row = sqlite3.connect(db).execute(
        "select path, section from trials where world=? and planner=? and trial_index=? and variant=? "
        "order by id desc limit 1", (world, planner, trial, variant)).fetchone()
    if row is None:
        raise SystemExit(f"no {planner} trial {trial} on {world} variant {variant} in {db}")
    return np.array(json.loads(row[0])), row[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--db", required=True)
    ap.add_argument("--world", default="marsh")
    ap.add_argument("--planner", default="rider")
    ap.add_argument("--trial", type=int, default=0)
    ap.add_argument("--variant", type=int, default=0)
    ap.add_argument("--checkpoint", default="methods/checkpoints/rider.pt")
    ap.add_argument("--frames", type=int, default=9, help="last path points to read")
    args = ap.parse_args()
    torch.set_num_threads(1)
    nets = load_checkpoint(args.checkpoint)
    cfg, model = nets.cfg, nets.model.eval()
    path, section = trial_path(args.db, args.world, args.planner, args.trial, args.variant)
    world = load_variant(args.world, section, args.variant)
    tracker = RouteTracker(np.asarray(world.route))
    rend = ApproachRenderer(world, cfg, np.random.default_rng(0))
    frames = {k: [] for k in RENDERED_KEYS}
    rows = []
    for i in range(1, len(path)):
        (x0, y0), (x, y) = path[i - 1], path[i]
        tracker.update(x, y)
        if i < len(path) - args.frames or np.hypot(x - x0, y - y0) < 1e-3:
            continue
        yaw = float(np.arctan2(y - y0, x - x0))
        gaps = footprint_distances(rend.obstacles, x, y, yaw)
        goal = tracker.points[tracker.waypoint_index]
        rend.record(frames, i * 0.5, x, y, yaw, PROBE_SPEED, 0.0, gaps, goal)
        rows.append((x, y, np.degrees(yaw), float(gaps.min()) if gaps.size else np.inf))
    f = {k: np.stack(v) for k, v in frames.items()}
    image, grid, state = encoder_inputs(f["rgb"], f["depth"], f["elevation"], f["known"], f["state"],
                                        cfg.depth_range, cfg.elevation_scale)
    waypoint = torch.as_tensor(f["waypoint"]).float()
    n, commands = len(rows), held_commands(cfg.max_omega)
    with torch.no_grad():
        z = model.encoder(image, grid, state).mean
        actor = nets.actor.mode(z, goal_features(waypoint, cfg.goal_feature_range))
        front_read = front_clearance_head(model, z, cfg.clearance_cap)
        p_fail = failure_probability(model, z, cfg)
        returns = {}
        for name, (v, w) in commands.items():
            a = normalise_action(v, w, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)[None].expand(n, 2)
            holds = torch.full((n,), cfg.horizon)
            returns[name] = held_command_returns(model, nets.actor, z, waypoint, a, holds, FINAL_WEIGHTS, cfg,
                                                 critic=nets.critic)
    print(f"{args.planner} trial {args.trial} on {args.world} ({section}, variant {args.variant}), "
          f"ended at ({path[-1][0]:.1f}, {path[-1][1]:.1f}); checkpoint {args.checkpoint}")
    front_true = front_clearance_label(f["clearance"], cfg.clearance_cap)
    print("x y yaw_deg gap_m | front clearance true read | P(fail) | waypoint (robot frame) | "
          "actor (v, w normalised) | returns: "
          + " ".join(f"{k:>8}" for k in commands))
    for k, (x, y, yaw_deg, gap) in enumerate(rows):
        best = max(commands, key=lambda c: float(returns[c][k]))
        print(f"{x:.1f} {y:.1f} {yaw_deg:+4.0f} {gap:5.2f} | {front_true[k]:4.1f} {front_read[k]:4.1f} | "
              f"{p_fail[k]:.2f} | {waypoint[k, 0]:+5.1f} {waypoint[k, 1]:+5.1f} | "
              f"{actor[k, 0]:+.2f} {actor[k, 1]:+.2f} | "
              + " ".join(f"{returns[c][k]:8.1f}" for c in commands) + f"  best {best}")


if __name__ == "__main__":
    main()
