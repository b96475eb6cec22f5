"""RIDER: world-model losses, latent usefulness, rehearsal learning, and a quick training run."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from rider_bench.errors import UserError
from rider_bench.methods.rider.behavior import Actor, Critic, normalise_action, scale_action
from rider_bench.methods.rider.config import CHECKPOINT_FORMAT, RiderConfig
from rider_bench.methods.rider.features import encoder_inputs
from rider_bench.methods.rider.heads import HeadOutputs
from rider_bench.methods.rider.losses import (
    SequenceBatch,
    band_balanced_mse,
    kl_warmup_scale,
    world_model_losses,
)
from rider_bench.methods.rider.rehearsal import (
    ReturnScale,
    actor_critic_losses,
    dynamics_actor_critic_losses,
    imagine,
    lambda_returns,
    step_reward,
)
from rider_bench.methods.rider.world_model import WorldModel, move_waypoint

SMALL = RiderConfig(latent_dim=16, image_channels=4, elevation_channels=4, embed_dim=64, state_hidden=16,
                    gru_hidden=32, head_hidden=64, actor_hidden=32, critic_hidden=32, window=6, kl_warmup=50)


def synthetic_batch(rng: np.random.Generator, batch: int, length: int) -> SequenceBatch:
    """A point robot in a unit box: actions move it; the image shows it as a bright column,
    the elevation grid as a bump, the state vector as two numbers; the labels (clearance to the
    box walls, speed, motion) are functions of the hidden position, so a useful latent must encode it."""
    pos = rng.uniform(-0.8, 0.8, size=(batch, 2))
    actions = rng.uniform(-1, 1, size=(batch, length, 2))
    rgb = np.zeros((batch, length, 48, 64, 3), dtype=np.uint8)
    depth = np.full((batch, length, 48, 64), 5.0, dtype=np.float32)
    elevation = np.zeros((batch, length, 32, 32), dtype=np.float32)
    clearance = np.zeros((batch, length, 8), dtype=np.float32)
    positions = np.zeros((batch, length, 2))
    for t in range(length):
        positions[:, t] = pos
        cols = ((pos[:, 0] + 1) / 2 * 63).astype(int)
        rows = ((pos[:, 1] + 1) / 2 * 31).astype(int)
        for b in range(batch):
            rgb[b, t, :, max(cols[b] - 2, 0):cols[b] + 3] = 255
            depth[b, t, :, max(cols[b] - 2, 0):cols[b] + 3] = 2.0 + pos[b, 1]
            elevation[b, t, max(rows[b] - 2, 0):rows[b] + 3, 10:22] = 1.0
        wall = np.stack([1 - pos[:, 0], 1 + pos[:, 0], 1 - pos[:, 1], 1 + pos[:, 1]], axis=1)
        clearance[:, t] = np.repeat(wall, 2, axis=1) * 2.0
        pos = np.clip(pos + 0.1 * actions[:, t], -1, 1)
    motion = np.zeros((batch, length, 3), dtype=np.float32)
    motion[:, :-1, :2] = np.diff(positions, axis=1) / 0.2
    mask = np.ones((batch, length), dtype=np.float32)
    mask[:, -1] = 0
    state = np.zeros((batch, length, 15), dtype=np.float32)
    state[..., 6:8] = positions  # also in the (kept) velocity slots of the state vector
    f = torch.float32
    return SequenceBatch(
        rgb=torch.from_numpy(rgb), depth=torch.from_numpy(depth), elevation=torch.from_numpy(elevation),
        known=torch.ones(batch, length, 32, 32, dtype=torch.bool), state=torch.from_numpy(state),
        waypoint=torch.zeros(batch, length, 2), action=torch.from_numpy(actions).to(f),
        motion=torch.from_numpy(motion), motion_mask=torch.from_numpy(mask),
        clearance=torch.from_numpy(clearance), obstacle=torch.zeros(batch, length),
        failure=torch.zeros(batch, length), contact=torch.zeros(batch, length),
        ttc=torch.ones(batch, length), speed=torch.from_numpy(np.linalg.norm(positions, axis=-1)).to(f),
        probe_action=torch.zeros(batch, length, 0, 2), probe_ttc=torch.zeros(batch, length, 0),
    )


def fit_world_model(steps: int, seed: int = 0) -> tuple[WorldModel, list[dict], np.random.Generator]:
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    model = WorldModel(SMALL)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    history = []
    for _ in range(steps):
        losses = world_model_losses(model, synthetic_batch(rng, 8, SMALL.window), SMALL, gen,
                                    kl_scale=kl_warmup_scale(len(history), SMALL))
        opt.zero_grad()
        losses["total"].backward()
        opt.step()
        history.append({k: float(v.detach()) for k, v in losses.items()})
    return model, history, rng


@pytest.fixture(scope="module")
def fitted():
    return fit_world_model(steps=150)


def test_loss_dict_names_and_finite():
    rng = np.random.default_rng(1)
    losses = world_model_losses(WorldModel(SMALL), synthetic_batch(rng, 2, SMALL.window), SMALL,
                                torch.Generator().manual_seed(0))
    for name in ("total", "kl", "kl_open", "entropy", "head_motion", "head_clearance", "head_continuation"):
        assert name in losses and torch.isfinite(losses[name])


def test_the_sweep_head_is_fitted_where_a_batch_has_its_labels_and_left_alone_where_it_has_none():
    import dataclasses

    cfg = dataclasses.replace(SMALL, sweep_head=True)
    model = WorldModel(cfg)
    batch = synthetic_batch(np.random.default_rng(1), 2, cfg.window)
    without = world_model_losses(model, batch, cfg, None)
    assert "head_sweeps" not in without and torch.isfinite(without["total"])
    batch.sweeps = batch.clearance.repeat_interleave(3, dim=-1)  # (B, L, 24) metres
    with_labels = world_model_losses(model, batch, cfg, None)
    assert float(with_labels["head_sweeps"].detach()) > 0
    assert float(with_labels["open_head_sweeps"].detach()) > 0
    with_labels["total"].backward()
    assert model.heads.sweeps[0].weight.grad.abs().sum() > 0


def test_kl_falls_on_synthetic_sequences(fitted):
    _, history, _ = fitted
    early = np.mean([h["kl_raw"] for h in history[:15]])
    late = np.mean([h["kl_raw"] for h in history[-15:]])
    peak = max(h["kl_raw"] for h in history)
    assert late < early or late < 0.5 * peak, (early, late, peak)


def test_latent_not_collapsed_heads_beat_constant(fitted):
    model, _, rng = fitted
    held_out = synthetic_batch(rng, 16, SMALL.window)
    image, grid, state = encoder_inputs(held_out.rgb, held_out.depth, held_out.elevation, held_out.known,
                                        held_out.state, SMALL.depth_range, SMALL.elevation_scale)
    with torch.no_grad():
        z = model.encode(image, grid, state).mean
        pred = model.state_heads(z).clearance * SMALL.clearance_cap
    target = held_out.clearance.reshape(-1, 8).clamp(max=SMALL.clearance_cap)
    head_mse = float((pred - target).pow(2).mean())
    constant_mse = float((target - target.mean(0)).pow(2).mean())
    assert head_mse < 0.5 * constant_mse, (head_mse, constant_mse)
    # And z itself varies across frames (not one point for every input).
    assert float(z.std(0).mean()) > 0.05


def test_move_waypoint_is_rigid_motion():
    wp = torch.tensor([[4.0, 0.0]])
    # Drive 1 m forward and turn left 90 degrees: the waypoint is now 3 m to the right.
    out = move_waypoint(wp, torch.tensor([[1.0, 0.0, np.pi / 2]]))
    assert torch.allclose(out, torch.tensor([[0.0, -3.0]]), atol=1e-5)


def test_imagined_progress_counts_until_the_harness_passes_the_waypoint():
    """Imagination must move on where the route does (RouteTracker.REACHED of arc): with a larger
    floor, every plan within it earned zero progress and standing still scored best."""
    from rider_bench.sim.route import RouteTracker

    cfg = RiderConfig()
    assert cfg.waypoint_radius == RouteTracker.REACHED
    safe = HeadOutputs(clearance=torch.ones(1, 8), obstacle=torch.zeros(1),
                       continuation_logit=torch.full((1,), 20.0), speed=torch.zeros(1))
    ahead = torch.tensor([[1.2, 0.0]])  # where rider-select stood on urban eval, 1.2 m short of it
    _, closer = step_reward(ahead, ahead - torch.tensor([[0.4, 0.0]]), safe, (1.0, 0.0, 0.0), cfg)
    _, stand = step_reward(ahead, ahead, safe, (1.0, 0.0, 0.0), cfg)
    assert float(closer["r_goal"]) == pytest.approx(0.4 * cfg.model_hz, rel=1e-5)
    assert float(stand["r_goal"]) == 0.0
    near, nearer = torch.tensor([[0.4, 0.0]]), torch.tensor([[0.1, 0.0]])
    _, inside = step_reward(near, nearer, safe, (1.0, 0.0, 0.0), cfg)
    assert float(inside["r_goal"]) == 0.0  # past the switching distance the route has moved on


def test_a_front_clearance_under_the_margin_counts_as_contact_in_rehearsals():
    """With `clearance_contact_margin` on, an obstacle read 0.2 m ahead in a front sector makes the
    step a likely failure even when the continuation head says safe; one to the side does not;
    with the margin off (the default), only the continuation head counts."""
    sure = torch.full((1,), 20.0)  # the continuation head: certainly no contact
    open_ground = torch.ones(1, 8)
    wall_ahead = open_ground.clone()
    wall_ahead[0, 0] = 0.2 / 5.0  # front sector, 0.2 m of the 5-m cap
    wall_beside = open_ground.clone()
    wall_beside[0, 2] = 0.2 / 5.0  # left sector
    weights, wp = (0.4, 0.2, 0.4), torch.tensor([[5.0, 0.0]])

    def alive(clearance, cfg):
        heads = HeadOutputs(clearance=clearance, obstacle=torch.zeros(1), continuation_logit=sure,
                            speed=torch.zeros(1))
        return float(step_reward(wp, wp, heads, weights, cfg)[1]["continuation"])

    on = RiderConfig(clearance_contact_margin=0.8)
    assert alive(wall_ahead, on) == pytest.approx(0.25, abs=1e-3)  # P(contact) = 1 - 0.2 / 0.8
    assert alive(wall_beside, on) == pytest.approx(1.0, abs=1e-3)
    assert alive(open_ground, on) == pytest.approx(1.0, abs=1e-3)
    assert alive(wall_ahead, RiderConfig()) == pytest.approx(1.0, abs=1e-3)
    assert "clearance_contact_margin" not in RiderConfig().key_dict()  # the shipped key is unchanged
    assert on.key_dict()["clearance_contact_margin"] == 0.8


def test_action_scaling_round_trips():
    a = torch.tensor([[-1.0, -1.0], [0.3, 0.2], [1.0, 1.0]])
    vw = scale_action(a, 3.0, 2.0, 0.25)
    assert vw[0, 0] == pytest.approx(-0.75) and vw[2, 0] == pytest.approx(3.0)
    assert vw[2, 1] == pytest.approx(2.0)
    back = normalise_action(vw[:, 0], vw[:, 1], 3.0, 2.0, 0.25)
    assert torch.allclose(back, a, atol=1e-5)


def test_lambda_returns_match_hand_values():
    reward = torch.tensor([[1.0], [1.0]])
    value = torch.tensor([[0.0], [0.0], [10.0]])
    cont = torch.ones(2, 1)
    out = lambda_returns(reward, value, cont, gamma=0.5, lam=1.0)
    # Monte-Carlo with bootstrap: R1 = 1 + 0.5*10 = 6, R0 = 1 + 0.5*6 = 4.
    assert torch.allclose(out[:, 0], torch.tensor([4.0, 6.0]))


class ToyUnicycle:
    """A known world model: z carries nothing, the robot moves exactly as commanded, no obstacles."""

    def __init__(self, cfg: RiderConfig) -> None:
        self.cfg = cfg

    def step(self, z, action, generator):
        return z

    def displacement(self, z, action):
        vw = scale_action(action, self.cfg.max_speed, self.cfg.max_omega, self.cfg.reverse_fraction)
        dt = 1.0 / self.cfg.model_hz
        return torch.stack([vw[..., 0] * dt, torch.zeros_like(vw[..., 0]), vw[..., 1] * dt], dim=-1)

    def state_heads(self, z):
        n = z.shape[:-1]
        return HeadOutputs(clearance=torch.ones(*n, 8), obstacle=torch.zeros(n),
                           continuation_logit=torch.full(n, 20.0), speed=torch.zeros(n))

    def reward_heads(self, z, with_clearance=False):  # rehearsals read only the reward terms
        return self.state_heads(z)

    def time_to_collision(self, z, action):  # nothing to hit: every arc is free to the cap
        return torch.ones(z.shape[:-1])

    def sweep_clearance(self, z):  # and every footprint sweep
        return torch.ones(*z.shape[:-1], 24)


@pytest.mark.parametrize("estimator", ["reinforce", "dynamics"])
def test_imagined_returns_rise_with_actor_critic_on_toy_model(estimator):
    cfg = replace(SMALL, actor_gradient=estimator)
    torch.manual_seed(0)
    actor, critic, target = Actor(cfg), Critic(cfg), Critic(cfg)
    target.load_state_dict(critic.state_dict())
    opt_a = torch.optim.Adam(actor.parameters(), lr=3e-3)
    opt_c = torch.optim.Adam(critic.parameters(), lr=3e-3)
    gen = torch.Generator().manual_seed(0)
    rng = np.random.default_rng(0)
    model, scale, weights = ToyUnicycle(cfg), ReturnScale(), (0.4, 0.2, 0.4)
    returns = []
    for _ in range(80):
        angle = rng.uniform(-np.pi, np.pi, size=128)
        dist = rng.uniform(5, 15, size=128)
        wp = torch.tensor(np.stack([dist * np.cos(angle), dist * np.sin(angle)], 1), dtype=torch.float32)
        differentiable = estimator == "dynamics"
        rollout = imagine(model, actor, torch.zeros(128, cfg.latent_dim), wp, weights, cfg, gen,
                          differentiable=differentiable)
        if differentiable:
            losses = dynamics_actor_critic_losses(rollout, critic, target.requires_grad_(False), scale, cfg)
        else:
            losses = actor_critic_losses(rollout, actor, critic, target, scale, cfg)
        opt_a.zero_grad()
        losses["actor"].backward()
        opt_a.step()
        opt_c.zero_grad()
        losses["critic"].backward()
        opt_c.step()
        with torch.no_grad():
            for p, q in zip(target.parameters(), critic.parameters(), strict=True):
                p.lerp_(q, 0.05)
        returns.append(float(losses["imagined_return"]))
    assert np.mean(returns[-10:]) > np.mean(returns[:10]) + 0.3, (returns[:10], returns[-10:])


@pytest.mark.slow
def test_quick_training_gives_a_checkpoint_that_completes_a_trial(tmp_path, monkeypatch):
    from rider_bench.methods.rider.planner import RiderPlanner
    from rider_bench.methods.rider.trainer import train
    from rider_bench.sim.episode import run_trial
    from rider_bench.trial import REASONS, EpisodeConfig
    from rider_bench.worlds.testing import flat_world
    from rider_bench.worlds.world import Obstacle

    tree = Obstacle(kind="tree", shape="cylinder", x=12.0, y=1.5, yaw=0.0, size=(0.3, 0.3, 3.0),
                    color=(0.3, 0.2, 0.1))
    ckpt = train(world=flat_world(route_length=30.0, obstacles=(tree,)), budget="quick",
                 out=tmp_path / "rider.pt", progress=False)
    assert ckpt.is_file() and (tmp_path / "rider_log.csv").is_file()
    log = (tmp_path / "rider_log.csv").read_text().splitlines()
    assert log[0].startswith("episode,episode_reward,critic_value,critic_loss,kl_loss,actor_loss")
    assert len(log) >= 2
    from rider_bench.methods.rider.checkpoint import load_checkpoint, save_checkpoint

    meta = load_checkpoint(ckpt).meta
    assert meta["final_dynamics_updates"] == 10 and meta["final_behavior_updates"] == 6  # both final fits ran
    assert load_checkpoint(ckpt).cfg.dynamics_residual
    planner = RiderPlanner(checkpoint=ckpt)
    result = run_trial(flat_world(route_length=8.0), planner, EpisodeConfig(max_time=4.0), seed=0)
    assert result.reason in REASONS, result.reason
    assert result.reason not in ("planner_error", "planner_timeout"), result.error
    # It acts on every 15 Hz tick until the trial ends (the goal or the 4 s limit).
    assert result.n_acts >= int(result.time * 15) - 1 and result.n_frames >= result.n_acts - 1

    assert meta["final_candidates"] == 2 and len(meta["validation"]) == 2  # the test below
    # B_w's members: the final actor refitted with two seeds, no longer the same network
    nets = load_checkpoint(ckpt)
    assert meta["behavior_members"] == 2 and len(nets.members()) == 2
    (a0, _), (a1, _) = nets.members()
    assert any(not torch.equal(a0.state_dict()[k], a1.state_dict()[k]) for k in a0.state_dict())
    # A run whose budget is spent, resumed, collects and fits no more: it goes to the stage it had
    # not done (the members, as for a run that finished before they existed), which needs the
    # replay that only a background-collected run keeps.
    nets.ensemble, nets.meta = [], {**{k: v for k, v in meta.items() if k != "behavior_members"},
                                     "rounds": 1, "wall_minutes": 2.0}
    older = save_checkpoint(nets, tmp_path / "older.pt")

    def no_collection(*args, **kwargs):
        raise AssertionError("a spent run collected an episode")

    monkeypatch.setattr("rider_bench.methods.rider.trainer.Collector.collect", no_collection)
    with pytest.raises(UserError, match="replay is empty"):
        train(world=flat_world(route_length=30.0, obstacles=(tree,)), budget="quick",
              out=tmp_path / "resumed.pt", progress=False, resume=older)


@pytest.mark.slow
def test_quick_training_keeps_the_best_validated_candidate(tmp_path, monkeypatch):
    """The final candidates: the rounds' actor (before the final fit), the final actor and one
    refit of it, each driven on a validation trial (stored, one row each); the checkpoint's actor
    is the best-scored candidate's."""
    import dataclasses

    from rider_bench.methods.rider import config, trainer
    from rider_bench.methods.rider.checkpoint import load_checkpoint
    from rider_bench.methods.rider.validation import CandidateScore, best
    from rider_bench.store import Store
    from rider_bench.worlds.testing import flat_world

    quick = config.BUDGETS["quick"]
    staged = dataclasses.replace(quick, behavior_members=0, final_candidates=3, rounds_candidate=True)
    monkeypatch.setitem(config.BUDGETS, "quick", staged)
    ckpt = trainer.train(world=flat_world(route_length=20.0), budget="quick", out=tmp_path / "r.pt",
                         progress=False)
    meta = load_checkpoint(ckpt).meta
    assert meta["final_candidates"] == 3 and [s["candidate"] for s in meta["validation"]] == [0, 1, 2]
    scores = [CandidateScore(s["candidate"], s["goals"], s["trials"], s["mean_distance"])
              for s in meta["validation"]]
    assert meta["picked_candidate"] == best(scores).index and all(s.trials == 1 for s in scores)
    # The rounds' own checkpoint is kept beside the final one, from before the final fit.
    rounds = load_checkpoint(trainer.rounds_path(ckpt)).meta
    assert not rounds.get("final_behavior_updates") and rounds["episodes"] == meta["episodes"]
    folder = trainer.candidate_folder(ckpt)
    stored = Store(folder / "validation.sqlite").trials()
    assert len(stored) == 3 and stored["checkpoint_sha"].nunique() == 3
    candidates = [load_checkpoint(folder / f"candidate_{k}.pt").actor.state_dict() for k in (0, 1, 2)]
    rounds_actor = load_checkpoint(trainer.rounds_path(ckpt)).actor.state_dict()
    assert all(torch.equal(candidates[0][k], rounds_actor[k]) for k in rounds_actor)  # candidate 0
    for a, b in ((0, 1), (1, 2)):  # the final fit and the refit each changed the actor
        assert any(not torch.equal(candidates[a][k], candidates[b][k]) for k in candidates[a])
    picked, kept = candidates[meta["picked_candidate"]], load_checkpoint(ckpt).actor.state_dict()
    assert all(torch.equal(kept[k], picked[k]) for k in picked)
    # Each candidate names the run it was made from, so one left by another run at the same path
    # is made again rather than taken for this run's.
    run = {key: meta[key] for key in ("seed", "episodes", "model_updates", "behavior_updates")}
    assert trainer._made_by(folder / "candidate_1.pt", run)
    assert not trainer._made_by(folder / "candidate_1.pt", {**run, "episodes": run["episodes"] + 1})
    # A fresh run at the same path starts without the last run's candidates.
    (folder / "candidate_1.pt").write_bytes(b"stale")
    no_choice = dataclasses.replace(quick, behavior_members=0, final_candidates=0)
    monkeypatch.setitem(config.BUDGETS, "quick", no_choice)
    trainer.train(world=flat_world(route_length=20.0), budget="quick", out=tmp_path / "r.pt", progress=False)
    assert not folder.exists()


