"""Ground speeds of the trials a protocol table reads, by planner, from their stored paths.

Why: RIDER's traversal time is about 2.4x MPPI-G's on the urban route; this says whether it
stops often or cruises slowly. A trial's path is stored every `EpisodeConfig.path_period` (0.5 s of
simulated time), so the speed over each period is the distance between two points over it. Reads
the trials `rider-bench table` selects (`metrics.select_protocol`, one pair of rates, each
planner's latest checkpoint and config); all of a trial's periods count, failed trials included.

Run: .venv/bin/python benchmarks/speed_profile.py [--db results/rider_bench.sqlite] [--world urban]
         [--section eval] [--variants 1] [--planners rider,rider-mean,mppi-g,mppi-s]
"""

from __future__ import annotations

import argparse

import numpy as np

from rider_bench.metrics import select_protocol
from rider_bench.store import Store, parse_path
from rider_bench.trial import EpisodeConfig


def speeds(path: str, period: float) -> np.ndarray:
    """Mean ground speed over each stored period of one stored path cell, m/s."""
    return np.linalg.norm(np.diff(parse_path(path), axis=0), axis=1) / period


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", default="results/rider_bench.sqlite")
    parser.add_argument("--world", default="urban")
    parser.add_argument("--section", default="eval", help="train: e.g. a stage's validation trials")
    parser.add_argument("--variants", type=int, default=1)
    parser.add_argument("--planners", default="rider,rider-mean,mppi-g,mppi-s")
    args = parser.parse_args(argv)

    period = EpisodeConfig.path_period
    with Store(args.db) as store:
        trials = select_protocol(store.trials(section=args.section), args.world, args.section,
                                 variants=args.variants).trials
    print(f"{args.world} {args.section}, {args.variants} variant(s): speed over each {period:g} s simulated")
    header = ("planner", "trials", "median", "mean", "p90", "< 0.5", "> 2")
    print(f"{header[0]:14s} " + " ".join(f"{h:>6s}" for h in header[1:]) + "  m/s")
    for planner in args.planners.split(","):
        rows = trials[trials["planner"] == planner]
        if rows.empty:
            print(f"{planner:14s} no trials in the store")
            continue
        v = np.concatenate([speeds(p, period) for p in rows["path"]])
        print(f"{planner:14s} {len(rows):6d} {np.median(v):6.2f} {v.mean():6.2f} {np.percentile(v, 90):6.2f} "
              f"{100 * (v < 0.5).mean():5.0f}% {100 * (v > 2.0).mean():5.0f}%")


if __name__ == "__main__":
    main()
