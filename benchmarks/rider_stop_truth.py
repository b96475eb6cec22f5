"""Where a planner's trials ended, against the simulator's truth: for each stored trial of one
world, its end pose (heading from the last metre of its path), the footprint's true clearance per
sector and the true time to collision of a few constant commands from there.

docs/rider.md ("Measured: the swept-clearance run") quotes these figures: a stop in front of a
parked car where turning left is free. The heading is read from the path (the robot may have
turned on the spot since), so the figures describe the pose it drove in on.

With `--map-margin M` it also prints which of the commands the `sweeps` start map, fed the true
24 sweeps at that pose, stops within one horizon (2 s) at margin M (`rider_map_oracle.py`'s
test): whether a perfect sweep head would leave a way past.

Run: .venv/bin/python benchmarks/rider_stop_truth.py --db results/scratch/s12/eval.sqlite
         [--world urban] [--planner rider] [--map-margin 0.25]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rider_map_oracle import fine_map_stops  # noqa: E402

from rider_bench.methods.rider.config import RiderConfig  # noqa: E402
from rider_bench.sim.danger import (  # noqa: E402
    sectors_of_sweeps,
    sweep_angles,
    sweep_clearance,
    time_to_collision,
)
from rider_bench.sim.obstacles import ObstacleSet  # noqa: E402
from rider_bench.sim.terrain import TerrainGrid  # noqa: E402
from rider_bench.store import Store, parse_path  # noqa: E402
from rider_bench.worlds.generate import load_world  # noqa: E402

COMMANDS = [(v, w) for v in (0.75, 1.5, 3.0) for w in (0.0, 0.5, -0.5)]  # m/s, rad/s (left positive)


def end_pose(path: np.ndarray) -> tuple[float, float, float]:
    """(x, y, heading) at the path's end; heading from the last point at least 0.3 m back."""
    end = path[-1]
    back = path[np.linalg.norm(path - end, axis=1) > 0.3]
    dx, dy = end - (back[-1] if len(back) else path[0])
    return float(end[0]), float(end[1]), float(np.arctan2(dy, dx))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", type=Path, required=True)
    parser.add_argument("--world", default="urban")
    parser.add_argument("--planner", default="rider")
    parser.add_argument("--map-margin", type=float, default=None)
    args = parser.parse_args()
    if not args.db.is_file():
        parser.error(f"no store at {args.db}")
    world = load_world(args.world, "eval")
    obstacles = ObstacleSet(world.obstacles, TerrainGrid(world))
    with Store(args.db) as store:
        trials = store.trials(world=args.world, section="eval", planners=[args.planner])
    if trials.empty:
        parser.error(f"no eval trials of {args.planner} on {args.world} in {args.db}")
    cfg = RiderConfig(swept_contact_margin=args.map_margin or 0.0, sweep_head=True, swept_map="sweeps")
    for trial in trials.itertuples():
        x, y, yaw = end_pose(parse_path(trial.path))
        sweeps = sweep_clearance(obstacles, x, y, yaw, sweep_angles(), cfg.clearance_cap)
        clearance = sectors_of_sweeps(sweeps)  # `wedge_clearance`, from the sweeps cast once
        ttc = {f"{v}/{w:+}": round(time_to_collision(obstacles, x, y, yaw, v, w, 3.0), 2)
               for v, w in COMMANDS}
        print(f"trial {trial.trial_index}: {trial.reason} after {trial.distance:.1f} m at "
              f"({x:.2f}, {y:.2f}), heading {yaw:.2f} rad")
        print("  true clearance by sector (forward, then counter-clockwise), m:",
              np.round(clearance, 2).tolist())
        print(f"  true time to collision (s) of v m/s / omega rad/s: {ttc}")
        if args.map_margin is not None:
            stops = fine_map_stops(sweeps, cfg, COMMANDS)
            print(f"  stopped by the sweeps map of the true sweeps (margin {args.map_margin} m): "
                  f"{[f'{v}/{w:+}' for (v, w), stop in zip(COMMANDS, stops, strict=True) if stop]}")


if __name__ == "__main__":
    main()