def test_the_rounds_candidate_needs_this_runs_rounds_checkpoint(tmp_path):
    """With the rounds' actor as candidate 0, a stage whose `<out>_rounds.pt` is missing, or was left
    by another run at the same path, stops with one clear line rather than scoring the wrong actor."""
    import dataclasses

    from rider_bench.methods.rider import config, trainer
    from rider_bench.methods.rider.checkpoint import RiderNetworks, save_checkpoint
    from rider_bench.methods.rider.data import ReplayBuffer

    plan = dataclasses.replace(config.BUDGETS["quick"], final_candidates=3, rounds_candidate=True)
    nets = RiderNetworks.create(SMALL)
    nets.meta = {"seed": 0, "episodes": 4, "model_updates": 16, "behavior_updates": 12}
    out = tmp_path / "r.pt"
    with pytest.raises(UserError, match="missing or from another run"):
        trainer._final_candidates(nets, ReplayBuffer(100), plan, 0, out, "urban", "train", False)
    other = RiderNetworks.create(SMALL)
    other.meta = {**nets.meta, "episodes": 5}
    save_checkpoint(other, trainer.rounds_path(out))
    with pytest.raises(UserError, match="missing or from another run"):
        trainer._final_candidates(nets, ReplayBuffer(100), plan, 0, out, "urban", "train", False)


