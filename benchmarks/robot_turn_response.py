"""The simulated robot's steady yaw response: how fast it turns for a turn command while driving.

docs/simulation.md ("The robot", corrected 17 Dec) quotes these figures: driving at 2-3 m/s a
1 rad/s command barely turns the robot, because the motor line (`TyreParams.free_speed`, zero
torque at 3.6 m/s) leaves the outer wheels no drive force.

Each case drives 3 s straight at v on the urban train map's start (seed 0), then 2 s of (v, omega),
and reports the yaw rate over the last 1.5 s. Physics only (no sensor frames).

Run: .venv/bin/python benchmarks/robot_turn_response.py [--free-speed 5.5]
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

CASES = [(1.0, 1.0), (1.5, 1.0), (2.0, 1.0), (2.5, 0.5), (2.5, 1.0), (2.5, 2.0), (3.0, 1.0), (2.5, -1.0)]
CONTROL_HZ = 15.0
STRAIGHT_STEPS, TURN_STEPS, MEASURED_STEPS = 45, 30, 22  # 3 s, 2 s, the last ~1.5 s


def yaw_rate(world, tyres: TyreParams, v: float, omega: float) -> float:
    """rad/s over the last MEASURED_STEPS of the turn; nan if the episode ended early."""
    with Episode(world, EpisodeConfig(control_hz=CONTROL_HZ), seed=0, render=False, tyres=tyres) as ep:
        ep.reset(seed=0)
        yaws = []
        for k in range(STRAIGHT_STEPS + TURN_STEPS):
            out = ep.step(Action(v, 0.0 if k < STRAIGHT_STEPS else omega))
            yaws.append(float(out.privileged.pose[2]))
            if out.done:
                return float("nan")
    yaw = np.unwrap(yaws)
    return float((yaw[-1] - yaw[-1 - MEASURED_STEPS]) * CONTROL_HZ / MEASURED_STEPS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--free-speed", type=float, default=None,
                        help="the motors' free surface speed, m/s (default: the simulator's)")
    args = parser.parse_args()
    tyres = TyreParams() if args.free_speed is None else dataclasses.replace(TyreParams(),
                                                                              free_speed=args.free_speed)
    world = load_world("urban", section="train")
    print(f"motor free speed {tyres.free_speed} m/s")
    for v, omega in CASES:
        rate = yaw_rate(world, tyres, v, omega)
        print(f"v {v:.1f} m/s, then omega {omega:+.1f} rad/s: yaw rate {rate:+.2f} rad/s")


if __name__ == "__main__":
    main()
