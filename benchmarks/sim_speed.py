"""Simulator speed: real-time factor of a full-sensor trial vs physics-only stepping, and the
cost of each sensor per frame.

    python benchmarks/sim_speed.py --world marsh --seconds 30
    python benchmarks/sim_speed.py --world urban --json
    python benchmarks/sim_speed.py --world flat --numpy      # the numpy fallback instead of numba

Times are process CPU seconds (time.process_time), which a shared machine disturbs far less
than wall time; wall-clock figures are printed beside them. The robot follows the route with
a simple pure-pursuit controller; when a trial ends (collision, stuck, ...) a new one starts
and the clock keeps counting, so every run covers the requested simulated seconds.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
from rich.console import Console
from rich.table import Table

from rider_bench.planner import Action
from rider_bench.sim import kernels
from rider_bench.sim.episode import Episode, Privileged
from rider_bench.sim.sensors import TrueState
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.world import World


def load(name: str) -> World:
    if name == "flat":
        from rider_bench.worlds.testing import flat_world

        return flat_world(200.0)
    from rider_bench.worlds.generate import load_world

    return load_world(name, "eval")


def follow(priv: Privileged) -> Action:
    """Pure pursuit on ground truth: keeps the robot moving along the route."""
    omega = float(np.clip(1.5 * priv.heading_error, -1.5, 1.5))
    return Action(2.0 if abs(priv.heading_error) < 0.8 else 0.5, omega)


def drive(world: World, seconds: float, render: bool, cfg: EpisodeConfig) -> dict:
    """CPU and wall seconds spent simulating `seconds` of driving (reset and build excluded)."""
    ep = Episode(world, cfg, seed=0, render=render)
    sim = cpu = wall = 0.0
    trials = frames = 0
    reasons: list[str] = []
    states: list[TrueState] = []
    while sim < seconds:
        ep.reset(seed=trials)
        trials += 1
        priv = ep.privileged()
        c0, w0 = time.process_time(), time.perf_counter()
        while not ep.done and ep.time < seconds - sim:
            out = ep.step(follow(priv))
            priv = out.privileged
            frames += out.obs is not None
            if render and out.obs is not None and len(states) < 60 and frames % 3 == 0:
                states.append(ep.true_state())
        cpu += time.process_time() - c0
        wall += time.perf_counter() - w0
        sim += ep.time
        reasons.append(ep.reason or "running")
    ep_sensors = ep.sensors if render else None
    ep.close()
    return {"sim_s": sim, "cpu_s": cpu, "wall_s": wall, "trials": trials, "frames": frames,
            "ends": reasons, "states": states, "sensors": ep_sensors}


def sensor_costs(run: dict, time_now: float = 1.0) -> dict[str, float]:
    """Mean CPU ms per frame of each sensor, re-run on states recorded during the trial."""
    s, states = run["sensors"], run["states"]
    if s is None or not states:
        return {}
    acc = np.zeros(3)
    parts = {
        "camera (RGB-D)": lambda st: s.rgbd(st),
        "lidar + map fusion": lambda st: s.lidar_scan(st, time_now),
        "elevation grid readout": lambda st: s.elevation(st, time_now, 0.4),
        "IMU / odometry": lambda st: s.robot_state(st, acc),
    }
    out = {}
    for name, f in parts.items():
        c0 = time.process_time()
        for st in states:
            f(st)
        out[name] = (time.process_time() - c0) / len(states) * 1e3
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--world", default="marsh", help="urban, marsh, flat, or a TOML spec path")
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per measurement")
    ap.add_argument("--obs-hz", type=float, default=15.0)
    ap.add_argument("--control-hz", type=float, default=15.0)
    ap.add_argument("--numpy", action="store_true", help="disable the numba kernels (numpy fallback)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args()
    if args.numpy:
        kernels.AVAILABLE = False  # every compiled path falls back to numpy / plain Python
    world = load(args.world)
    cfg = EpisodeConfig(obs_hz=args.obs_hz, control_hz=args.control_hz)
    # Warm-up: numba compiles (or loads its cache) and the OS pages everything in.
    drive(world, 2.0, True, cfg)
    physics = drive(world, args.seconds, False, cfg)
    full = drive(world, args.seconds, True, cfg)
    costs = sensor_costs(full)
    rtf_phys = physics["sim_s"] / physics["cpu_s"]
    rtf_full = full["sim_s"] / full["cpu_s"]
    result = {
        "world": args.world, "numba": not args.numpy, "obs_hz": args.obs_hz, "control_hz": args.control_hz,
        "sim_seconds": full["sim_s"],
        "physics_only": {"rtf_cpu": rtf_phys, "rtf_wall": physics["sim_s"] / physics["wall_s"],
                         "cpu_ms_per_sim_s": 1e3 * physics["cpu_s"] / physics["sim_s"]},
        "full_sensors": {"rtf_cpu": rtf_full, "rtf_wall": full["sim_s"] / full["wall_s"],
                         "cpu_ms_per_sim_s": 1e3 * full["cpu_s"] / full["sim_s"], "frames": full["frames"]},
        "sensor_overhead_pct": 100.0 * (rtf_phys / rtf_full - 1.0),
        "sensor_ms_per_frame": costs,
        "trial_ends": full["ends"],
        "targets": {"full_rtf_min": 15.0, "sensor_overhead_max_pct": 50.0},
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    con = Console()
    t = Table(title=f"sim speed: {args.world} (eval), {full['sim_s']:.0f} simulated s, "
                    f"{'numba' if not args.numpy else 'numpy'} ray casts, process CPU time")
    t.add_column("measure")
    t.add_column("value", justify="right")
    t.add_column("target", justify="right")
    t.add_row("physics-only real-time factor", f"{rtf_phys:.1f}x", "")
    t.add_row("full-sensor real-time factor", f"{rtf_full:.1f}x", ">= 15x")
    t.add_row("sensor overhead over physics-only", f"{result['sensor_overhead_pct']:.0f}%", "<= 50%")
    t.add_row("full-sensor RTF, wall clock", f"{result['full_sensors']['rtf_wall']:.1f}x", "")
    for name, ms in costs.items():
        t.add_row(f"  {name}, ms/frame", f"{ms:.2f}", "")
    t.add_row("frames", str(full["frames"]), "")
    t.add_row("trial ends", ", ".join(full["ends"]), "")
    con.print(t)
    if not math.isfinite(rtf_full):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