def test_a_candidate_scored_again_reuses_its_stored_trials(tmp_path, monkeypatch):
    """A stopped candidate stage resumes: scoring a candidate whose trials are in the validation
    store runs none again (the executor is not called) and gives the same score."""
    from rider_bench import runner
    from rider_bench.methods.rider.checkpoint import RiderNetworks, save_checkpoint
    from rider_bench.methods.rider.validation import score_candidate
    from rider_bench.store import Store
    from rider_bench.worlds.testing import flat_world

    path = save_checkpoint(RiderNetworks.create(SMALL), tmp_path / "candidate_0.pt")
    world, db = flat_world(route_length=6.0), tmp_path / "validation.sqlite"
    first = score_candidate(0, path, world, "train", 1, 1, db, max_time=2.0, progress=False)
    assert first.trials == 1 and len(Store(db).trials()) == 1

    def no_trials(*args, **kwargs):
        raise AssertionError("a stored validation trial ran again")

    monkeypatch.setitem(runner.EXECUTORS, "local", no_trials)
    assert score_candidate(0, path, world, "train", 1, 1, db, max_time=2.0, progress=False) == first


def test_candidates_are_ranked_by_goals_then_distance_then_draw_order():
    from rider_bench.methods.rider.validation import CandidateScore, best

    scores = [CandidateScore(0, 2, 12, 300.0), CandidateScore(1, 3, 12, 250.0),
              CandidateScore(2, 3, 12, 280.0), CandidateScore(3, 3, 12, 280.0),
              CandidateScore(4, 0, 12, 450.0)]
    assert best(scores).index == 2  # 3 goals beat 2 and 0; 280 m beats 250 m; of two alike, the first
    assert best([CandidateScore(0, 0, 4, 0.4), CandidateScore(1, 0, 4, 120.0)]).index == 1


