"""Can a planner that sees everything finish a section's generated worlds? The privileged expert
(A* on the true fine grid, terrain-aware speed: methods/expert/) driven once on each, at the
protocol's rates (default EpisodeConfig, trial seed 0), one line a world.

docs/worlds.md ("Generated variants the privileged expert finishes") quotes these lines:

    .venv/bin/python benchmarks/variant_feasibility.py --world marsh --variants 8
        # the section's variants 0..7, as `rider-bench run --variants 8` drives them
    .venv/bin/python benchmarks/variant_feasibility.py --world marsh --first 1 --variants 30 --stop-after 7
        # variants 1..29, stopping once the expert has finished 7 of them

A world the expert cannot finish is not proven impossible (a better planner might), but a suite
world that a privileged planner fails measures the world more than the planners on it.
"""

from __future__ import annotations

import argparse
import itertools
from collections import deque
from concurrent.futures import ProcessPoolExecutor

from rider_bench.methods.expert.planner import ExpertPlanner
from rider_bench.sim.episode import run_trial
from rider_bench.worlds.variants import load_variant
from rider_bench.worlds.world import World


def drive_expert(world: World) -> dict:
    """One expert trial on the world -> its seed and how the trial ended."""
    result = run_trial(world, ExpertPlanner())
    return {"seed": world.seed, "route_m": world.route_length, "reason": result.reason,
            "distance_m": result.distance, "time_s": result.time, "cause": result.cause}


def line(label: str, r: dict) -> str:
    where = "" if r["cause"] is None else f" at ({r['cause'].get('x', float('nan')):.1f}, " \
        f"{r['cause'].get('y', float('nan')):.1f}), {r['cause'].get('kind', '?')}"
    return (f"{label}: seed {r['seed']}, route {r['route_m']:.0f} m: {r['reason']} after "
            f"{r['distance_m']:.1f} m driven, {r['time_s']:.1f} s{where}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="marsh")
    ap.add_argument("--section", default="eval")
    ap.add_argument("--first", type=int, default=0, help="the first variant driven (0: the section's world)")
    ap.add_argument("--variants", type=int, default=8, help="drive variants first..N-1")
    ap.add_argument("--stop-after", type=int, default=0, help="stop once the expert has finished this many")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)

    variants = iter(range(args.first, args.variants))
    finished = driven = 0
    with ProcessPoolExecutor(args.workers) as pool:
        # `workers` worlds in flight, read back in order, so a stop keeps the first ones driven
        running = deque((k, pool.submit(drive_expert, load_variant(args.world, args.section, k)))
                        for k in itertools.islice(variants, args.workers))
        while running:
            k, future = running.popleft()
            r = future.result()
            driven += 1
            finished += r["reason"] == "goal"
            print(line(f"{args.world}/{args.section} variant {k}", r), flush=True)
            if args.stop_after and finished >= args.stop_after:
                break
            running.extend((j, pool.submit(drive_expert, load_variant(args.world, args.section, j)))
                           for j in itertools.islice(variants, 1))
        for _, future in running:  # stopped early: drop what is still queued
            future.cancel()
    print(f"the expert finished {finished} of {driven} worlds")


if __name__ == "__main__":
    main()
