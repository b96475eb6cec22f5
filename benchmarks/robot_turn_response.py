"""The simulated robot's response to commands: speed step response and steady yaw rates while driving.

MPPI's model (`methods/mppi/model.py`, docs/mppi.md) is fitted to these figures, and
docs/simulation.md ("The robot") quotes them. Until 17 Dec (robot model warthog-1) the motors'
free speed was 3.6 m/s and at 2-3 m/s a 1 rad/s command barely turned the robot;
`--free-speed 3.6` reproduces that robot.

* Step: from rest, (3 m/s, 0) for 2 s; speed after 0.2 / 0.4 / 0.6 / 1.0 / 2.0 s.
* Turns: each case drives 3 s straight at v from rest (seed 0),
  then 2 s of (v, omega), and reports the yaw rate and the speed over the last 1.5 s.
* `--world flat` (default): a flat 60 x 80 m test world (`worlds.testing.flat_world`) of one
  `--terrain` (default concrete), so nothing but the tyres shapes the turn;
  `--world urban`: the urban train map's start.

Physics only (no sensor frames). Run: .venv/bin/python benchmarks/robot_turn_response.py [--free-speed F]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from rider_bench.planner import Action
from rider_bench.sim.episode import Episode
from rider_bench.sim.tyres import TyreParams
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.generate import load_world
from rider_bench.worlds.testing import flat_world

SPEEDS = (0.0, 1.0, 1.5, 2.0, 2.5, 3.0)
OMEGAS = (0.5, 1.0, 1.5, 2.0, -1.0)
CONTROL_HZ = 15.0
STRAIGHT_STEPS, TURN_STEPS, MEASURED_STEPS = 45, 30, 22  # 3 s, 2 s, the last ~1.5 s
STEP_TIMES_S = (0.2, 0.4, 0.6, 1.0, 2.0)


def _episode(world, tyres: TyreParams) -> Episode:
    return Episode(world, EpisodeConfig(control_hz=CONTROL_HZ), seed=0, render=False, tyres=tyres)


def step_response(world, tyres: TyreParams) -> list[float]:
    """Speed (m/s) at STEP_TIMES_S after a 3 m/s command from rest."""
    with _episode(world, tyres) as ep:
        ep.reset(seed=0)
        steps = round(max(STEP_TIMES_S) * CONTROL_HZ)
        speeds = [ep.step(Action(3.0, 0.0)).privileged.speed for _ in range(steps)]
    return [speeds[round(t * CONTROL_HZ) - 1] for t in STEP_TIMES_S]


def turn_response(world, tyres: TyreParams, v: float, omega: float) -> tuple[float, float]:
    """(yaw rate rad/s, mean speed m/s) over the last MEASURED_STEPS of the turn; nan if it ended early."""
    with _episode(world, tyres) as ep:
        ep.reset(seed=0)
        yaws, speeds = [], []
        for k in range(STRAIGHT_STEPS + TURN_STEPS):
            out = ep.step(Action(v, 0.0 if k < STRAIGHT_STEPS else omega))
            yaws.append(float(out.privileged.pose[2]))
            speeds.append(out.privileged.speed)
            if out.done:
                return float("nan"), float("nan")
    yaw = np.unwrap(yaws)
    rate = (yaw[-1] - yaw[-1 - MEASURED_STEPS]) * CONTROL_HZ / MEASURED_STEPS
    return float(rate), float(np.mean(speeds[-MEASURED_STEPS:]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--free-speed", type=float, default=None,
                        help="the motors' free surface speed, m/s (default: the simulator's)")
    parser.add_argument("--world", choices=("flat", "urban"), default="flat")
    parser.add_argument("--terrain", default="concrete",
                        help="the flat world's terrain class (concrete, grass, mud, shallow_water)")
    parser.add_argument("--speeds", type=float, nargs="+", default=SPEEDS, help="straight speeds v, m/s")
    args = parser.parse_args()
    tyres = TyreParams() if args.free_speed is None else dataclasses.replace(TyreParams(),
                                                                              free_speed=args.free_speed)
    world = load_world("urban", section="train") if args.world == "urban" else flat_world(60.0, width=60.0,
                                                                                              terrain=args.terrain)
    print(f"motor free speed {tyres.free_speed} m/s, world {args.world}"
          + (f", {args.terrain}" if args.world == "flat" else ""))
    steps = step_response(world, tyres)
    reached = (f"{s:.2f} m/s at {t:.1f} s" for t, s in zip(STEP_TIMES_S, steps, strict=True))
    print("step 0 -> 3 m/s: " + ", ".join(reached))
    for v in args.speeds:
        for omega in OMEGAS:
            rate, speed = turn_response(world, tyres, v, omega)
            print(f"v {v:.1f} m/s, omega {omega:+.1f} rad/s: yaw rate {rate:+.2f} rad/s at {speed:.2f} m/s")


if __name__ == "__main__":
    main()