def test_bad_checkpoint_is_one_line_user_error(tmp_path):
    from rider_bench.errors import UserError
    from rider_bench.methods.rider.checkpoint import RiderNetworks, load_checkpoint, save_checkpoint

    with pytest.raises(UserError, match="not found"):
        load_checkpoint(tmp_path / "missing.pt")
    path = save_checkpoint(RiderNetworks.create(SMALL), tmp_path / "small.pt")
    assert load_checkpoint(path).cfg == SMALL
    payload = torch.load(path, weights_only=True)
    payload["format"] = 999
    torch.save(payload, path)
    with pytest.raises(UserError, match="format 999") as info:
        load_checkpoint(path)
    assert "\n" not in str(info.value)
    payload["format"] = CHECKPOINT_FORMAT
    payload["actor"]["net.0.weight"] = torch.zeros(3, 3)
    torch.save(payload, path)
    with pytest.raises(UserError, match="does not match"):
        load_checkpoint(path)


def test_collection_schedule_gives_the_actor_half_once_ready_and_keeps_every_seed_controller():
    from rider_bench.methods.rider.collection import policy_for_episode

    before = [policy_for_episode(i, actor_ready=False) for i in range(8)]
    assert "actor" not in before
    assert {"expert", "near_miss", "waypoint"} <= set(before)
    after = [policy_for_episode(i, actor_ready=True) for i in range(12)]
    assert after.count("actor") == 6
    assert {"expert", "near_miss", "waypoint"} <= set(after)


