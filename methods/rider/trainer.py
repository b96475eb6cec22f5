"""`train(...)`: RIDER's two-step optimisation in alternating rounds of collection and fitting.

Each round: (0) drive a few short episodes on random stretches of the train route (the first
rounds with a noisy waypoint-steering controller, later ones with the current actor plus
noise); (1) fit T_u, D_v and the heads on windows of L steps (eq. (1) + head losses);
(2) with those frozen, fit the actor and critic on emulated rehearsals (eq. (3)) with the
paper's three-stage curriculum on eq. (2). A CSV row per collected episode feeds Fig. 3;
the checkpoint is rewritten after every round, so a stopped run still leaves weights.
"""

from __future__ import annotations

import copy
import csv
import time
from pathlib import Path

import numpy as np
import torch
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from rider_bench.errors import UserError
from rider_bench.planner import Action, Observation, Task
from rider_bench.rewards import FINAL_WEIGHTS, curriculum_weights
from rider_bench.worlds.world import World

from .behavior import scale_action
from .checkpoint import RiderNetworks, load_checkpoint, save_checkpoint
from .config import Budget, RiderConfig, get_budget
from .data import Collector, NoisyExpertPolicy, NoisyWaypointPolicy, ReplayBuffer
from .features import encoder_inputs, frame_arrays, goal_features
from .losses import kl_warmup_scale, world_model_losses
from .planner import DEFAULT_CHECKPOINT
from .rehearsal import ReturnScale, actor_critic_losses, dynamics_actor_critic_losses, imagine

DEFAULT_LOG = Path("results/training/rider_log.csv")
LOG_COLUMNS = ("episode", "episode_reward", "critic_value", "critic_loss", "kl_loss", "actor_loss",
               "round", "policy", "reason", "frames", "route_progress", "episode_reward_final_weights",
               "lambda_1", "lambda_2", "lambda_3", "imagined_return", "kl_open", "kl_raw", "head_motion",
               "head_clearance", "head_obstacle", "head_continuation", "action_entropy", "replay_frames",
               "wall_minutes")


class ActorPolicy:
    """Collection with the current networks: z from T_u, the actor's sampled action."""

    name = "actor"

    def __init__(self, nets: RiderNetworks, generator: torch.Generator) -> None:
        self.nets = nets
        self.generator = generator

    def reset(self, task: Task) -> None:
        del task

    @torch.no_grad()
    def act(self, obs: Observation) -> Action:
        cfg = self.nets.cfg
        f = frame_arrays(obs)
        image, grid, state = encoder_inputs(f.rgb[None], f.depth[None], f.elevation[None], f.known[None],
                                            f.state[None], cfg.depth_range, cfg.elevation_scale)
        z = self.nets.model.encode(image, grid, state).sample(self.generator)
        goal = goal_features(torch.as_tensor(f.waypoint)[None], cfg.goal_feature_range)
        pre = self.nets.actor.sample(z, goal, self.generator)
        action = scale_action(torch.tanh(pre)[0], cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)
        v, omega = action.tolist()
        return Action(float(v), float(omega))


