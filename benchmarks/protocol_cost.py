"""Trial wall time of the trials a protocol table reads, by planner, from the store.

The README's "Cost, from the store" paragraph quotes it: the sum of `wall_time` over the trials
that `rider-bench table` (or `--variants K`, the extended table) selects (`metrics.select_protocol`:
one pair of rates, the first K variants, each planner's latest checkpoint and config), and the
same sum divided by the workers, a lower bound on the run's wall time.

Run: .venv/bin/python benchmarks/protocol_cost.py [--db results/rider_bench.sqlite] [--variants 4]
         [--worlds urban,marsh]
"""

from __future__ import annotations

import argparse

import pandas as pd

from rider_bench.metrics import select_protocol
from rider_bench.store import Store


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", default="results/rider_bench.sqlite")
    parser.add_argument("--variants", type=int, default=4)
    parser.add_argument("--worlds", default="urban,marsh")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)

    with Store(args.db) as store:
        trials = store.trials(section="eval")
    chosen = pd.concat([select_protocol(trials, world, variants=args.variants).trials
                        for world in args.worlds.split(",")])
    seconds = chosen.groupby("planner")["wall_time"].sum().sort_values(ascending=False)
    total = float(seconds.sum())
    for planner, value in seconds.items():
        print(f"{planner:15s} {value:8.0f} s  {100 * value / total:5.1f} %")
    print(f"{len(chosen)} trials, {total:.0f} s of trial wall time ({total / 60:.0f} min with one worker, "
          f"at least {total / 60 / args.workers:.0f} min with {args.workers})")


if __name__ == "__main__":
    main()