def test_open_loop_heads_learn_what_the_window_start_cannot_show(fitted):
    """The heads are fitted on D_v's open-loop latents against the labels k steps later: on the
    toy sequences the open-loop clearance loss must fall well below its starting value."""
    _, history, _ = fitted
    first = np.mean([h["open_head_clearance"] for h in history[:10]])
    last = np.mean([h["open_head_clearance"] for h in history[-10:]])
    assert last < 0.5 * first


def test_a_resumed_run_keeps_the_checkpoint_shapes_and_takes_the_code_training_settings():
    import dataclasses

    from rider_bench.methods.rider.config import RiderConfig

    saved = dataclasses.replace(RiderConfig(), latent_dim=16, actor_entropy=9e-3, kl_weight=0.7)
    current = dataclasses.replace(RiderConfig(), actor_entropy=3e-4)
    resumed = saved.with_training_settings_of(current)
    assert resumed.latent_dim == 16  # a shape: the checkpoint's networks are rebuilt as saved
    assert resumed.actor_entropy == 3e-4 and resumed.kl_weight == current.kl_weight  # the code's


def test_a_resumed_run_writes_where_it_resumed_unless_told_otherwise(tmp_path):
    from rider_bench.methods.rider.config import get_budget
    from rider_bench.methods.rider.planner import DEFAULT_CHECKPOINT
    from rider_bench.methods.rider.trainer import _default_paths, episode_folder

    full, run = get_budget("full"), tmp_path / "run.pt"
    assert _default_paths(full, None, run) == (run, tmp_path / "run_log.csv")  # not the shipped file
    assert episode_folder(_default_paths(full, None, run)[0]) == tmp_path / "run_episodes"
    # two runs of the same name in different folders keep separate episodes (a run once cleared
    # another's); the shipped run's stay out of the checkpoints folder, which is in git
    assert episode_folder(tmp_path / "a" / "rider.pt") != episode_folder(tmp_path / "b" / "rider.pt")
    assert episode_folder(DEFAULT_CHECKPOINT) == Path("results/scratch/rider_episodes")
    assert _default_paths(full, None)[0] == DEFAULT_CHECKPOINT
    assert _default_paths(full, tmp_path / "other.pt", run)[0] == tmp_path / "other.pt"


@pytest.mark.slow
@pytest.mark.parametrize("select", [False, True])
def test_stop_diagnosis_scores_every_command_from_the_shipped_checkpoint(select):
    from rider_bench.methods.rider.selection import RiderSelectPlanner
    from rider_bench.methods.rider.stop_diagnosis import COMMANDS, drive, score_frames

    planner, rec = drive("urban", seconds=4.0, checkpoint=None, select=select)
    assert isinstance(planner, RiderSelectPlanner) == select
    frames = list(range(rec.length - 5, rec.length))
    report = score_frames(planner, rec, frames)
    assert report["frames"] == rec.length and report["stopped_frames"] == 5
    assert set(report["commands"]) == set(COMMANDS)
    assert all(np.isfinite(v["return"]) and 0.0 <= v["p_fail_after_8"] <= 1.0
               for v in report["commands"].values())
    for v in report["commands"].values():  # the terms add up to the return (the critic's apart)
        terms = v["terms"]
        assert set(terms) == {"goal", "align", "obstacle", "failure", "critic"}
        assert sum(terms[k] for k in ("goal", "align", "obstacle", "failure")) == pytest.approx(
            v["return"], abs=0.01)
        assert terms["obstacle"] <= 0.0 and terms["failure"] <= 0.0
    assert len(report["actor_mean_normalised"]) == 2 and report["waypoint_distance_m"] > 0.0
    never_stopped = score_frames(planner, rec, [])  # a drive that never stood still: a report, no crash
    assert never_stopped["stopped_frames"] == 0 and never_stopped["commands"] == {}


def test_stop_diagnosis_drives_the_generated_world_it_is_given():
    from rider_bench.methods.rider.stop_diagnosis import drive
    from rider_bench.worlds.variants import load_variant

    starts = []
    for variant in (0, 1):
        _, rec = drive("urban", seconds=0.5, checkpoint=None, section="train", variant=variant)
        route = np.asarray(load_variant("urban", "train", variant).route)
        assert np.hypot(*(rec.arrays["pose"][0][:2] - route[0][:2])) < 2.0  # at that world's start
        starts.append(route[0][:2])
    assert np.hypot(*(starts[0] - starts[1])) > 5.0  # two different worlds


def test_residual_dynamics_starts_near_the_identity_and_older_checkpoints_load_as_direct():
    from rider_bench.methods.rider.dynamics import DynamicsInference

    torch.manual_seed(0)
    z = torch.randn(64, SMALL.latent_dim) * 3.0
    action = torch.rand(64, 2) * 2 - 1
    residual = DynamicsInference(replace(SMALL, dynamics_residual=True))(z, action).mean
    direct = DynamicsInference(replace(SMALL, dynamics_residual=False))(z, action).mean
    assert (residual - z).abs().mean() < 0.5 * (direct - z).abs().mean()
    old = {k: v for k, v in SMALL.to_dict().items() if k != "dynamics_residual"}
    assert RiderConfig.from_dict(old).dynamics_residual is False  # their D_v predicted z' itself
    assert RiderConfig().dynamics_residual is True


