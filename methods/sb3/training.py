"""Training the `sb3-ppo` agent: PPO (stable-baselines3) on :class:`rider_bench.gym_env.RiderNavEnv`
over fresh random routes across the whole urban *train* section (the sampler RIDER's collection
uses, so both learners see the same map coverage), with a wall-clock budget and periodic
checkpoints (policy.py's safe format, which planner.py loads).
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from stable_baselines3.common.callbacks import BaseCallback

from rider_bench.errors import UserError
from rider_bench.gym_env import RiderNavEnv
from rider_bench.methods.sb3.planner import DEFAULT_CHECKPOINT
from rider_bench.methods.sb3.policy import PolicySpec, save_checkpoint
from rider_bench.training import Trainer
from rider_bench.worlds.world import World

DEFAULT_LOG = Path("results/training/sb3_ppo_log.csv")
LOG_COLUMNS = ("episode", "episode_reward", "episode_length", "reason", "timesteps", "wall_s")


@dataclass(frozen=True)
class TrainBudget:
    """How long and how PPO trains. `wall_clock_s` bounds the run whatever `total_timesteps` says."""

    total_timesteps: int
    wall_clock_s: float
    n_envs: int = 1  # more than one runs each env in its own process (SubprocVecEnv)
    n_steps: int = 256  # rollout length per env per update
    batch_size: int = 128
    n_epochs: int = 5
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    ent_coef: float = 0.0
    # Which routes episodes drive (RiderNavEnv's route_sampling): "segment", a random stretch of the
    # section's one route; "map", a fresh random route across the whole section.
    route_sampling: str = "segment"
    segment_length: float | None = 80.0  # metres of route per training episode (the route's scale for "map")
    checkpoint_every_s: float = 120.0
    goal_bonus: float = 10.0  # terminal terms added to eq. (2) for training (not in the paper)
    failure_penalty: float = 10.0
    v_range: tuple[float, float] = (-0.25, 1.0)  # mostly forward: a random policy still moves


BUDGETS: dict[str, TrainBudget] = {
    "quick": TrainBudget(total_timesteps=64, wall_clock_s=120.0, n_steps=32, batch_size=32, n_epochs=1,
                         segment_length=30.0, checkpoint_every_s=1e9),
    # Routes like RIDER's full collection (random across the map, scale 50 m), one env in one
    # process, leaving the sandbox's other core free. The wall clock ends the run, not the steps.
    "full": TrainBudget(total_timesteps=300_000, wall_clock_s=60 * 60.0, n_envs=1, route_sampling="map",
                        segment_length=50.0),
}


class TrainingMonitor(BaseCallback):
    """SB3 callback: rich progress, per-episode CSV log, wall-clock stop, periodic checkpoints."""

    def __init__(self, budget: TrainBudget, save: Callable[[TrainingMonitor], None], log_path: Path | None,
                 progress: bool) -> None:
        super().__init__()
        self.budget, self.save, self.log_path, self.show = budget, save, log_path, progress
        self.start = time.monotonic()
        self.last_save = self.start
        self.episodes: list[dict[str, Any]] = []
        self._ep_reward = np.zeros(budget.n_envs)
        self._ep_len = np.zeros(budget.n_envs, dtype=int)
        self._progress: Progress | None = None
        self._bar: Any = None

    def _on_training_start(self) -> None:
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            with self.log_path.open("w", newline="") as f:
                csv.writer(f).writerow(LOG_COLUMNS)
        if self.show:
            self._progress = Progress(TextColumn("[bold]sb3-ppo[/]"), BarColumn(),
                                      TextColumn("{task.completed}/{task.total} steps"),
                                      TimeElapsedColumn(), TextColumn("{task.description}"))
            self._progress.start()
            self._bar = self._progress.add_task("", total=self.budget.total_timesteps)

    def _record_episode(self, env_index: int, info: dict[str, Any]) -> None:
        reason = info.get("reason") or ("timeout" if info.get("TimeLimit.truncated") else "")
        row = {"episode": len(self.episodes), "episode_reward": round(float(self._ep_reward[env_index]), 4),
               "episode_length": int(self._ep_len[env_index]), "reason": reason,
               "timesteps": self.num_timesteps, "wall_s": round(time.monotonic() - self.start, 1)}
        self.episodes.append(row)
        if self.log_path is not None:
            with self.log_path.open("a", newline="") as f:
                csv.writer(f).writerow([row[c] for c in LOG_COLUMNS])
        self._ep_reward[env_index], self._ep_len[env_index] = 0.0, 0

    def _on_step(self) -> bool:
        self._ep_reward += np.asarray(self.locals["rewards"], dtype=float)
        self._ep_len += 1
        for i in np.flatnonzero(self.locals["dones"]):
            self._record_episode(int(i), self.locals["infos"][i])
        if self._progress is not None:
            recent = self.episodes[-20:]
            desc = ""
            if recent:
                mean = np.mean([e["episode_reward"] for e in recent])
                goals = sum(e["reason"] == "goal" for e in recent)
                desc = f"ep {len(self.episodes)}  R(last 20) {mean:+.1f}  goals {goals}/{len(recent)}"
            self._progress.update(self._bar, completed=self.num_timesteps, description=desc)
        return time.monotonic() - self.start < self.budget.wall_clock_s

    def _on_rollout_end(self) -> None:
        if self._progress is not None and not self._progress.console.is_terminal:
            # A log file gets no live bar: print one plain line per update instead.
            recent = self.episodes[-20:]
            mean = np.mean([e["episode_reward"] for e in recent]) if recent else float("nan")
            goals = sum(e["reason"] == "goal" for e in recent)
            print(f"sb3-ppo {self.num_timesteps} steps {time.monotonic() - self.start:.0f} s "
                  f"episodes {len(self.episodes)} R(last 20) {mean:+.2f} goals {goals}/{len(recent)}",
                  flush=True)
        if time.monotonic() - self.last_save >= self.budget.checkpoint_every_s:
            self.save(self)
            self.last_save = time.monotonic()

    def _on_training_end(self) -> None:
        if self._progress is not None:
            self._progress.stop()


def make_training_env(world: str | World, section: str, budget: TrainBudget) -> RiderNavEnv:
    return RiderNavEnv(world=world, section=section, segment_length=budget.segment_length,
                       route_sampling=budget.route_sampling, v_range=budget.v_range,
                       goal_bonus=budget.goal_bonus, failure_penalty=budget.failure_penalty)


def _monitored_env(world: str | World, section: str, budget: TrainBudget) -> Any:
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    return Monitor(make_training_env(world, section, budget))


def train_ppo(world: str | World, section: str, budget: TrainBudget, out: Path, seed: int = 0,
              progress: bool = True, log_path: Path | None = None) -> Path:
    """Train PPO on `world`/`section` and save the policy to `out` (.pt + .json). Returns `out`."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecTransposeImage

    torch.set_num_threads(1)
    spec = PolicySpec(v_range=budget.v_range)
    factories = [partial(_monitored_env, world, section, budget) for _ in range(budget.n_envs)]
    vec = SubprocVecEnv(factories) if budget.n_envs > 1 else DummyVecEnv(factories)
    env = VecTransposeImage(vec)
    model = PPO("MultiInputPolicy", env, n_steps=budget.n_steps, batch_size=budget.batch_size,
                n_epochs=budget.n_epochs, learning_rate=budget.learning_rate, gamma=budget.gamma,
                gae_lambda=budget.gae_lambda, ent_coef=budget.ent_coef, policy_kwargs=spec.policy_kwargs(),
                seed=seed, device="cpu", verbose=0)
    world_name = world if isinstance(world, str) else world.name

    def save(monitor: TrainingMonitor) -> None:
        eps = monitor.episodes
        record = {
            "world": world_name, "section": section, "seed": seed, "budget": asdict(budget),
            "timesteps": int(model.num_timesteps), "wall_s": round(time.monotonic() - monitor.start, 1),
            "episodes": len(eps), "goals": sum(e["reason"] == "goal" for e in eps),
            "reward_weights": list(env.get_attr("reward_weights")[0]),
            "terminal_terms": "goal_bonus and failure_penalty added to eq. (2) (not in the paper)",
        }
        save_checkpoint(model.policy, spec, out, record)

    monitor = TrainingMonitor(budget, save, log_path, progress)
    try:
        model.learn(total_timesteps=budget.total_timesteps, callback=monitor)
    finally:
        save(monitor)
        env.close()
    if progress:
        eps = monitor.episodes
        goals = sum(e["reason"] == "goal" for e in eps)
        print(f"sb3-ppo: {model.num_timesteps} steps, {len(eps)} episodes ({goals} reached the goal) "
              f"in {time.monotonic() - monitor.start:.0f} s -> {out}")
    return out


def train(world: str = "urban", section: str = "train", budget: str = "full", out: Path | None = None,
          seed: int = 0, progress: bool = True) -> Path:
    """`rider-bench train sb3`: PPO on the world's train section. Returns the checkpoint path."""
    if budget not in BUDGETS:
        raise UserError(f"unknown budget {budget!r} (known: {', '.join(BUDGETS)})")
    target = Path(out) if out is not None else DEFAULT_CHECKPOINT
    if target.suffix != ".pt":
        target = target / "sb3_ppo.pt" if target.suffix == "" else target.with_suffix(".pt")
    log = DEFAULT_LOG if budget == "full" else None
    return train_ppo(world, section, BUDGETS[budget], target, seed=seed, progress=progress, log_path=log)


TRAINER = Trainer(budgets=tuple(BUDGETS), run=train)  # `rider-bench train sb3` (rider_bench.trainers)
