"""How a trial ends on rough ground: the robot's own mechanics at its end, from the simulator.

Drives a planner on a section's route at the protocol's rates and prints, per trial, how it ended
and then: pitch and roll; each wheel's load and the body's own ground contact force, averaged over
the last 2 s (a body that carries weight is high-centred); the rise of the ground within 1 m ahead
of the front axle (a step taller than the wheel radius, 0.3 m, is a wall to the wheels) and the
ground under the front axle over the ground under the rear one; whether the pitch is past what the
ground's grip holds (atan mu); the mean commanded and true speed over the last 10 s (a wheel
slower than the tyre model's slip floor V0 pulls with at most u / V0 of its grip:
docs/simulation.md, "Slow wheels on soft ground"). `--low-speed` drives the same trials with
another V0: a counterfactual, not the benchmark's robot. `--seeds` are episode seeds as given;
`--trials 0 1 2 3 4` replays the protocol's own trials (trial index i of `rider-bench run --seed
0` has episode seed `identity.trial_seed(0, i)`), so its endings are the stored ones.

docs/rider.md ("Measured: what ends RIDER's marsh trials") quotes:

    .venv/bin/python benchmarks/trial_end_mechanics.py --planner rider --world marsh --seeds 0 1
    .venv/bin/python benchmarks/trial_end_mechanics.py --planner rider --world marsh --seeds 0 1 \\
        --checkpoint results/checkpoints/rider_steps_route_ahead_seed1.pt
    ... --low-speed 0.1   # the same trials with a 0.1 m/s slip floor
    .venv/bin/python benchmarks/trial_end_mechanics.py --planner rider --world marsh --variant 1 \\
        --trials 0 1 2 3 4   # the extended table's trials of generated marsh world 1
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections import deque
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pybullet as p

from rider_bench.identity import trial_seed
from rider_bench.planner import Planner
from rider_bench.registry import load_planner
from rider_bench.sim.episode import Episode
from rider_bench.sim.sensors import TrueState
from rider_bench.sim.terrain import TerrainGrid
from rider_bench.sim.tyres import TyreParams
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.variants import load_variant
from rider_bench.worlds.world import World

LAST_S = 10.0  # seconds before the end over which commanded and true speed are averaged
CONTACT_S = 2.0  # seconds before the end over which wheel loads and the body's contact are averaged
AXLE_X = 0.5  # metres from the base to each axle (warthog.urdf)
AHEAD_M = 1.0  # metres ahead of the front axle searched for the ground's rise
HIGH_CENTRED_SHARE = 0.1  # body ground contact above this share of the robot's weight
WHEEL_OFF_N = 50.0  # a wheel carrying less (averaged) is off the ground: a quarter of the weight is ~690 N


def body_ground_force(ep: Episode) -> float:
    """Newtons the chassis itself (not its wheels) presses on the ground."""
    contacts = p.getContactPoints(bodyA=ep.robot.body, bodyB=ep.scene.ground, linkIndexA=-1,
                                  physicsClientId=ep.client)
    return float(sum(c[9] for c in contacts))


def robot_weight(ep: Episode) -> float:
    links = range(-1, p.getNumJoints(ep.robot.body, physicsClientId=ep.client))
    return 9.81 * sum(p.getDynamicsInfo(ep.robot.body, k, physicsClientId=ep.client)[0] for k in links)


def ground_rises(terrain: TerrainGrid, state: TrueState) -> tuple[float, float]:
    """(highest ground within AHEAD_M ahead of the front axle above the ground under it, ground under
    the front axle above the ground under the rear axle), along the robot's heading."""
    fx, fy = state.rot[0, 0], state.rot[1, 0]
    norm = math.hypot(fx, fy) or 1.0
    fx, fy = fx / norm, fy / norm
    front, rear = (state.position + state.rot @ np.array([sx * AXLE_X, 0.0, 0.0]) for sx in (1.0, -1.0))
    s = np.linspace(0.0, AHEAD_M, 9)
    ahead = terrain.height(front[0] + s * fx, front[1] + s * fy)
    under_rear = terrain.height(np.array([rear[0]]), np.array([rear[1]]))[0]
    return float(ahead.max() - ahead[0]), float(ahead[0] - under_rear)


def drive(planner_name: str, checkpoint: str | None, world_name: str, variant: int, seed: int,
          low_speed: float | None) -> dict:
    """One trial on a section's eval world -> how it ended and the robot's mechanics at its end."""
    import torch

    torch.set_num_threads(1)  # one trial a core
    world = load_variant(world_name, "eval", variant)
    return drive_world(world, load_planner(planner_name, checkpoint), seed, low_speed)