def _episodes_from(batch: SequenceBatch) -> list:
    from rider_bench.methods.rider.data import FRAME_KEYS, LABEL_KEYS, EpisodeRecord

    return [EpisodeRecord(arrays={k: getattr(batch, k)[b].numpy() for k in FRAME_KEYS + LABEL_KEYS},
                          reason="cut", reward=0.0, progress=0.0, policy="seed")
            for b in range(batch.shape[0])]


def test_dynamics_refit_on_frozen_latents_lowers_the_open_loop_head_loss(fitted):
    import copy

    from rider_bench.methods.rider import dynamics_refit as dr
    from rider_bench.methods.rider.checkpoint import RiderNetworks
    from rider_bench.methods.rider.data import ReplayBuffer

    model, _, _ = fitted
    rng = np.random.default_rng(3)
    train, held = ReplayBuffer(10**6), ReplayBuffer(10**6)
    for ep in _episodes_from(synthetic_batch(rng, 24, SMALL.window)):
        train.add(ep)
    for ep in _episodes_from(synthetic_batch(rng, 8, SMALL.window)):
        held.add(ep)
    nets = RiderNetworks(cfg=replace(SMALL, dynamics_residual=False), model=copy.deepcopy(model),
                         actor=Actor(SMALL), critic=Critic(SMALL))
    encoder_before = copy.deepcopy(nets.model.encoder.state_dict())
    replay = dr.LatentReplay(nets, train)
    held_replay = dr.LatentReplay(nets, held, spread=replay.spread)
    before = dr.held_out_report(nets, held_replay, 32)
    dr.residual_config(nets)
    dr.refit_dynamics(nets, replay, 200, np.random.default_rng(0), lr=3e-3, batch_windows=16)
    after = dr.held_out_report(nets, held_replay, 32)
    assert nets.model.dynamics.residual
    assert after["clearance"] < 0.8 * before["clearance"], (before, after)
    assert after["latent"] < before["latent"], (before, after)
    for k, v in nets.model.encoder.state_dict().items():  # T_u (and the heads) stay frozen
        assert torch.equal(v, encoder_before[k])


def test_close_range_report_bins_by_true_clearance_and_splits_by_what_the_camera_sees(monkeypatch):
    from types import SimpleNamespace

    from rider_bench.methods.rider import diagnostics
    from rider_bench.methods.rider.data import EpisodeRecord

    cfg = RiderConfig()
    cap = cfg.clearance_cap
    # Four frames: an obstacle 0.1 m ahead read right (camera sees it), the same read as free
    # (camera does not), 1.5 m read right, open ground read right.
    true_front = np.array([0.1, 0.1, 1.5, cap])
    read_front = np.array([0.1, cap, 1.5, cap])
    clearance = np.full((4, 8), cap, dtype=np.float32)
    clearance[:, 0] = true_front
    depth = np.full((4, 48, 64), 5.0, dtype=np.float32)
    depth[0, 5, 30] = 0.2  # above the horizon: the camera sees the obstacle only in the first frame
    depth[:, 40, :] = 0.5  # the ground in front of the bumper, in every frame
    rec = EpisodeRecord(arrays={"action": np.zeros((4, 2)), "clearance": clearance, "depth": depth},
                        reason="collision", reward=0.0, progress=0.0, policy="seed")
    pred = np.ones((4, 8), dtype=np.float32)
    pred[:, 0] = read_front / cap
    monkeypatch.setattr(diagnostics, "episode_latents", lambda nets, r: torch.as_tensor(pred))
    nets = SimpleNamespace(cfg=cfg, model=SimpleNamespace(state_heads=lambda z: SimpleNamespace(clearance=z)))
    rows = {(r["true_from_m"], r["camera"]): r for r in diagnostics.close_range_report(nets, [rec])}
    assert rows[(0.0, "sees")]["frames"] == 1 and rows[(0.0, "sees")]["misread"] == 0.0
    blind = rows[(0.0, "does not see")]
    assert blind["frames"] == 1 and blind["misread"] == 1.0
    assert blind["median_abs_error_m"] == pytest.approx(cap - 0.1)
    assert rows[(1.0, "does not see")]["frames"] == 1 and rows[(1.0, "does not see")]["misread"] == 0.0
    assert rows[(2.0, "does not see")]["frames"] == 1
    assert rows[(0.3, "sees")]["frames"] == 0 and np.isnan(rows[(0.3, "sees")]["misread"])


def test_near_miss_aims_at_the_obstacle_or_beside_it_on_either_side():
    from rider_bench.methods.rider.data import NearMissPolicy
    from rider_bench.planner import CAMERA_SHAPE, ELEVATION_SHAPE, LIDAR_SHAPE, Observation, RobotState, Task

    class OneObstacle:  # a post 10 m straight ahead of the robot
        def near(self, x, y, radius):
            return np.array([0])

        def nearest_points(self, x, y, idx):
            return np.array([[10.0, 0.0]])

        def surface_distances(self, x, y, idx):
            return np.array([np.hypot(10.0 - x, y)])

    task = Task(world="urban", section="train", waypoints=np.array([[20.0, 0.0]]), start_pose=np.zeros(3))
    zeros3 = np.zeros(3)
    obs = Observation(time=0.0, rgb=np.zeros((*CAMERA_SHAPE, 3), np.uint8),
                      depth=np.zeros(CAMERA_SHAPE, np.float32), lidar=np.zeros(LIDAR_SHAPE, np.float32),
                      elevation=np.zeros(ELEVATION_SHAPE, np.float32),
                      elevation_known=np.zeros(ELEVATION_SHAPE, bool),
                      state=RobotState(zeros3, zeros3, zeros3, zeros3, zeros3),
                      waypoint=np.array([20.0, 0.0]), goal=np.array([20.0, 0.0]))

    def first_turn(aim_offset: float, seed: int) -> float:
        policy = NearMissPolicy(OneObstacle(), np.random.default_rng(seed), aim_offset=aim_offset)
        policy.reset(task)
        return policy.act(obs).omega

    assert all(first_turn(0.0, seed) == 0.0 for seed in range(10))  # head-on
    turns = np.array([first_turn(1.2, seed) for seed in range(20)])
    assert (turns > 0).any() and (turns < 0).any()  # beside it, left and right
    # never more than 1.2 m beside a point 10 m away: |bearing| <= atan(0.12), omega = 2 x bearing
    assert np.all(np.abs(turns) <= 2 * np.arctan(0.12) + 1e-6)


