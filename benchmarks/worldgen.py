"""World generation: time per world and section, and what the route meets.

    .venv/bin/python benchmarks/worldgen.py [--repeats 3] [--json out.json]

For each built-in world and section it prints the generation time (median of `repeats`, wall
and CPU seconds of this process: on a shared machine CPU time is the fairer figure), the
route length and waypoint spacing, obstacle counts, how many thin obstacles (radius < 0.35 m)
stand within 3 m of the straight legs, how much of the straight-line route is not drivable (what a
planner that ignores obstacles, trenches and water would hit), and the length of the shortest
drivable path through the waypoints on the fine grid (a lower bound on DT).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from rider_bench.worlds.generate import generate, load_spec, obstacle_counts
from rider_bench.worlds.routing import world_drivable
from rider_bench.worlds.world import World


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-9), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def thin_near_route(world: World, within: float = 3.0) -> int:
    pts = np.array([[o.x, o.y] for o in world.obstacles if o.shape == "cylinder" and o.size[0] < 0.35])
    if pts.size == 0:
        return 0
    d = np.min(
        [_segment_distance(pts, a, b) for a, b in zip(world.route[:-1], world.route[1:], strict=True)], axis=0
    )
    return int(np.sum(d <= within))


def straight_line_blocked(world: World, free: np.ndarray) -> tuple[float, int]:
    """(fraction of the straight route over non-drivable cells, number of separate blocked stretches)."""
    pts = []
    for a, b in zip(world.route[:-1], world.route[1:], strict=True):
        n = max(int(np.linalg.norm(b - a) / 0.25), 2)
        pts.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    p = np.vstack(pts)
    iy, ix = world.cell_of(p[:, 0], p[:, 1])
    blocked = ~free[iy, ix]
    starts = int(np.sum(blocked[1:] & ~blocked[:-1]) + blocked[0])
    return float(blocked.mean()), starts


def shortest_drivable(world: World, free: np.ndarray, pad_m: float = 25.0) -> float:
    """Sum over legs of the shortest 8-connected drivable path (in a window around each leg)."""
    total = 0.0
    res = world.resolution
    for a, b in zip(world.route[:-1], world.route[1:], strict=True):
        (ra, ca), (rb, cb) = [tuple(int(v) for v in world.cell_of(*p)) for p in (a, b)]
        pad = int(pad_m / res)
        r0, c0 = max(min(ra, rb) - pad, 0), max(min(ca, cb) - pad, 0)
        r1, c1 = min(max(ra, rb) + pad + 1, free.shape[0]), min(max(ca, cb) + pad + 1, free.shape[1])
        sub = free[r0:r1, c0:c1]
        h, w = sub.shape
        idx = np.arange(h * w).reshape(h, w)
        rows, cols, vals = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            ys, ys2 = slice(0, h - dy), slice(dy, h)
            xs, xs2 = slice(max(-dx, 0), w - max(dx, 0)), slice(max(dx, 0), w + min(dx, 0))
            ok = sub[ys, xs] & sub[ys2, xs2]
            rows.append(idx[ys, xs][ok])
            cols.append(idx[ys2, xs2][ok])
            vals.append(np.full(int(ok.sum()), res * np.hypot(dx, dy)))
        g = coo_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w,) * 2
        )
        d = dijkstra(g.tocsr(), directed=False, indices=idx[ra - r0, ca - c0])
        total += float(d[idx[rb - r0, cb - c0]])
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = []
    for name in ("urban", "marsh"):
        spec = load_spec(name)
        for section in ("train", "eval"):
            times, cpu = [], []
            for _ in range(args.repeats):
                t0, c0 = time.perf_counter(), time.process_time()
                world = generate(spec, section)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            free = world_drivable(world, spec.route)
            seg = np.linalg.norm(np.diff(world.route, axis=0), axis=1)
            frac, stretches = straight_line_blocked(world, free)
            row = {
                "world": name,
                "section": section,
                "seed_used": world.seed,
                "seed_declared": spec.sections[section].seed,
                "gen_s_median": round(float(np.median(times)), 3),
                "gen_cpu_s_median": round(float(np.median(cpu)), 3),
                "route_m": round(world.route_length, 1),
                "waypoints": len(world.route),
                "spacing_m": [round(float(seg[:-1].min()), 1), round(float(seg[:-1].max()), 1)],
                "last_leg_m": round(float(seg[-1]), 1),
                "obstacles": obstacle_counts(world),
                "thin_within_3m": thin_near_route(world),
                "straight_blocked_frac": round(frac, 3),
                "straight_blocked_stretches": stretches,
                "shortest_drivable_m": round(shortest_drivable(world, free), 1),
            }
            rows.append(row)
            print(json.dumps(row))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
