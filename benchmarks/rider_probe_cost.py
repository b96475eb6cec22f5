"""What RIDER's probe labels cost in collection (`RiderConfig.ttc_probes`, `data.probe_labels`).

docs/rider.md ("Arc danger") quotes the figures. Records one noisy-expert episode on the urban
train map without probes (the cost of a frame as collected), then times `probe_labels` alone at
poses along the train route, densified every 0.5 m and facing along it (a whole episode's wall
time varies between runs by more than the probes add, so they are timed on their own).

Run: .venv/bin/python benchmarks/rider_probe_cost.py [--probes 4] [--seconds 25]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.data import Collector, NoisyExpertPolicy, probe_labels
from rider_bench.rewards import FINAL_WEIGHTS
from rider_bench.worlds.generate import load_world


def route_poses(route: np.ndarray, spacing: float = 0.5) -> np.ndarray:
    """(N, 3) poses every `spacing` metres along a polyline, each facing along its segment."""
    poses = []
    for a, b in zip(route[:-1], route[1:], strict=True):
        length = float(np.linalg.norm(b - a))
        yaw = float(np.arctan2(*(b - a)[::-1]))
        for s in np.arange(0.0, length, spacing):
            poses.append((*(a + (b - a) * s / length), yaw))
    return np.asarray(poses)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--probes", type=int, default=RiderConfig().ttc_probes)
    parser.add_argument("--seconds", type=float, default=25.0)
    args = parser.parse_args()
    world = load_world("urban", section="train")
    cfg = RiderConfig(ttc_probes=0)
    rng = np.random.default_rng(0)
    collector = Collector(world, cfg, 60.0, rng)
    start = time.perf_counter()
    policy = NoisyExpertPolicy(collector.world, rng)
    rec = collector.collect(policy, int(args.seconds * cfg.model_hz), FINAL_WEIGHTS)
    per_frame = (time.perf_counter() - start) / max(rec.length, 1)
    obstacles = collector.episode.obstacles  # the true obstacles the probes' arcs meet
    probe_cfg = RiderConfig(ttc_probes=args.probes)
    poses = route_poses(np.asarray(world.route))
    start = time.perf_counter()
    for pose in poses:
        probe_labels(obstacles, pose, probe_cfg, rng)
    per_probe_frame = (time.perf_counter() - start) / len(poses)
    collector.close()
    print(f"a collected frame without probes: {1000 * per_frame:.1f} ms ({rec.length} frames, {rec.reason})")
    print(f"{args.probes} probe labels: {1000 * per_probe_frame:.2f} ms a frame over {len(poses)} poses, "
          f"{100 * per_probe_frame / (per_frame + per_probe_frame):.0f} % of a frame with them")


if __name__ == "__main__":
    main()
