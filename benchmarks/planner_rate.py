"""act() rate of planners with and without a sensor frame, one thread, on real observations.

Run: .venv/bin/python benchmarks/planner_rate.py [--planners pursuit,mppi-s,...] [--frames 40] [--json OUT]

Frames come from an Episode on the first 40 m of the urban eval route (pure pursuit drives).
Each planner gets every frame once, then `--none-per-frame` act(None) calls (2 = 45 Hz control
at 15 Hz frames). The machine may be shared, so the rate is also given from process CPU time.
RIDER's target (issue 5): >= 200 Hz with a frame, >= 1000 Hz without.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from rich.console import Console  # noqa: E402

from rider_bench.latency import latency_table, measure_latency  # noqa: E402
from rider_bench.registry import DEFAULT_PLANNERS  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planners", default=",".join(("pursuit",) + DEFAULT_PLANNERS))
    parser.add_argument("--world", default="urban")
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--none-per-frame", type=int, default=2)
    parser.add_argument("--json", type=Path, default=None, help="also write the results as JSON here")
    args = parser.parse_args()
    names = [n for n in args.planners.split(",") if n]
    results = measure_latency(names, world=args.world, n_frames=args.frames,
                              none_per_frame=args.none_per_frame)
    Console().print(latency_table(results))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([r.to_dict() for r in results], indent=2))


if __name__ == "__main__":
    main()
