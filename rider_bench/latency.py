"""How fast each planner's act() is, with and without a sensor frame, on one thread.

Frames are real observations recorded once from an Episode on the first metres of a route
(pure pursuit drives). Each planner then gets the same frames in order; after each frame it
is called `none_per_frame` times with ``None``, as at 45 Hz control with 15 Hz frames.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from rider_bench.planner import Observation, Task
from rider_bench.registry import PlannerLoadError, load_planner
from rider_bench.trial import EpisodeConfig


@dataclass
class LatencyResult:
    planner: str
    frames: int  # act(obs) calls timed (after warm-up)
    nones: int  # act(None) calls timed
    ms_frame_p50: float
    ms_frame_p95: float
    ms_none_p50: float
    ms_none_p95: float
    hz_frame: float  # 1000 / mean wall ms of act(obs)
    hz_none: float  # 1000 / mean wall ms of act(None)
    cpu_ms_frame_p50: float = float("nan")  # process CPU time: robust on a shared machine
    cpu_ms_none_p50: float = float("nan")
    hz_frame_cpu: float = float("nan")  # 1000 / mean CPU ms of act(obs)
    hz_none_cpu: float = float("nan")
    error: str | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def record_frames(world: str = "urban", section: str = "eval", n_frames: int = 40, seed: int = 0,
                  route_length: float = 40.0) -> tuple[Task, list[Observation]]:
    """Drive pure pursuit along the route start and keep up to `n_frames` observations."""
    from rider_bench.methods.pursuit import PurePursuitPlanner
    from rider_bench.sim.episode import Episode
    from rider_bench.worlds.generate import load_world

    the_world = load_world(world, section, route_length=route_length)
    episode = Episode(the_world, EpisodeConfig(obs_hz=15.0, control_hz=15.0), seed=seed)
    try:
        task, obs = episode.reset()
        driver = PurePursuitPlanner()
        driver.reset(task, seed)
        frames = [obs]
        while len(frames) < n_frames:
            outcome = episode.step(driver.act(obs))
            if outcome.obs is not None:
                obs = outcome.obs
                frames.append(obs)
            if outcome.done:
                break
    finally:
        episode.close()
    return task, frames


def measure_planner(name: str, task: Task, frames: list[Observation], none_per_frame: int = 2,
                    warmup: int = 3, seed: int = 0, checkpoint: str | None = None) -> LatencyResult:
    """Time one planner on the recorded frames. A planner that fails is reported, not raised."""
    import torch

    torch.set_num_threads(1)
    frame_ms: list[float] = []
    none_ms: list[float] = []
    frame_cpu: list[float] = []
    none_cpu: list[float] = []
    error = None
    try:
        planner = load_planner(name, checkpoint)
        # Between frames the planner acts on its own, as at control = (none_per_frame + 1) x obs rate.
        planner.reset(replace(task, control_hz=task.obs_hz * (none_per_frame + 1)), seed)
        for i, frame in enumerate(frames):
            for obs in [frame] + [None] * none_per_frame:
                t, c = time.perf_counter(), time.process_time()
                planner.act(obs)
                wall, cpu = (time.perf_counter() - t) * 1000.0, (time.process_time() - c) * 1000.0
                if i >= warmup:
                    (frame_ms if obs is not None else none_ms).append(wall)
                    (frame_cpu if obs is not None else none_cpu).append(cpu)
    except PlannerLoadError as exc:
        error = str(exc)
    except Exception as exc:  # a planner must not crash the measurement of the others
        error = f"{type(exc).__name__}: {exc}"

    def pct(values: list[float], q: float) -> float:
        return float(np.percentile(values, q)) if values else float("nan")

    def hz(values: list[float]) -> float:
        if not values:
            return float("nan")
        mean = float(np.mean(values))
        return 1000.0 / mean if mean > 0 else float("inf")  # faster than the clock resolves

    return LatencyResult(name, len(frame_ms), len(none_ms), pct(frame_ms, 50), pct(frame_ms, 95),
                         pct(none_ms, 50), pct(none_ms, 95), hz(frame_ms), hz(none_ms),
                         pct(frame_cpu, 50), pct(none_cpu, 50), hz(frame_cpu), hz(none_cpu), error)


def measure_latency(planners: list[str], world: str = "urban", section: str = "eval", n_frames: int = 40,
                    none_per_frame: int = 2, seed: int = 0,
                    checkpoint: str | None = None) -> list[LatencyResult]:
    task, frames = record_frames(world, section, n_frames=n_frames, seed=seed)
    return [measure_planner(name, task, frames, none_per_frame=none_per_frame, seed=seed,
                            checkpoint=checkpoint) for name in planners]


def latency_table(results: list[LatencyResult]):
    from rich.table import Table

    table = Table(title="act() latency, one thread: ms per call (wall p50 / p95, CPU p50); Hz from mean CPU")
    for column in ("planner", "n", "obs wall", "obs p95", "obs cpu", "obs Hz", "none wall", "none cpu",
                   "none Hz", "note"):
        table.add_column(column, justify="left" if column in ("planner", "note") else "right",
                         overflow="fold")  # a long module:Class name folds, never cut

    def rate(hz: float) -> str:
        return f"{hz:.0f}" if hz < 1e4 else ">10k"

    for r in results:
        table.add_row(r.planner, str(r.frames), f"{r.ms_frame_p50:.2f}", f"{r.ms_frame_p95:.1f}",
                      f"{r.cpu_ms_frame_p50:.2f}", rate(r.hz_frame_cpu), f"{r.ms_none_p50:.2f}",
                      f"{r.cpu_ms_none_p50:.2f}", rate(r.hz_none_cpu), r.error or "")
    return table
