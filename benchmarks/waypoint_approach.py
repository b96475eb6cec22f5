"""How stored trials behave near the route's waypoints: stuck endings near one, and speed by the
distance to the next one.

The waypoint a planner is given is the harness's next one (`RouteTracker`), so a planner whose
imagined reward ends at its waypoint stops short of it (docs/rider.md, "Measured: planning with
the steps model" and the route-ahead run of session 31). Two reports, from a store:

- `stuck`: every trial that ended stuck within `--radius` of the next or the last passed waypoint;
- `speed`: mean speed along successful trials (paths stored every 0.5 s) binned by the distance
  from the robot to the next waypoint.

Run: .venv/bin/python benchmarks/waypoint_approach.py stuck --db <run>/rider_candidates/validation.sqlite
     .venv/bin/python benchmarks/waypoint_approach.py speed --db <store> --planner rider --world urban
"""

from __future__ import annotations

import argparse

import numpy as np
from speed_profile import speeds as path_speeds  # benchmarks/, on the path when run as a script

from rider_bench.sim.route import RouteTracker
from rider_bench.store import Store, parse_path
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.variants import load_variant

SPEED_BINS_M = np.array([0, 1, 2, 3, 5, 8, 12, 20, 40])


def tracker_for(row) -> RouteTracker:
    """A fresh tracker on the route the trial drove."""
    return RouteTracker(np.asarray(load_variant(row.world, row.section, int(row.variant)).route))


def stuck_near_waypoints(trials, radius: float) -> list[str]:
    """One line per stuck trial that ended within `radius` of the next or last passed waypoint."""
    lines = []
    for row in trials[trials["reason"] == "stuck"].itertuples():
        path, tracker = parse_path(row.path), tracker_for(row)
        for x, y in path:
            tracker.update(x, y)
        k = tracker.waypoint_index
        to_next = float(np.hypot(*(tracker.points[k] - path[-1])))
        to_last = float(np.hypot(*(tracker.points[k - 1] - path[-1]))) if k > 0 else np.inf
        if min(to_next, to_last) < radius:
            trial = f"{row.planner} {row.world} {row.section} world {row.variant} trial {row.trial_index}"
            lines.append(f"{trial}: next waypoint {to_next:.2f} m (index {k}), last passed {to_last:.2f} m")
    return lines


def speed_by_waypoint_distance(trials) -> dict[int, list[float]]:
    """Bin index of SPEED_BINS_M -> speeds (m/s) between consecutive stored path points."""
    speeds: dict[int, list[float]] = {k: [] for k in range(len(SPEED_BINS_M) - 1)}
    for row in trials[trials["outcome"] == "success"].itertuples():
        path, tracker = parse_path(row.path), tracker_for(row)
        for here, speed in zip(path[:-1], path_speeds(row.path, EpisodeConfig.path_period), strict=True):
            tracker.update(*here)
            distance = float(np.hypot(*(tracker.points[tracker.waypoint_index] - here)))
            k = int(np.searchsorted(SPEED_BINS_M, distance, side="right")) - 1
            if k in speeds:
                speeds[k].append(float(speed))
    return speeds


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", choices=["stuck", "speed"])
    parser.add_argument("--db", required=True)
    parser.add_argument("--section", default=None, help="train or eval (default: both)")
    parser.add_argument("--planner", default=None, help="one planner (default: all)")
    parser.add_argument("--world", default=None, help="one world (default: all)")
    parser.add_argument("--variant", type=int, default=None, help="one generated world (default: all)")
    parser.add_argument("--radius", type=float, default=2.5, help="stuck: metres from a waypoint")
    args = parser.parse_args(argv)
    with Store(args.db) as store:
        trials = store.trials(world=args.world, section=args.section,
                              planners=None if args.planner is None else [args.planner])
    if args.variant is not None:
        trials = trials[trials["variant"] == args.variant]
    if args.report == "stuck":
        lines = stuck_near_waypoints(trials, args.radius)
        stuck = int((trials["reason"] == "stuck").sum())
        print(f"{len(lines)} of {stuck} stuck endings within {args.radius} m of a waypoint")
        print("\n".join(lines))
        return
    speeds = speed_by_waypoint_distance(trials)
    print(f"{int((trials['outcome'] == 'success').sum())} successful trials")
    for k, values in speeds.items():
        if values:
            print(f"  {SPEED_BINS_M[k]:>4}-{SPEED_BINS_M[k + 1]:<4} m to the next waypoint: {len(values):5d} "
                  f"samples, mean speed {np.mean(values):.2f} m/s")


if __name__ == "__main__":
    main()