def test_grid_coordinates_give_each_cell_its_place_and_older_checkpoints_load_without_them():
    from rider_bench.methods.rider.encoder import TraversabilityEncoder, footprint_coordinates
    from rider_bench.sim.danger import HALF_LENGTH

    coords = footprint_coordinates() * 8.0  # back to metres
    x, y, gap = coords
    assert gap[15:17, 15:17].eq(0).all()  # the four cells at the centre lie under the body
    assert x[31, 16] == pytest.approx(7.75) and y[16, 0] == pytest.approx(-7.75)
    assert gap[31, 16] == pytest.approx(7.75 - HALF_LENGTH)  # straight ahead: from the bumper
    assert gap.max() > gap[20, 16] > gap[17, 16]
    enc = TraversabilityEncoder(replace(SMALL, grid_coordinates=True))
    z = enc(torch.zeros(3, 4, 48, 64), torch.zeros(3, 2, 32, 32), torch.zeros(3, 15))
    assert z.mean.shape == (3, SMALL.latent_dim)
    assert "coordinates" not in enc.state_dict()  # rebuilt, not saved
    from rider_bench.methods.rider.checkpoint import RiderNetworks
    from rider_bench.methods.rider.config import ADDED_FIELDS

    assert RiderConfig().grid_local_clearance is True  # new runs have the cell scorer ...
    old = {k: v for k, v in SMALL.to_dict().items() if k not in ADDED_FIELDS}
    read = RiderConfig.from_dict(old)  # ... a checkpoint saved before the fields has none of them
    assert not (read.grid_coordinates or read.grid_sector_distances or read.grid_local_clearance)
    assert not any(k.startswith("local.") for k in RiderNetworks.create(read).model.encoder.state_dict())
    assert read.key_dict() == old  # the same networks: the same trial key as before the fields
    assert replace(read, grid_sector_distances=True).key_dict()["grid_sector_distances"] is True
    # Resuming it with today's code keeps its networks (the scorer stays off).
    assert read.with_training_settings_of(RiderConfig()).grid_local_clearance is False


def test_grid_sector_distances_read_the_nearest_tall_cell_of_each_sector():
    from rider_bench.methods.rider.encoder import (
        TraversabilityEncoder,
        footprint_coordinates,
        grid_sector_distances,
        sector_of_cells,
    )

    grid = torch.zeros(2, 2, 32, 32)
    grid[:, 1] = 1.0  # every cell known
    grid[0, 0, 18, 16] = 1.0  # a 1-m post 1.25 m ahead, 0.25 m left of the centre: 0.5 m from the bumper
    grid[0, 0, 16, 22] = 0.2  # a 0.2-m kerb on the left: too low to count
    grid[1, 0, 18, 16] = 1.0
    grid[1, 1, 18, 16] = 0.0  # the same post, in a cell not seen: no obstacle
    gap = footprint_coordinates()[2] * 8.0
    out = grid_sector_distances(grid, gap, sector_of_cells(), cap=5.0, tall=0.3) * 5.0
    assert out[0, 0] == pytest.approx(0.5) and torch.all(out[0, 1:] == 5.0)
    assert torch.all(out[1] == 5.0)
    enc = TraversabilityEncoder(replace(SMALL, grid_sector_distances=True))
    assert enc(torch.zeros(2, 4, 48, 64), grid, torch.zeros(2, 15)).mean.shape == (2, SMALL.latent_dim)


def test_local_clearance_scores_cells_and_fits_the_labels_through_its_own_loss():
    from rider_bench.methods.rider.encoder import LocalClearance

    cfg = replace(SMALL, grid_local_clearance=True)
    model = WorldModel(cfg)
    batch = synthetic_batch(np.random.default_rng(0), 4, cfg.window)
    losses = world_model_losses(model, batch, cfg, None)
    assert "local_clearance" in losses and torch.isfinite(losses["local_clearance"])
    # The scorer's loss is in the objective, at the clearance weight: the total without it is
    # what the same model gives with the loss left out.
    without = world_model_losses(model, batch, replace(cfg, clearance_weight=0.0), None)
    clearance_terms = losses["head_clearance"] + cfg.open_loop_head_weight * losses["open_head_clearance"]
    assert (losses["total"] - without["total"]).item() == pytest.approx(
        (cfg.clearance_weight * (clearance_terms + losses["local_clearance"])).item(), rel=1e-4, abs=1e-6)
    model.zero_grad()
    losses["local_clearance"].backward()
    assert model.encoder.local.net[0].weight.grad.abs().sum() > 0  # and reaches its weights
    # The read-out: a cell scored as obstacle 1.25 m ahead counts at its footprint distance (0.5 m).
    logits = torch.full((1, 1, 32, 32), -20.0)  # open ground everywhere ...
    logits[0, 0, 18, 16] = 20.0  # ... but one cell, 1.25 m ahead and 0.25 m left of the centre
    scorer = LocalClearance(cap=5.0)
    scorer.net = torch.nn.Conv2d(2, 1, 1)  # passes the first channel through as the logits
    with torch.no_grad():
        scorer.net.weight.copy_(torch.tensor([1.0, 0.0]).reshape(1, 2, 1, 1))
        scorer.net.bias.zero_()
    with torch.no_grad():
        scored = scorer(torch.cat([logits, torch.zeros_like(logits)], dim=1)) * 5.0
    assert scored[0, 0] == pytest.approx(0.5, abs=1e-3)
    assert torch.allclose(scored[0, 1:], torch.full((7,), 5.0), atol=1e-3)


