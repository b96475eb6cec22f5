"""How each stored trial ended: outcome, metres driven and what ended it, by checkpoint.

docs/rider.md quotes these for validation stores (a candidate stage's, or a `rider-bench run
--section train` store): where the trials that did not reach the goal failed, and the failures
counted by the obstacle kind or terrain of `failure_cause`. Checkpoints are listed in the order
their first trial was stored (a stage's candidates in their order).

Run: .venv/bin/python benchmarks/trial_endings.py --db results/scratch/s27/val_draw_shipped.sqlite
         [--section train] [--planner rider] [--failures-only]
"""

from __future__ import annotations

import argparse
from collections import Counter

from rider_bench.store import Store, parse_cause


def ending(row) -> str:
    """`reason at D m` and, for a failure, what ended it (kind and position)."""
    text = f"{row.reason} at {row.distance:.1f} m"
    cause = parse_cause(row.failure_cause)
    return text if cause is None else f"{text}: {cause['kind']} at ({cause['x']:.1f}, {cause['y']:.1f})"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", required=True)
    parser.add_argument("--section", default="train")
    parser.add_argument("--planner", default="rider")
    parser.add_argument("--failures-only", action="store_true")
    args = parser.parse_args(argv)

    with Store(args.db) as store:
        trials = store.trials(section=args.section)
    trials = trials[trials["planner"] == args.planner].sort_values("stored_at", kind="stable")
    for sha, rows in trials.groupby("checkpoint_sha", sort=False):
        rows = rows.sort_values(["variant", "trial_index"])
        kinds = Counter(parse_cause(c)["kind"] for c in rows["failure_cause"] if parse_cause(c))
        reasons = {reason: int(n) for reason, n in rows["reason"].value_counts().items()}
        print(f"checkpoint {sha}: {reasons.get('goal', 0)} of {len(rows)} goals; {reasons}; "
              f"failures by kind {dict(kinds)}")
        for row in rows.itertuples():
            if row.reason != "goal" or not args.failures_only:
                print(f"  world {row.variant} trial {row.trial_index}: {ending(row)}")


if __name__ == "__main__":
    main()
