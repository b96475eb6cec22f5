"""act() rate of MPPI-S and MPPI-G at K=1024, T=30 on one thread, beside pytorch-mppi's own toy loop.

Run: .venv/bin/python benchmarks/mppi_rate.py [--calls 200]

The machine is shared, so each measurement interleaves the toy loop and the planners in
rounds and reports the median of per-round CPU time (process time excludes waiting for a
core), plus the ratio to the toy loop, which is what the cost and the model add.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # numpy's BLAS pool too: the claim is one thread

import argparse
import statistics
import time

import numpy as np
import torch
from pytorch_mppi import MPPI

from rider_bench.methods.mppi import MPPIG, MPPIS, SamplerSettings
from rider_bench.planner import ELEVATION_SHAPE, Observation, RobotState, Task


def toy_controller(settings: SamplerSettings) -> tuple[MPPI, torch.Tensor]:
    """pytorch-mppi with a trivial model and cost: the library's own loop overhead at the same K, T."""

    def dynamics(state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return state + 0.1 * action

    def cost(state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return (state * state).sum(dim=1)

    mppi = MPPI(dynamics, cost, 2, torch.eye(2), num_samples=settings.num_samples, horizon=settings.horizon)
    return mppi, torch.ones(2)


def wall_observation() -> Observation:
    """A frame with a 1.5 m wall 5 m ahead across the route and a far waypoint."""
    rows, cols = ELEVATION_SHAPE
    elevation = np.zeros(ELEVATION_SHAPE, dtype=np.float32)
    elevation[26, 10:22] = 1.5
    known = np.ones(ELEVATION_SHAPE, dtype=bool)
    state = RobotState(np.zeros(3), np.zeros(3), np.array([1.5, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    return Observation(time=0.0, rgb=np.zeros((1,)), depth=np.zeros((1,)), lidar=np.zeros((1,)),
                       elevation=elevation, elevation_known=known, state=state,
                       waypoint=np.array([25.0, 0.0]), goal=np.array([25.0, 0.0]))


def time_calls(fn, calls: int) -> tuple[float, float]:
    """(CPU ms, wall ms) per call."""
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(calls):
        fn()
    return ((time.process_time() - cpu) * 1e3 / calls, (time.perf_counter() - wall) * 1e3 / calls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    settings = SamplerSettings()
    toy, toy_state = toy_controller(settings)
    obs = wall_observation()
    task = Task(world="bench", section="eval", waypoints=np.array([[0.0, 0.0], [25.0, 0.0]]),
                start_pose=np.zeros(3))
    planners = {}
    for cls in (MPPIS, MPPIG):
        planner = cls()
        planner.reset(task, seed=0)
        planner.act(obs)
        planners[cls.name] = planner
    cases = {"pytorch-mppi toy loop": lambda: toy.command(toy_state)}
    for name, planner in planners.items():
        cases[f"{name} act(obs)"] = lambda p=planner: p.act(obs)
        cases[f"{name} act(None)"] = lambda p=planner: p.act(None)
    per_round: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
    for _ in range(args.rounds):
        for name, fn in cases.items():
            fn()  # warm
            per_round[name].append(time_calls(fn, args.calls // args.rounds))
    toy_cpu = statistics.median(c for c, _ in per_round["pytorch-mppi toy loop"])
    print(f"K={settings.num_samples} T={settings.horizon}, one thread, median of {args.rounds} rounds")
    print(f"{'case':28s} {'cpu ms':>8s} {'wall ms':>8s} {'Hz (cpu)':>9s} {'x toy':>6s}")
    for name, rows in per_round.items():
        cpu = statistics.median(c for c, _ in rows)
        wall = statistics.median(w for _, w in rows)
        print(f"{name:28s} {cpu:8.2f} {wall:8.2f} {1e3 / cpu:9.0f} {cpu / toy_cpu:6.2f}")


if __name__ == "__main__":
    main()