def test_collision_foresight_reads_the_arc_danger_beside_the_continuation_head_as_rehearsals_do():
    from rider_bench.methods.rider.checkpoint import RiderNetworks
    from rider_bench.methods.rider.diagnostics import collision_foresight

    rng = np.random.default_rng(3)
    crashes = _episodes_from(synthetic_batch(rng, 2, 16))
    for rec in crashes:
        rec.reason = "collision"
    off = collision_foresight(RiderNetworks.create(replace(SMALL, arc_danger_time=0.0)), crashes)
    assert off["collisions"] == 2
    head_only = off["share_p_fail_over_half_from_k_before"]
    assert off["share_rehearsal_p_fail_over_half_from_k_before"] == head_only
    nets = RiderNetworks.create(replace(SMALL, arc_danger_time=0.8))
    last = [m for m in nets.model.heads.ttc.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():  # a TTC head that reads every arc as already touching
        last.weight.zero_()
        last.bias.fill_(-20.0)
    on = collision_foresight(nets, crashes)
    assert on["share_rehearsal_p_fail_over_half_from_4_to_6_before"] == 1.0


def test_quick_training_runs_with_the_measured_switches_on_and_the_checkpoint_keeps_them(tmp_path):
    """The rehearsal switches and the band-balanced TTC loss (off in the shipped checkpoint),
    given as `--set` settings, through the whole trainer: the mirror term's second encoder pass,
    rehearsals without the continuation head, the swept map read from the sweep head (its labels
    recorded, its loss fitted), the pooled TTC bands."""
    from rider_bench.methods.rider import trainer
    from rider_bench.methods.rider.checkpoint import load_checkpoint
    from rider_bench.methods.rider.planner import RiderPlanner
    from rider_bench.sim.episode import run_trial
    from rider_bench.trial import EpisodeConfig
    from rider_bench.worlds.testing import flat_world

    switches = {"actor_mirror_weight": 1.0, "continuation_head_in_rehearsal": False,
                "swept_contact_margin": 0.5, "ttc_band_balanced": True, "sweep_head": True,
                "swept_map": "sweeps"}
    ckpt = trainer.train(world=flat_world(route_length=20.0), budget="quick", out=tmp_path / "r.pt",
                         progress=False, settings=switches)
    cfg = load_checkpoint(ckpt).cfg
    assert {k: getattr(cfg, k) for k in switches} == switches
    with pytest.raises(UserError, match="keeps its own value"):  # a resumed run keeps what it was saved with
        trainer.train(world=flat_world(route_length=20.0), budget="quick", out=tmp_path / "r2.pt",
                      progress=False, resume=ckpt, settings={"swept_contact_margin": 1.0})
    result = run_trial(flat_world(route_length=6.0), RiderPlanner(checkpoint=ckpt),
                       EpisodeConfig(max_time=3.0), seed=0)
    assert result.reason not in ("planner_error", "planner_timeout"), result.error


def test_band_balanced_ttc_loss_weighs_each_band_alike():
    """One command 0.2 s from contact among 99 at the cap: the band-balanced loss is the mean of the
    two bands' errors (plain MSE would give the one error a weight of 1 in 100)."""
    target = torch.tensor([0.2] + [3.0] * 99)
    error = torch.tensor([0.6] + [0.1] * 99)
    assert float(band_balanced_mse(error, target)) == pytest.approx((0.36 + 0.01) / 2)


def test_rider_settings_are_checked_by_name_and_type():
    cfg = RiderConfig().with_settings({"ttc_band_balanced": True, "kl_weight": 1, "horizon": 10})
    assert cfg.ttc_band_balanced is True and cfg.kl_weight == 1.0 and cfg.horizon == 10
    for bad, fragment in [({"horizon": 2.5}, "takes a int"), ({"horizon": True}, "takes a int"),
                          ({"kl_wieght": 0.1}, "did you mean 'kl_weight'")]:
        with pytest.raises(UserError, match=fragment):
            RiderConfig().with_settings(bad)


def test_a_fresh_full_run_takes_its_budgets_settings_and_a_resumed_run_its_checkpoints():
    """`--budget full` trains with rendered frames without a `--set` (the shipped design), `--set`
    still overrides them, a quick run renders nothing, and a resumed run is given none of them (both
    are shape fields, which its checkpoint keeps, so an older run resumes as it was)."""
    from rider_bench.methods.rider import config, trainer

    full = config.BUDGETS["full"]
    assert trainer.run_settings(full, {}, resumed=False) == {"rendered_frames": 100_000,
                                                             "rendered_pretrain_updates": 500}
    assert trainer.run_settings(full, {"rendered_frames": 0}, resumed=False)["rendered_frames"] == 0
    assert trainer.run_settings(full, {"gamma": 0.97}, resumed=True) == {"gamma": 0.97}
    assert trainer.run_settings(config.BUDGETS["quick"], {}, resumed=False) == {}
    fresh = RiderConfig().with_settings(trainer.run_settings(full, {}, resumed=False))
    assert fresh.rendered_frames == 100_000


def test_step_channel_reads_a_trench_lip_and_a_wall_foot_alike():
    from rider_bench.methods.rider.encoder import TraversabilityEncoder, step_heights

    flat = torch.zeros(1, 2, 32, 32)
    flat[:, 1] = 1.0  # all known, all at ground level
    wall, trench = flat.clone(), flat.clone()
    wall[0, 0, 24:, :] = 0.8  # cells from row 24 on stand 0.8 above the ground
    trench[0, 0, 24:, :] = -0.8  # ... or lie 0.8 below it
    trench[0, 1, 26:, :] = 0.0  # and the trench floor beyond its lip is unseen
    assert step_heights(flat).abs().max() == 0
    for scene in (wall, trench):
        steps = step_heights(scene)[0, 0]
        assert steps[23, 10] == pytest.approx(0.8) and steps[24, 10] == pytest.approx(0.8)  # both sides
        assert steps[20, 10] == 0  # two cells before the edge: flat
    assert step_heights(trench)[0, 0, 28:].abs().max() == 0  # unknown cells carry no step
    for mode, channels in (("beside", 3), ("instead", 2)):
        enc = TraversabilityEncoder(replace(SMALL, grid_steps=mode, grid_local_clearance=True))
        grid = enc.grid_input(trench)
        assert grid.shape == (1, channels, 32, 32) and enc.local.in_channels == channels
        assert torch.equal(grid[:, channels - 1 if mode == "beside" else 0], step_heights(trench)[:, 0])
        z, local = enc(torch.zeros(1, 4, 48, 64), trench, torch.zeros(1, 15), with_local=True)
        assert z.mean.shape == (1, SMALL.latent_dim) and local.shape == (1, 8)
    saved_before = {k: v for k, v in SMALL.to_dict().items() if k != "grid_steps"}
    assert RiderConfig.from_dict(saved_before).grid_steps == "off"  # a checkpoint without the field
    with pytest.raises(ValueError, match="grid_steps"):
        replace(SMALL, grid_steps="both")
