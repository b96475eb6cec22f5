"""`train(...)`: RIDER's two-step optimisation in alternating rounds of collection and fitting.

Each round: (0) take the newly collected episodes (random routes across the train section,
driven by seed controllers and, once it has learned, the actor; in a second process for the
full budget); (1) fit T_u, D_v and the heads on windows of L steps (eq. (1) + head losses);
(2) with those frozen, fit the actor and critic on emulated rehearsals (eq. (3)) with the
paper's three-stage curriculum on eq. (2). A CSV row per collected episode feeds Fig. 3;
the checkpoint is rewritten after every round, so a stopped run still leaves weights.
"""

from __future__ import annotations

import copy
import csv
import shutil
import time
from pathlib import Path

import numpy as np
import torch
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from rider_bench.console import PipedStatus
from rider_bench.errors import UserError
from rider_bench.planner import Action, Observation, Task
from rider_bench.rewards import FINAL_WEIGHTS, curriculum_weights
from rider_bench.worlds.world import World

from .behavior import mirror_asymmetry, scale_action
from .checkpoint import RiderNetworks, load_checkpoint, save_checkpoint
from .collection import EpisodeFolder, make_policies, policy_for_episode, start_background, stop_background
from .config import SHAPE_FIELDS, Budget, RiderConfig, get_budget
from .data import Collector, ReplayBuffer
from .disk_space import check_free_disk
from .dynamics_refit import LatentReplay, refit_dynamics, residual_config
from .features import MIRROR_PLANE, encoder_inputs, frame_arrays, goal_features, mirror_inputs
from .losses import frame_head_losses, kl_warmup_scale, world_model_losses
from .planner import DEFAULT_CHECKPOINT
from .rehearsal import ReturnScale, actor_critic_losses, dynamics_actor_critic_losses, imagine
from .rendered import RenderedSet, load_or_render
from .validation import CandidateScore, best, score_candidate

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
        z = self.nets.model.encode(image, grid, state).mean  # as at execution; the action is sampled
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
        self.rendered: RenderedSet | None = None  # frames cast without physics, mixed into step 1

    def _rendered_loss(self, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        cfg = self.nets.cfg
        return frame_head_losses(self.nets.model, self.rendered.sample(cfg.rendered_batch, rng), cfg)

    def pretrain_on_rendered(self, updates: int, rng: np.random.Generator, progress=None) -> None:
        """T_u and the heads on rendered frames alone, before any physics data is fitted."""
        model = self.nets.model
        model.train()
        for _ in range(updates):
            self._step_model(self._rendered_loss(rng)["total"])
            if progress is not None:
                progress()
        model.eval()

    def _step_model(self, loss: torch.Tensor) -> None:
        """One Adam step of T_u, D_v and the heads on `loss`, gradients clipped."""
        self.opt_model.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.nets.model.parameters(), self.nets.cfg.grad_clip)
        self.opt_model.step()

    def fit_world_model(self, buffer: ReplayBuffer, plan: Budget, rng: np.random.Generator) -> list[dict]:
        """Step 1: T_u, D_v and the heads on windows of L steps."""
        model, cfg = self.nets.model, self.nets.cfg
        model.train()
        rows = []
        for _ in range(plan.model_updates):
            batch = buffer.sample(plan.batch_windows, cfg.window, rng)
            losses = world_model_losses(model, batch, cfg, self.generator,
                                        kl_scale=kl_warmup_scale(self.model_updates, cfg))
            if self.rendered is not None:  # the rendered frames' heads beside every window batch
                frame = self._rendered_loss(rng)
                losses.update({k: v for k, v in frame.items() if k != "total"})
                losses["total"] = losses["total"] + cfg.rendered_weight * frame["total"]
            self._step_model(losses["total"])
            self.model_updates += 1
            rows.append({k: float(v.detach()) for k, v in losses.items()})
        model.eval()
        return rows

    def fit_behavior(self, buffer: ReplayBuffer, plan: Budget, weights: tuple[float, float, float],
                     rng: np.random.Generator, updates: int | None = None) -> list[dict]:
        """Step 2, world model frozen: actor and critic on imagined rollouts from encoded frames
        (`updates` of them, by default the budget's per round)."""
        nets = self.nets
        nets.model.requires_grad_(False)  # frozen: a differentiable rollout's gradient stops at z
        try:
            return self._behavior_updates(buffer, plan, weights, rng,
                                          plan.behavior_updates if updates is None else updates)
        finally:
            nets.model.requires_grad_(True)

    def _behavior_updates(self, buffer: ReplayBuffer, plan: Budget, weights: tuple[float, float, float],
                          rng: np.random.Generator, updates: int) -> list[dict]:
        nets, cfg = self.nets, self.nets.cfg
        rows = []
        windows = max(1, plan.imagination_starts // cfg.window)
        for _ in range(updates):
            batch = buffer.sample(windows, cfg.window, rng)
            with torch.no_grad():
                image, grid, state = encoder_inputs(batch.rgb, batch.depth, batch.elevation, batch.known,
                                                    batch.state, cfg.depth_range, cfg.elevation_scale)
                # The posterior mean, as the planner reads it (a sample's noise is not what it sees)
                z0 = nets.model.encode(image, grid, state).mean
                if cfg.actor_mirror_weight > 0:
                    z0_mirror = nets.model.encode(*mirror_inputs(image, grid, state)).mean
            differentiable = cfg.actor_gradient == "dynamics"
            rollout = imagine(nets.model, nets.actor, z0, batch.waypoint.reshape(-1, 2), weights, cfg,
                              self.generator, differentiable=differentiable)
            if differentiable:
                losses = dynamics_actor_critic_losses(rollout, nets.critic, self.target_critic, self.scale,
                                                      cfg)
            else:
                losses = actor_critic_losses(rollout, nets.actor, nets.critic, self.target_critic, self.scale,
                                             cfg)
            # Keep the pre-tanh mean out of tanh's flat tails (see RiderConfig.actor_mean_penalty).
            pre_mean, _ = nets.actor(rollout.z[:-1].detach(), rollout.goal[:-1].detach())
            losses["actor_mean_penalty"] = cfg.actor_mean_penalty * pre_mean.pow(2).mean()
            losses["actor"] = losses["actor"] + losses["actor_mean_penalty"]
            if cfg.actor_mirror_weight > 0:
                mirrored = goal_features(batch.waypoint.reshape(-1, 2) * MIRROR_PLANE, cfg.goal_feature_range)
                losses["actor_mirror"] = mirror_asymmetry(nets.actor, z0, rollout.goal[0], z0_mirror,
                                                          mirrored)
                losses["actor"] = losses["actor"] + cfg.actor_mirror_weight * losses["actor_mirror"]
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


def run_settings(plan: Budget, settings: dict, resumed: bool) -> dict:
    """The RiderConfig fields a run sets: its budget's own (`Budget.settings`) under its `--set`
    list. A resumed run is given none of the budget's shape fields (SHAPE_FIELDS: its checkpoint
    keeps those it was trained with), but its training settings, as a fresh run is."""
    budget = {k: v for k, v in plan.settings if not (resumed and k in SHAPE_FIELDS)}
    return {**budget, **settings}


def _default_paths(budget: Budget, out: Path | None, resume: Path | None = None) -> tuple[Path, Path]:
    """(checkpoint, log) of a run. A resumed run without `out` goes on writing the checkpoint it
    resumes (and so keeps its log and episode folder), not the shipped path."""
    if out is None and resume is not None:
        out = resume
    if out is None:
        shipped_budget = budget.name == "full"
        out = DEFAULT_CHECKPOINT if shipped_budget else Path(f"results/scratch/rider-{budget.name}.pt")
    out = Path(out)
    shipped = out.resolve() == DEFAULT_CHECKPOINT.resolve()
    log = DEFAULT_LOG if shipped else out.with_name(out.stem + "_log.csv")
    return out, log


def rendered_path(out: Path) -> Path:
    """Where a run keeps its rendered frames (beside its checkpoint; a resumed run reloads them)."""
    return out.with_name(out.stem + "_rendered.npz")


def rounds_path(out: Path) -> Path:
    """Where a run keeps its checkpoint as it stood at the end of its rounds, before the final
    behaviour fit: the rounds' own actor, which validated at 9 of 24 where the same run's final
    actor reached 6 (docs/rider.md, "Measured: a full run with rendered frames")."""
    return out.with_name(out.stem + "_rounds.pt")


def _rendered_set(cfg: RiderConfig, world: World, out: Path, seed: int, bar: Progress) -> RenderedSet:
    """The run's rendered frames: loaded when an earlier start of the run saved them, else cast
    (a progress bar shown only then)."""
    task = None

    def advance(n: int) -> None:
        nonlocal task
        if task is None:
            task = bar.add_task("rendering frames without physics", total=cfg.rendered_frames)
        bar.advance(task, n)

    return load_or_render(rendered_path(out), world, cfg, cfg.rendered_frames, seed, progress=advance)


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


def episode_folder(out: Path) -> Path:
    """Where a run's collected episodes live (not in git): beside its checkpoint, as its log is,
    so two runs both named rider.pt in different folders never clear each other's episodes; the
    shipped run's go to results/scratch (the checkpoint's own folder is in git)."""
    out = Path(out)
    if out.resolve() == DEFAULT_CHECKPOINT.resolve():
        return Path("results/scratch") / f"{out.stem}_episodes"
    return out.with_name(f"{out.stem}_episodes")


def candidate_folder(out: Path) -> Path:
    """Where a run's final-actor candidates and their validation store live, beside its episodes."""
    episodes = episode_folder(out)
    return episodes.with_name(episodes.name.removesuffix("_episodes") + "_candidates")


def validation_store(out: Path) -> Path:
    """The store of a run's candidate trials (so a stopped stage, or a pick, reruns none)."""
    return candidate_folder(out) / "validation.sqlite"


def run_identity(meta: dict) -> dict:
    """What a candidate file records of the run that made it (`candidate_of`): its seed and counts
    at the end of its rounds, so a file an earlier run left at the same path is told apart."""
    return {key: meta.get(key) for key in ("seed", "episodes", "model_updates", "behavior_updates")}


def train(world: str | World = "urban", section: str = "train", budget: str = "full", out: Path | None = None,
          seed: int = 0, progress: bool = True, resume: Path | None = None,
          reset_actor: bool = False, settings: dict | None = None) -> Path:
    """Train RIDER; returns the checkpoint path. `budget`: "quick" (tests) or "full" (rounds, the
    final fit and the final-candidate stage, at most 2 h from nothing: the shipped checkpoint's).

    `reset_actor` (with `resume`): start the actor afresh, keeping the world model and critic
    (used once in the shipped run, after its first actor saturated; see docs/rider.md).

    `resume`: continue from a checkpoint of an interrupted run (networks, minutes and episodes
    already spent, log appended; with background collection the replay is reloaded from the
    run's episode folder).

    `settings` ({RiderConfig field: value}): this run's changes to the defaults. A resumed run
    keeps its checkpoint's network shapes and the fields it was saved with; a setting that would
    change one of them is refused."""
    torch.set_num_threads(1)
    plan = get_budget(budget)
    out, log_path = _default_paths(plan, out, resume)
    settings = run_settings(plan, settings or {}, resumed=resume is not None)
    cfg = RiderConfig().with_settings(settings)
    rng = np.random.default_rng(seed + (1 if resume else 0))
    gen = torch.Generator().manual_seed(seed + (1 if resume else 0))
    nets = load_checkpoint(resume) if resume else RiderNetworks.create(cfg, seed)
    if resume:  # the checkpoint's shapes, the code's settings (RiderConfig.with_training_settings_of)
        nets.cfg = nets.cfg.with_training_settings_of(cfg)
        kept = [k for k, v in settings.items() if getattr(nets.cfg, k) != v]
        if kept:
            raise UserError(f"--set {kept[0]}: the resumed checkpoint keeps its own value "
                            f"({getattr(nets.cfg, kept[0])!r})")
    cfg = nets.cfg
    if resume and reset_actor:
        nets.actor = RiderNetworks.create(cfg, seed + 1).actor
        nets.meta["actor_reset_at_minute"] = nets.meta.get("wall_minutes")
    done_before = dict(nets.meta) if resume else {}
    prior_minutes = float(done_before.get("wall_minutes", 0.0))
    learner = Learner(nets, gen)
    buffer = ReplayBuffer(plan.replay_steps)
    start = time.perf_counter()
    train_world = _load_world(world, section)
    world_name = world if isinstance(world, str) else train_world.name
    background = plan.background_collection and isinstance(world, str)
    # A resumed run whose budget is spent collects and fits no more: only the final stages it has
    # not done yet run (e.g. the behaviour members, added after a run finished).
    spent = resume is not None and prior_minutes >= plan.max_minutes
    folder = episode_folder(out)
    if not resume:  # a fresh run's candidates are its own (a stopped stage resumes with them)
        shutil.rmtree(candidate_folder(out), ignore_errors=True)
    proc = collector = None
    if background:
        if not resume and folder.is_dir():
            shutil.rmtree(folder)  # a fresh run starts from no data
        folder.mkdir(parents=True, exist_ok=True)
        if not spent:
            check_free_disk(plan.scratch_gb, folder, [folder, rendered_path(out)])
        (folder / "STOP").unlink(missing_ok=True)
        source = EpisodeFolder(folder)
        if resume:  # the replay comes back from the folder; those episodes are already logged
            for rec in source.poll():
                buffer.add(rec)
        if not spent:
            proc = start_background(world, section, cfg, plan.route_length, plan.episode_seconds, folder,
                                    out, seed)
    else:
        collector = Collector(train_world, cfg, plan.route_length, rng)
        policies = make_policies(collector, train_world, rng)
    actor_policy = ActorPolicy(nets, gen)
    max_frames = int(plan.episode_seconds * cfg.model_hz)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    episodes = int(done_before.get("episodes", 0))
    frames_seen = int(done_before.get("frames", 0))
    first_round = int(done_before.get("rounds", 0))
    learner.model_updates = int(done_before.get("model_updates", 0))
    behavior_updates = int(done_before.get("behavior_updates", 0))
    behavior_minute = done_before.get("behavior_start_minute")
    bar = Progress(TextColumn("[bold]rider[/] {task.description}"), BarColumn(), TimeElapsedColumn(),
                   disable=not progress)
    piped = PipedStatus(bar.console, "rider") if progress else None
    append = resume is not None and log_path.is_file()
    try:
        with open(log_path, "a" if append else "w", newline="") as log_file, bar:
            writer = csv.DictWriter(log_file, fieldnames=LOG_COLUMNS)
            if not append:
                writer.writeheader()
            if cfg.rendered_frames > 0 and not spent:
                learner.rendered = _rendered_set(cfg, train_world, out, seed, bar)
                if learner.model_updates == 0 and cfg.rendered_pretrain_updates > 0:
                    pretrain = bar.add_task("pretraining T_u on rendered frames",
                                            total=cfg.rendered_pretrain_updates)
                    learner.pretrain_on_rendered(cfg.rendered_pretrain_updates, rng,
                                                 progress=lambda: bar.advance(pretrain))
            task_id = bar.add_task("collecting", total=plan.max_minutes * 60.0)
            for round_index in range(first_round, first_round if spent else plan.rounds):
                minutes = prior_minutes + (time.perf_counter() - start) / 60.0
                weights = _curriculum(minutes, behavior_minute, plan, round_index)
                actor_ready = behavior_minute is not None and behavior_updates >= plan.actor_ready
                # (0) collection: the background process's new episodes, or a few driven here.
                if background:
                    records = source.poll()
                    if not proc.is_alive() and not records:
                        raise RuntimeError(f"the collector process exited (code {proc.exitcode})")
                else:
                    records = []
                    for _ in range(plan.episodes_per_round):
                        name = policy_for_episode(episodes + len(records), actor_ready)
                        policy = actor_policy if name == "actor" else policies[name]
                        records.append(collector.collect(policy, max_frames, weights))
                for rec in records:
                    buffer.add(rec)
                    frames_seen += rec.length
                enough = (buffer.steps >= plan.min_frames
                          and any(e.length >= cfg.window for e in buffer.episodes))
                wm_rows: list[dict] = []
                ac_rows: list[dict] = []
                if enough:
                    # (1) world model: eq. (1) + heads; (2) behaviour in rehearsals, model frozen.
                    wm_rows = learner.fit_world_model(buffer, plan, rng)
                    if learner.model_updates >= plan.behavior_start:
                        behavior_minute = minutes if behavior_minute is None else behavior_minute
                        ac_rows = learner.fit_behavior(buffer, plan, weights, rng)
                        behavior_updates += len(ac_rows)
                minutes = prior_minutes + (time.perf_counter() - start) / 60.0
                for i, rec in enumerate(records):
                    writer.writerow(_log_row(episodes + i, rec, round_index, weights, wm_rows, ac_rows,
                                             buffer, minutes))
                episodes += len(records)
                log_file.flush()
                if enough:
                    nets.meta = {"budget": plan.name, "world": world_name, "section": section, "seed": seed,
                                 "rounds": round_index + 1, "episodes": episodes, "frames": frames_seen,
                                 "model_updates": learner.model_updates, "behavior_updates": behavior_updates,
                                 "behavior_start_minute": behavior_minute, "wall_minutes": round(minutes, 2),
                                 "final_weights": list(weights),
                                 "actor_ready": behavior_minute is not None
                                 and behavior_updates >= plan.actor_ready,
                                 "actor_reset_at_minute": done_before.get("actor_reset_at_minute")}
                    if learner.rendered is not None:
                        nets.meta["rendered_frames"] = learner.rendered.frames
                    save_checkpoint(nets, out)
                    status = (f"round {round_index + 1} ep {episodes} frames {frames_seen} "
                              f"wm {learner.model_updates} "
                              f"ac {behavior_updates} kl {_mean(wm_rows, 'kl_raw'):.2f} "
                              f"R~ {_mean(ac_rows, 'imagined_return'):.2f}")
                else:
                    status = f"waiting for data: {buffer.steps} of {plan.min_frames} frames"
                    time.sleep(2.0)
                bar.update(task_id, completed=min(minutes * 60.0, plan.max_minutes * 60.0),
                           description=status)
                if piped is not None:
                    piped(minutes, status)
                if minutes >= plan.max_minutes:
                    break
    finally:
        if proc is not None:
            stop_background(proc, folder)
        if collector is not None:
            collector.close()
    refit_due = plan.final_dynamics_updates and not nets.meta.get("final_dynamics_updates")
    if refit_due and any(e.length >= cfg.window for e in buffer.episodes):
        _final_dynamics(nets, buffer, plan, rng, progress)
        # The actor learned in the old D_v's rehearsals: the final behaviour fit runs (again) after.
        nets.meta = {**nets.meta, "final_dynamics_updates": plan.final_dynamics_updates,
                     "final_behavior_updates": 0}
        save_checkpoint(nets, out)
    final_fit_due = plan.final_behavior_updates and not nets.meta.get("final_behavior_updates")
    if final_fit_due and behavior_minute is not None:
        save_checkpoint(nets, rounds_path(out))  # the rounds' actor, kept beside the final one
        _final_behavior(learner, buffer, plan, rng, progress)
        nets.meta = {**nets.meta, "final_behavior_updates": plan.final_behavior_updates}
        save_checkpoint(nets, out)
    candidates_due = plan.final_candidates > 1 and not nets.meta.get("final_candidates")
    if candidates_due and behavior_minute is not None and nets.meta.get("final_behavior_updates"):
        _require_replay(buffer, cfg, "B_w's candidates")
        scores, pick = _final_candidates(nets, buffer, plan, seed, out, world, section, progress)
        nets.meta = {**nets.meta, "final_candidates": plan.final_candidates, "picked_candidate": pick.index,
                     "validation": [s.as_dict() for s in scores]}
        save_checkpoint(nets, out)
    members_due = plan.behavior_members > 1 and not nets.meta.get("behavior_members")
    if members_due and behavior_minute is not None and nets.meta.get("final_behavior_updates"):
        _require_replay(buffer, cfg, "B_w's members")
        _behavior_members(nets, buffer, plan, seed, progress)
        nets.meta = {**nets.meta, "behavior_members": plan.behavior_members}
        save_checkpoint(nets, out)
    if progress:
        meta = nets.meta
        print(f"rider: {meta.get('episodes', 0)} episodes, {meta.get('frames', 0)} frames, "
              f"{meta.get('model_updates', 0)} model / {meta.get('behavior_updates', 0)} behaviour updates, "
              f"{meta.get('wall_minutes', 0.0):.1f} min -> {out} (log {log_path})")
    return out


def _final_dynamics(nets: RiderNetworks, buffer: ReplayBuffer, plan: Budget, rng: np.random.Generator,
                    progress: bool) -> None:
    """D_v refitted `plan.final_dynamics_updates` times on T_u's frozen latents of the replay
    (`dynamics_refit`); a D_v that was not residual is replaced by a fresh residual one."""
    fresh = not nets.cfg.dynamics_residual
    if fresh:
        residual_config(nets)
    bar = Progress(TextColumn("[bold]rider[/] {task.description}"), BarColumn(), TimeElapsedColumn(),
                   disable=not progress)
    with bar:
        encoding = bar.add_task("encoding the replay", total=len(buffer.episodes))
        replay = LatentReplay(nets, buffer, progress=lambda: bar.advance(encoding))
        fitting = bar.add_task("final dynamics fit", total=plan.final_dynamics_updates)
        refit_dynamics(nets, replay, plan.final_dynamics_updates, rng, fresh=fresh,
                       progress=lambda: bar.advance(fitting))


def _final_behavior(learner: Learner, buffer: ReplayBuffer, plan: Budget, rng: np.random.Generator,
                    progress: bool) -> None:
    """B_w fitted `plan.final_behavior_updates` more times against the final world model, frozen,
    at the final weights. Measured on the 110-min run: its actor, which had learned while the model
    moved under it, stopped 12-14 m into the urban train route in 4 of 4 trials; after 300 such
    updates (measured offline, on 250 of its episodes: benchmarks/rider_actor_refit.py) it passed
    that gap in 4 of 4 (52 m, then a lamp or stuck)."""
    bar = Progress(TextColumn("[bold]rider[/] final behaviour fit"), BarColumn(), TimeElapsedColumn(),
                   disable=not progress)
    with bar:
        task_id = bar.add_task("final", total=plan.final_behavior_updates)
        _fit_final(learner, buffer, plan, rng, lambda n: bar.advance(task_id, n))


def _fit_final(learner: Learner, buffer: ReplayBuffer, plan: Budget, rng: np.random.Generator,
               advance) -> None:
    """`plan.final_behavior_updates` behaviour updates at the final weights, in chunks of 50 so a
    progress bar moves (`advance(n)` after each)."""
    done = 0
    while done < plan.final_behavior_updates:
        chunk = len(learner.fit_behavior(buffer, plan, FINAL_WEIGHTS, rng,
                                         updates=min(50, plan.final_behavior_updates - done)))
        done += chunk
        advance(chunk)


def _refit_copy(nets: RiderNetworks, actor: torch.nn.Module, critic: torch.nn.Module, buffer: ReplayBuffer,
                plan: Budget, seed: int, draw: int, advance) -> None:
    """Copies of `actor` and `critic` put in `nets` and fitted `plan.final_behavior_updates` more
    times against the frozen world model, draw `draw` of the run's seed choosing the replay draws and
    the rehearsal noise (B_w's members and the final candidates are such refits)."""
    nets.actor, nets.critic = copy.deepcopy(actor), copy.deepcopy(critic)
    learner = Learner(nets, torch.Generator().manual_seed(1000 * seed + draw))
    _fit_final(learner, buffer, plan, np.random.default_rng((seed, draw)), advance)


def _behavior_members(nets: RiderNetworks, buffer: ReplayBuffer, plan: Budget, seed: int,
                      progress: bool) -> None:
    """B_w as `plan.behavior_members` members: copies of the final actor and critic, each fitted
    `plan.final_behavior_updates` more times against the final world model, frozen, with its own
    seed (its replay draws and rehearsal noise); `rider` drives the mean of their mean commands.
    Why: such refits of one model's actor, differing only in their seed, finished the urban eval
    route in 0, 3, 3 and 3 of 5 trials, each failing at another obstacle; the mean of those four
    finished it in 5 of 5. Four members made here from the same run finished 1, 2, 0, 0 of 5 alone
    and 0 of 5 as their mean, so the full budget leaves this off (docs/rider.md, "Measured: B_w
    as four members")."""
    base_actor, base_critic = nets.actor, nets.critic
    members = []
    bar = Progress(TextColumn("[bold]rider[/] behaviour members"), BarColumn(), TimeElapsedColumn(),
                   disable=not progress)
    with bar:
        task_id = bar.add_task("members", total=plan.behavior_members * plan.final_behavior_updates)
        for k in range(plan.behavior_members):
            _refit_copy(nets, base_actor, base_critic, buffer, plan, seed, k,
                        lambda n: bar.advance(task_id, n))
            members.append((nets.actor.eval(), nets.critic.eval()))
    (nets.actor, nets.critic), nets.ensemble = members[0], members[1:]


def _require_replay(buffer: ReplayBuffer, cfg: RiderConfig, stage: str) -> None:
    if not any(e.length >= cfg.window for e in buffer.episodes):
        raise UserError(f"cannot fit {stage}: the resumed run's replay is empty (only a run with "
                        "background collection keeps its episodes in a folder)")


def _final_candidates(nets: RiderNetworks, buffer: ReplayBuffer, plan: Budget, seed: int, out: Path,
                      world: str | World, section: str,
                      progress: bool) -> tuple[list[CandidateScore], CandidateScore]:
    """`plan.final_candidates` actors: with `plan.rounds_candidate` first the rounds' actor (as it
    stood before the final fit, `rounds_path`), then the final actor, then refits of it (each
    fitted `plan.final_behavior_updates` more times with its own seed, as `_behavior_members`);
    each driven on validation trials on the training section's worlds (`validation`); the best
    one's actor and critic replace the final ones. Each candidate is saved as it is made and each
    trial stored as it ends, so a stopped stage resumes where it was."""
    if nets.ensemble:
        raise UserError("the candidate stage picks one actor: this checkpoint already has B_w members")
    folder = candidate_folder(out)
    base_actor, base_critic = nets.actor, nets.critic
    run = run_identity(nets.meta)
    paths = [folder / f"candidate_{k}.pt" for k in range(plan.final_candidates)]
    made = [path.is_file() and _made_by(path, run) for path in paths]
    final_index = 1 if plan.rounds_candidate else 0  # the final actor's candidate number
    if plan.rounds_candidate:
        rounds = load_checkpoint(rounds_path(out)) if rounds_path(out).is_file() else None
        if rounds is None or run_identity(rounds.meta) != run:
            raise UserError(f"cannot score the rounds' actor: {rounds_path(out)} is missing or from "
                            "another run")
    to_fit = [k for k in range(final_index + 1, len(paths)) if not made[k]]
    bar = Progress(TextColumn("[bold]rider[/] final candidates"), BarColumn(), TimeElapsedColumn(),
                   disable=not progress)
    with bar:
        task_id = bar.add_task("candidates", total=len(to_fit) * plan.final_behavior_updates)
        for k, path in enumerate(paths):
            if made[k]:  # made before the stage was stopped
                continue
            if k > final_index:  # draws 500 + k: never the members' draws
                _refit_copy(nets, base_actor, base_critic, buffer, plan, seed, 500 + k,
                            lambda n: bar.advance(task_id, n))
            elif k == final_index:
                nets.actor, nets.critic = base_actor, base_critic
            else:  # the rounds' actor, before the final fit
                nets.actor, nets.critic = rounds.actor, rounds.critic
            nets.meta = {**nets.meta, "candidate": k, "candidate_of": run}
            save_checkpoint(nets, path)
    nets.actor, nets.critic = base_actor, base_critic
    nets.meta = {key: value for key, value in nets.meta.items() if key not in ("candidate", "candidate_of")}
    variants = plan.validation_variants if isinstance(world, str) else 1  # a hand-built world has none
    scores = []
    for k, path in enumerate(paths):
        score = score_candidate(k, path, world, section, variants, plan.validation_trials,
                                validation_store(out), plan.validation_seconds, progress)
        scores.append(score)
        if progress:
            print(f"rider: candidate {k}: {score.goals} of {score.trials} goals, "
                  f"{score.mean_distance:.1f} m a trial")
    pick = best(scores)
    chosen = load_checkpoint(paths[pick.index])
    nets.actor, nets.critic = chosen.actor, chosen.critic
    if progress:
        print(f"rider: candidate {pick.index} kept (most goals, then the longest mean distance)")
    return scores, pick


def _made_by(path: Path, run: dict) -> bool:
    """Whether a candidate file on disk was made from this run (not an earlier one written to the
    same path): the run's seed and counts at the end of its rounds."""
    return load_checkpoint(path).meta.get("candidate_of") == run


def _curriculum(minutes: float, behavior_minute: float | None, plan: Budget,
                round_index: int) -> tuple[float, float, float]:
    """The paper's three stages over the behaviour-learning part of the budget (thirds of the
    minutes from the first behaviour update to the end), or over the rounds when those bind."""
    if behavior_minute is None:
        return curriculum_weights(0.0)
    span = max(plan.max_minutes - behavior_minute, 1e-6)
    return curriculum_weights(max((minutes - behavior_minute) / span, round_index / plan.rounds))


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