class Learner:
    """The networks, their optimisers and the two fitting steps of one training run."""

    def __init__(self, nets: RiderNetworks, generator: torch.Generator) -> None:
        cfg = nets.cfg
        self.nets = nets
        self.generator = generator
        self.target_critic = copy.deepcopy(nets.critic).requires_grad_(False)  # moved by EMA only
        self.opt_model = torch.optim.Adam(nets.model.parameters(), lr=cfg.model_lr)
        self.opt_actor = torch.optim.Adam(nets.actor.parameters(), lr=cfg.actor_lr)
        self.opt_critic = torch.optim.Adam(nets.critic.parameters(), lr=cfg.critic_lr)
        self.scale = ReturnScale()
        self.model_updates = 0

    def fit_world_model(self, buffer: ReplayBuffer, plan: Budget, rng: np.random.Generator) -> list[dict]:
        """Step 1: T_u, D_v and the heads on windows of L steps."""
        model, cfg = self.nets.model, self.nets.cfg
        model.train()
        rows = []
        for _ in range(plan.model_updates):
            batch = buffer.sample(plan.batch_windows, cfg.window, rng)
            losses = world_model_losses(model, batch, cfg, self.generator,
                                        kl_scale=kl_warmup_scale(self.model_updates, cfg))
            self.opt_model.zero_grad()
            losses["total"].backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
            self.opt_model.step()
            self.model_updates += 1
            rows.append({k: float(v.detach()) for k, v in losses.items()})
        model.eval()
        return rows

    def fit_behavior(self, buffer: ReplayBuffer, plan: Budget, weights: tuple[float, float, float],
                     rng: np.random.Generator) -> list[dict]:
        """Step 2, world model frozen: actor and critic on imagined rollouts from encoded frames."""
        nets = self.nets
        nets.model.requires_grad_(False)  # frozen: a differentiable rollout's gradient stops at z
        try:
            return self._behavior_updates(buffer, plan, weights, rng)
        finally:
            nets.model.requires_grad_(True)

    def _behavior_updates(self, buffer: ReplayBuffer, plan: Budget, weights: tuple[float, float, float],
                          rng: np.random.Generator) -> list[dict]:
        nets, cfg = self.nets, self.nets.cfg
        rows = []
        windows = max(1, plan.imagination_starts // cfg.window)
        for _ in range(plan.behavior_updates):
            batch = buffer.sample(windows, cfg.window, rng)
            with torch.no_grad():
                image, grid, state = encoder_inputs(batch.rgb, batch.depth, batch.elevation, batch.known,
                                                    batch.state, cfg.depth_range, cfg.elevation_scale)
                z0 = nets.model.encode(image, grid, state).sample(self.generator)
            differentiable = cfg.actor_gradient == "dynamics"
            rollout = imagine(nets.model, nets.actor, z0, batch.waypoint.reshape(-1, 2), weights, cfg,
                              self.generator, differentiable=differentiable)
            if differentiable:
                losses = dynamics_actor_critic_losses(rollout, nets.critic, self.target_critic, self.scale,
                                                      cfg)
            else:
                losses = actor_critic_losses(rollout, nets.actor, nets.critic, self.target_critic, self.scale,
                                             cfg)
            self.opt_actor.zero_grad()
            losses["actor"].backward()
            torch.nn.utils.clip_grad_norm_(nets.actor.parameters(), cfg.grad_clip)
            self.opt_actor.step()
            self.opt_critic.zero_grad()
            losses["critic"].backward()
            torch.nn.utils.clip_grad_norm_(nets.critic.parameters(), cfg.grad_clip)
            self.opt_critic.step()
            with torch.no_grad():
                for tp, p in zip(self.target_critic.parameters(), nets.critic.parameters(), strict=True):
                    tp.lerp_(p, cfg.critic_ema)
            rows.append({k: float(v.detach()) for k, v in losses.items()})
        return rows


def _default_paths(budget: Budget, out: Path | None) -> tuple[Path, Path]:
    if out is None:
        out = DEFAULT_CHECKPOINT if budget.name == "full" else Path(f"results/scratch/rider-{budget.name}.pt")
    out = Path(out)
    shipped = out.resolve() == DEFAULT_CHECKPOINT.resolve()
    log = DEFAULT_LOG if shipped else out.with_name(out.stem + "_log.csv")
    return out, log


def _load_world(world: str | World, section: str) -> World:
    from rider_bench.worlds.generate import load_world
    from rider_bench.worlds.spec import WorldSpecError

    if isinstance(world, World):  # a ready world (tests use small hand-built ones)
        return world
    try:
        return load_world(world, section=section)
    except (WorldSpecError, FileNotFoundError, KeyError) as exc:
        raise UserError(str(exc).splitlines()[0] if str(exc) else f"cannot load world '{world}'") from None


def _mean(rows: list[dict[str, float]], key: str) -> float:
    vals = [r[key] for r in rows if key in r]
    return float(np.mean(vals)) if vals else float("nan")


def train(world: str | World = "urban", section: str = "train", budget: str = "full", out: Path | None = None,
          seed: int = 0, progress: bool = True, resume: Path | None = None) -> Path:
    """Train RIDER; returns the checkpoint path. `budget`: "quick" (tests) or "full" (shipped).

    `resume`: continue from a checkpoint of an interrupted run (networks, minutes and episodes
    already spent, log appended; the replay buffer starts empty)."""
    torch.set_num_threads(1)
    plan = get_budget(budget)
    out, log_path = _default_paths(plan, out)
    cfg = RiderConfig()
    rng = np.random.default_rng(seed + (1 if resume else 0))
    gen = torch.Generator().manual_seed(seed + (1 if resume else 0))
    nets = load_checkpoint(resume) if resume else RiderNetworks.create(cfg, seed)
    cfg = nets.cfg
    done_before = dict(nets.meta) if resume else {}
    prior_minutes = float(done_before.get("wall_minutes", 0.0))
    learner = Learner(nets, gen)
    buffer = ReplayBuffer(plan.replay_steps)
    start = time.perf_counter()
    train_world = _load_world(world, section)
    world_name = world if isinstance(world, str) else train_world.name
    collector = Collector(train_world, cfg, plan.route_length, rng)
    seed_policies = (NoisyExpertPolicy(train_world, rng), NoisyWaypointPolicy(rng))
    actor_policy = ActorPolicy(nets, gen)
    max_frames = int(plan.episode_seconds * cfg.model_hz)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    episodes = int(done_before.get("episodes", 0))
    seed_episodes = 0
    frames_seen = int(done_before.get("frames", 0))
    first_round = int(done_before.get("rounds", 0))
    learner.model_updates = int(done_before.get("model_updates", 0))
    bar = Progress(TextColumn("[bold]rider[/] {task.description}"), BarColumn(), TimeElapsedColumn(),
                   disable=not progress)
    append = resume is not None and log_path.is_file()
    with open(log_path, "a" if append else "w", newline="") as log_file, bar:
        writer = csv.DictWriter(log_file, fieldnames=LOG_COLUMNS)
        if not append:
            writer.writeheader()
        task_id = bar.add_task("collecting", total=plan.max_minutes * 60.0)
        for round_index in range(first_round, plan.rounds):
            elapsed = prior_minutes * 60.0 + time.perf_counter() - start
            train_progress = max(round_index / plan.rounds, elapsed / (plan.max_minutes * 60.0))
            weights = curriculum_weights(train_progress)
            # (0) collection: seed controllers first (noisy expert and noisy waypoint steering,
            # alternately); afterwards the actor and a seed controller in turn, so the model keeps
            # seeing the route driven and obstacles passed (one in four left the 60-min run's
            # model with 18k frames of mostly a stalled actor).
            records = []
            for e in range(plan.episodes_per_round):
                choice = collection_policy(round_index, e, plan.seed_rounds, seed_episodes)
                seed_episodes += int(choice is not None)
                policy = actor_policy if choice is None else seed_policies[choice]
                rec = collector.collect(policy, max_frames, weights)
                buffer.add(rec)
                records.append(rec)
                frames_seen += rec.length
            # (1) world model: eq. (1) + heads; (2) behaviour on emulated rehearsals, model frozen.
            usable = any(e.length >= cfg.window for e in buffer.episodes)
            wm_rows = learner.fit_world_model(buffer, plan, rng) if usable else []
            ac_rows = learner.fit_behavior(buffer, plan, weights, rng) if usable else []
            minutes = prior_minutes + (time.perf_counter() - start) / 60.0
            for rec in records:
                row = _log_row(episodes, rec, round_index, weights, wm_rows, ac_rows, buffer, minutes)
                writer.writerow(row)
                episodes += 1
            log_file.flush()
            nets.meta = {"budget": plan.name, "world": world_name, "section": section, "seed": seed,
                         "rounds": round_index + 1, "episodes": episodes, "frames": frames_seen,
                         "model_updates": learner.model_updates, "wall_minutes": round(minutes, 2),
                         "final_weights": list(weights)}
            save_checkpoint(nets, out)
            kl = _mean(wm_rows, "kl_raw")
            bar.update(task_id, completed=min(minutes * 60.0, plan.max_minutes * 60.0),
                       description=f"round {round_index + 1} ep {episodes} frames {frames_seen} kl {kl:.2f} "
                                   f"R~ {_mean(ac_rows, 'imagined_return'):.2f}")
            if minutes >= plan.max_minutes:
                break
    collector.close()
    if progress:
        meta = nets.meta
        print(f"rider: {meta['episodes']} episodes, {meta['frames']} frames, {meta['rounds']} rounds, "
              f"{meta['wall_minutes']:.1f} min -> {out} (log {log_path})")
    return out


def collection_policy(round_index: int, slot: int, seed_rounds: int, seed_episodes: int) -> int | None:
    """Who drives episode `slot` of a round: None for the actor, else the index of the seed
    controller (0 noisy expert, 1 noisy waypoint steering). Every slot of the seed rounds and every
    second slot after them is a seed episode; seed episodes alternate among themselves (indexing by
    slot put every later one on the waypoint controller: the shipped run had 6 expert episodes of
    164 seed episodes)."""
    if round_index < seed_rounds or slot % 2 == 1:
        return seed_episodes % 2
    return None


def _log_row(episode: int, rec, round_index: int, weights, wm_rows, ac_rows, buffer: ReplayBuffer,
             minutes: float) -> dict:
    final_reward = rec.reward if tuple(weights) == tuple(FINAL_WEIGHTS) else float("nan")
    return {
        "episode": episode, "episode_reward": round(rec.reward, 4),
        "critic_value": _mean(ac_rows, "critic_value"), "critic_loss": _mean(ac_rows, "critic"),
        "kl_loss": _mean(wm_rows, "kl_raw"), "actor_loss": _mean(ac_rows, "actor"),
        "round": round_index, "policy": rec.policy, "reason": rec.reason, "frames": rec.length,
        "route_progress": round(rec.progress, 3), "episode_reward_final_weights": final_reward,
        "lambda_1": weights[0], "lambda_2": weights[1], "lambda_3": weights[2],
        "imagined_return": _mean(ac_rows, "imagined_return"), "kl_open": _mean(wm_rows, "kl_open"),
        "kl_raw": _mean(wm_rows, "kl_raw"), "head_motion": _mean(wm_rows, "head_motion"),
        "head_clearance": _mean(wm_rows, "head_clearance"), "head_obstacle": _mean(wm_rows, "head_obstacle"),
        "head_continuation": _mean(wm_rows, "head_continuation"),
        "action_entropy": _mean(ac_rows, "action_entropy"), "replay_frames": buffer.steps,
        "wall_minutes": round(minutes, 3),
    }


def main() -> None:  # python -m rider_bench.methods.rider.trainer [budget [resume-checkpoint]]
    import sys

    budget = sys.argv[1] if len(sys.argv) > 1 else "full"
    train(budget=budget, resume=Path(sys.argv[2]) if len(sys.argv) > 2 else None)


if __name__ == "__main__":
    main()
