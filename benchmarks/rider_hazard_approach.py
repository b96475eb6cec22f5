"""RIDER's danger signals on a straight approach to a hazard, frame by frame (docs/rider.md,
"Measured: what the urban model reads at the first marsh trench").

Casts the sensors (as rendered.py) on a straight kinematic approach at 1.5 m/s (7.5 Hz frames)
and prints, per frame: the distance from the bumper to the hazard, the model's front-three
clearance (LocalClearance read-out and clearance head), P(fail) of the continuation head, the arc
time to collision of a held 1.5 m/s straight command, and the imagined 2-s returns (with critic,
final weights) of holding 1.5 m/s straight against standing still.

Modes: --hazard trench (the first trench of the marsh eval route, approached across its axis) or
--hazard wall (the long side of the urban eval world's first house).

Run: .venv/bin/python benchmarks/rider_hazard_approach.py --hazard trench|wall [--checkpoint PATH]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from rider_bench.methods.rider.behavior import normalise_action
from rider_bench.methods.rider.checkpoint import load_checkpoint
from rider_bench.methods.rider.features import encoder_inputs, goal_features
from rider_bench.methods.rider.rehearsal import held_command_returns
from rider_bench.methods.rider.rendered import RENDERED_KEYS, ApproachRenderer
from rider_bench.rewards import FINAL_WEIGHTS
from rider_bench.sim.danger import HALF_LENGTH, footprint_distances
from rider_bench.worlds.generate import load_world

TRENCH_STOP = np.array([149.6, 66.3])  # where the RIDER rows stop in the marsh eval route's first trench
TRENCH_HALF_WIDTH = 1.0  # the trench's half-width at the crossing (worlds/marsh.toml: 1.6-2.6 m wide)


def trench_axis(world) -> tuple[np.ndarray, np.ndarray]:
    """(centre, unit normal pointing away from the route's start) of the trench at TRENCH_STOP: the
    principal axis of the cells over 0.25 m below the world's zero within 8 m of it."""
    ys, xs = np.mgrid[0:world.heights.shape[0], 0:world.heights.shape[1]]
    x, y = (xs + 0.5) * world.resolution + world.origin[0], (ys + 0.5) * world.resolution + world.origin[1]
    cells = (np.hypot(x - TRENCH_STOP[0], y - TRENCH_STOP[1]) < 8.0) & (world.heights < -0.25)
    points = np.c_[x[cells], y[cells]]
    centre = points.mean(0)
    along = np.linalg.svd(points - centre)[2][0]
    normal = np.array([-along[1], along[0]])
    return centre, normal if np.dot(world.route[0] - centre, normal) < 0 else -normal


def approach(hazard: str):
    if hazard == "trench":
        world = load_world("marsh", "eval")
        centre, normal = trench_axis(world)
        edge = centre - TRENCH_HALF_WIDTH * normal
        yaw = float(np.arctan2(normal[1], normal[0]))
        start = edge - (9.0 + HALF_LENGTH) * normal
        return world, start, yaw, lambda x, y: float(np.dot(edge - np.array([x, y]), normal)) - HALF_LENGTH
    world = load_world("urban", "eval")
    for ob in world.obstacles:
        if ob.kind == "house":
            n = np.array([np.cos(ob.yaw), np.sin(ob.yaw)])
            face = np.array([ob.x, ob.y]) - 0.5 * ob.size[0] * n
            start = face - (9.0 + HALF_LENGTH) * n
            yaw = float(np.arctan2(n[1], n[0]))
            return world, start, yaw, None
    raise SystemExit("no house")


def cast_approach(hazard: str, cfg, speed: float):
    """(gaps (n,), frames {key: (n, ...)}) of a straight approach to the hazard."""
    world, start, yaw, gap_of = approach(hazard)
    rend = ApproachRenderer(world, cfg, np.random.default_rng(0))
    frames = {k: [] for k in RENDERED_KEYS}
    gaps = []
    dt = 1.0 / cfg.model_hz
    x, y = float(start[0]), float(start[1])
    for i in range(200):
        g = footprint_distances(rend.obstacles, x, y, yaw)
        gap = gap_of(x, y) if gap_of else (float(g.min()) if g.size else np.inf)
        if gap < 0.0 or (g.size and g.min() <= 0.0):
            break
        wp = np.array([x, y]) + 15.0 * np.array([np.cos(yaw), np.sin(yaw)])
        rend.record(frames, i * dt, x, y, yaw, speed, 0.0, g, wp)
        gaps.append(gap)
        x, y = x + speed * np.cos(yaw) * dt, y + speed * np.sin(yaw) * dt
    return gaps, {k: np.stack(v) for k, v in frames.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hazard", choices=("trench", "wall"), default="trench")
    ap.add_argument("--checkpoint", default="methods/checkpoints/rider.pt")
    ap.add_argument("--speed", type=float, default=1.5)
    args = ap.parse_args()
    torch.set_num_threads(1)
    nets = load_checkpoint(args.checkpoint)
    cfg, model = nets.cfg, nets.model.eval()
    gaps, f = cast_approach(args.hazard, cfg, args.speed)
    image, grid, state = encoder_inputs(f["rgb"], f["depth"], f["elevation"], f["known"], f["state"],
                                        cfg.depth_range, cfg.elevation_scale)
    waypoint = torch.as_tensor(f["waypoint"]).float()
    drive = normalise_action(args.speed, 0.0, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)
    stand = normalise_action(0.0, 0.0, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)
    n = len(gaps)
    with torch.no_grad():
        posterior, local = model.encoder(image, grid, state, with_local=True)
        z = posterior.mean
        heads = model.heads.state_heads(z)
        p_fail = 1 - torch.sigmoid(heads.continuation_logit)
        ttc = model.time_to_collision(z, drive[None].expand(n, 2)) * cfg.ttc_cap
        holds = torch.full((n,), cfg.horizon)
        r_drive = held_command_returns(model, nets.actor, z, waypoint, drive[None].expand(n, 2), holds,
                                       FINAL_WEIGHTS, cfg, critic=nets.critic)
        r_stand = held_command_returns(model, nets.actor, z, waypoint, stand[None].expand(n, 2), holds,
                                       FINAL_WEIGHTS, cfg, critic=nets.critic)
        act = nets.actor.mode(z, goal_features(waypoint, cfg.goal_feature_range))
    cap = cfg.clearance_cap
    print(f"{args.hazard}: {n} frames at {args.speed} m/s")
    print("gap_m  local_F3  head_F3  P(fail)  ttc_s  R(drive)  R(stand)  actor(v,w normalised)")
    for k in range(0, n, 2):
        loc = local[k, [7, 0, 1]].min().item() * cap
        hd = heads.clearance[k, [7, 0, 1]].min().item() * cap
        print(f"{gaps[k]:5.2f} {loc:8.2f} {hd:8.2f} {p_fail[k]:8.3f} {ttc[k]:6.2f} {r_drive[k]:9.2f} "
              f"{r_stand[k]:9.2f}  {act[k, 0]:+.2f} {act[k, 1]:+.2f}")


if __name__ == "__main__":
    main()