def drive_world(world: World, planner: Planner, seed: int, low_speed: float | None = None) -> dict:
    """One trial of `planner` on `world` -> how it ended and the robot's mechanics at its last tick."""
    terrain = TerrainGrid(world)
    tyres = TyreParams() if low_speed is None else dataclasses.replace(TyreParams(), low_speed=low_speed)
    commands: list[tuple[float, float, float]] = []  # (time, commanded v, true speed)
    config = EpisodeConfig(act_timeout_s=10.0)
    # contact forces of one tick swing with the penalty contacts: loads are averaged over CONTACT_S
    contacts: deque[tuple[float, list[float]]] = deque(maxlen=max(1, round(CONTACT_S * config.control_hz)))
    with Episode(world, config, seed, tyres=tyres) as ep:
        task, obs = ep.reset()
        planner.reset(task, seed)
        while not ep.done:
            action = planner.act(obs)
            outcome = ep.step(action)
            obs = outcome.obs
            commands.append((ep.time, float(action.v), outcome.privileged.speed))
            contacts.append((body_ground_force(ep), list(ep.robot.wheel_loads)))
        result = ep.result()
        state = ep.true_state()
        x, y = float(state.position[0]), float(state.position[1])
        roll, pitch, _ = (float(v) for v in state.rpy)
        rise, axle_rise = ground_rises(terrain, state)
        grip_class = terrain.classes[terrain.class_at_point(x, y)]
        last = np.array([c[1:] for c in commands if c[0] >= ep.time - LAST_S])
        return {"seed": seed, "reason": result.reason, "distance": result.distance, "time": result.time,
                "x": x, "y": y, "pitch_deg": math.degrees(pitch), "roll_deg": math.degrees(roll),
                "wheel_loads": np.mean([c[1] for c in contacts], axis=0).tolist(),
                "body_share": float(np.mean([c[0] for c in contacts])) / robot_weight(ep),
                "rise_ahead": rise, "axle_rise": axle_rise,
                # the steepest pitch the ground's grip holds the robot on, rolling resistance aside
                "grip_pitch_deg": math.degrees(math.atan(grip_class.friction)),
                "command_v": float(last[:, 0].mean()), "speed": float(last[:, 1].mean()),
                "terrain": grip_class.name, "v0": tyres.low_speed}


def reading(r: dict) -> str:
    """The mechanics in words, by this script's fixed thresholds."""
    words = []
    if r["body_share"] >= HIGH_CENTRED_SHARE:
        words.append(f"high-centred (the body carries {r['body_share']:.0%} of the weight)")
    radius = TyreParams().radius
    if abs(r["pitch_deg"]) >= r["grip_pitch_deg"]:
        words.append(f"pitched {abs(r['pitch_deg']):.0f} deg, past the {r['grip_pitch_deg']:.0f} deg its "
                     f"ground's grip holds (atan mu)")
    if abs(r["axle_rise"]) >= radius:
        words.append(f"the ground under its axles {abs(r['axle_rise']):.2f} m apart in height")
    if r["rise_ahead"] >= radius:
        words.append(f"a {r['rise_ahead']:.2f} m rise ahead of the front wheels (radius {radius} m)")
    off = sum(load < WHEEL_OFF_N for load in r["wheel_loads"])
    if off:
        words.append(f"{off} wheel(s) off the ground (under {WHEEL_OFF_N:.0f} N)")
    if abs(r["command_v"]) < r["v0"]:
        words.append(f"wheels commanded below the slip floor V0 = {r['v0']} m/s")
    return "; ".join(words) or "none of these"


def episode_seeds(seeds: list[int], trials: list[int] | None, run_seed: int = 0) -> list[int]:
    """The episode seeds to drive: `seeds` as given, or those of the protocol's trial indices."""
    return list(seeds) if trials is None else [trial_seed(run_seed, i) for i in trials]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planner", default="rider")
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--world", default="marsh")
    ap.add_argument("--variant", type=int, default=0, help="0: the section's own world")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="episode seeds as given")
    ap.add_argument("--trials", type=int, nargs="+", default=None,
                    help="trial indices of `rider-bench run --seed 0`: the protocol's trials (not --seeds)")
    ap.add_argument("--low-speed", type=float, default=None, help="V0 in m/s (default: the robot's own)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)

    seeds = episode_seeds(args.seeds, args.trials)
    jobs = [(args.planner, args.checkpoint, args.world, args.variant, s, args.low_speed) for s in seeds]
    with ProcessPoolExecutor(min(args.workers, len(jobs))) as pool:
        for r in pool.map(drive, *zip(*jobs, strict=True)):
            print(f"{args.planner} {args.world} variant {args.variant} seed {r['seed']} (V0 {r['v0']} m/s): "
                  f"{r['reason']} after {r['distance']:.1f} m, {r['time']:.1f} s, "
                  f"at ({r['x']:.1f}, {r['y']:.1f}) on {r['terrain']}")
            loads = ", ".join(f"{v:.0f}" for v in r["wheel_loads"])
            print(f"  pitch {r['pitch_deg']:.1f} deg, roll {r['roll_deg']:.1f} deg; wheel loads {loads} N; "
                  f"body on the ground {r['body_share']:.0%} of the weight; "
                  f"rise ahead {r['rise_ahead']:.2f} m, front over rear axle {r['axle_rise']:+.2f} m; "
                  f"last {LAST_S:.0f} s: commanded {r['command_v']:.2f} m/s, true {r['speed']:.2f} m/s")
            print(f"  reading: {reading(r)}", flush=True)


if __name__ == "__main__":
    main()
