"""The simulated robot driving straight up a uniform slope from rest: speed reached by commanded
speed, slope and terrain.

docs/simulation.md ("Slow wheels on soft ground") quotes these figures. A wheel whose motor holds
its surface speed u while the robot stalls slides at full slip, so a real robot climbs a slope
whenever grip allows (tan(slope) < mu - C_rr), whatever u is. The tyre model regularises its
slip ratio by V0 (`TyreParams.low_speed`, 1 m/s): s = (u - v) / max(|u|, |v|, V0), so at u < V0
the slip, and the grip it builds, is capped at u / V0. This script shows what that cap does.

Physics only (no sensor frames); a flat test world (`worlds.testing.flat_world`) tilted along the
route. Run: .venv/bin/python benchmarks/robot_slope_climb.py [--terrain grass mud] [--low-speed V0]
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from rider_bench.planner import Action
from rider_bench.sim.episode import Episode
from rider_bench.sim.tyres import TyreParams
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.testing import CLASS_INDEX, TEST_CLASSES, flat_world

CONTROL_HZ = 15.0
SECONDS, MEASURED_S = 8.0, 3.0


def climb_speed(terrain: str, slope_deg: float, command: float, tyres: TyreParams) -> float:
    """Mean ground speed (m/s) over the last MEASURED_S of SECONDS at (command, 0) up the slope."""
    rise = math.tan(math.radians(slope_deg))
    world = flat_world(60.0, width=20.0, terrain=terrain, heights=lambda x, y: rise * np.maximum(x, 0.0))
    steps = round(SECONDS * CONTROL_HZ)
    with Episode(world, EpisodeConfig(control_hz=CONTROL_HZ, stuck_window=1e9), seed=0, render=False,
                 tyres=tyres) as ep:
        ep.reset(seed=0)
        speeds = []
        for _ in range(steps):
            out = ep.step(Action(command, 0.0))
            speeds.append(out.privileged.speed)
            if out.done:
                break
    return float(np.mean(speeds[-round(MEASURED_S * CONTROL_HZ):]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--terrain", nargs="+", default=["grass", "mud"], choices=sorted(CLASS_INDEX))
    parser.add_argument("--slopes", type=float, nargs="+", default=[0.0, 5.0, 10.0, 15.0], help="degrees")
    parser.add_argument("--commands", type=float, nargs="+", default=[0.3, 0.5, 1.0, 2.0], help="m/s")
    parser.add_argument("--low-speed", type=float, default=None, help="V0, m/s (default: the simulator's)")
    args = parser.parse_args()
    tyres = TyreParams()
    if args.low_speed is not None:
        tyres = dataclasses.replace(tyres, low_speed=args.low_speed)
    print(f"V0 {tyres.low_speed} m/s; speed over the last {MEASURED_S:.0f} s of {SECONDS:.0f} s from rest")
    for terrain in args.terrain:
        cls = TEST_CLASSES[CLASS_INDEX[terrain]]
        limit = math.degrees(math.atan(cls.friction - cls.rolling_resistance))
        print(f"{terrain} (mu {cls.friction}, C_rr {cls.rolling_resistance}; "
              f"grip allows up to {limit:.0f} deg)")
        for slope in args.slopes:
            row = ", ".join(f"{c:.1f} -> {climb_speed(terrain, slope, c, tyres):.2f}" for c in args.commands)
            print(f"  {slope:4.1f} deg: commanded -> reached m/s: {row}")


if __name__ == "__main__":
    main()
