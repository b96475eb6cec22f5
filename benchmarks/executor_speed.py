"""Wall time of the same run on each executor and worker count, and whether the results agree.

Run: .venv/bin/python benchmarks/executor_speed.py [--world marsh] [--planners pursuit] [--trials 5]
         [--route-length 30] [--workers 1,2] [--ray] [--json OUT]

Every setting runs the same trials (same keys and seeds) into its own fresh store; the script
prints wall time, speed-up over the first setting, and whether (reason, DT, TT) of every trial
equal those of the first setting.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from rider_bench.runner import run_trials  # noqa: E402
from rider_bench.worlds.generate import load_world  # noqa: E402


def outcomes(summary) -> dict:
    return {(k.planner, k.trial_index): (r.reason, round(r.distance, 6), round(r.time, 6))
            for k, r in summary.results}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="marsh")
    parser.add_argument("--planners", default="pursuit")
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--route-length", type=float, default=30.0)
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--ray", action="store_true", help="also run on a local Ray instance (2 CPUs)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    planners = [p for p in args.planners.split(",") if p]
    load_world(args.world, "eval")  # generate once, outside the timings
    settings = [("local", int(w)) for w in args.workers.split(",")] + ([("ray", 2)] if args.ray else [])
    rows = []
    baseline = None
    with tempfile.TemporaryDirectory() as folder:
        for executor, workers in settings:
            db = Path(folder) / f"{executor}-{workers}.sqlite"
            t0 = time.perf_counter()
            summary = run_trials(args.world, planners, trials=args.trials, workers=workers, db=db,
                                 route_length=args.route_length, executor=executor, progress=False)
            wall = time.perf_counter() - t0
            got = outcomes(summary)
            baseline = baseline or (got, wall)
            rows.append({
                "executor": executor, "workers": workers, "trials": summary.ran, "wall_s": round(wall, 2),
                "speedup": round(baseline[1] / wall, 2), "agrees_with_first": got == baseline[0],
                "reasons": sorted(r.reason for _, r in summary.results),
                "sum_trial_wall_s": round(sum(r.wall_time for _, r in summary.results), 2),
                "per_trial": [[k.planner, k.trial_index, k.checkpoint_sha, r.reason, r.distance, r.time]
                              for k, r in sorted(summary.results, key=lambda kr: (kr[0].planner,
                                                                                   kr[0].trial_index))],
            })
    title = f"{args.world} eval, first {args.route_length:g} m, {', '.join(planners)} x {args.trials}"
    table = Table(title=title)
    shown = [c for c in rows[0] if c not in ("reasons", "per_trial")]
    for column in shown:
        table.add_column(column)
    for row in rows:
        table.add_row(*[str(row[c]) for c in shown])
    Console().print(table)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
