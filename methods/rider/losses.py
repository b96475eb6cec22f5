"""Loss terms as named dicts: eq. (1) plus the head losses, and eq. (3)'s actor and critic.

Every function returns {name: scalar tensor}; "total" is what the optimiser steps on.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F

from .config import RiderConfig
from .features import encoder_inputs
from .heads import OBSTACLE_REWARD_FLOOR
from .latent import Gaussian, kl_divergence
from .world_model import WorldModel


@dataclass
class SequenceBatch:
    """B windows of L consecutive steps. Frame t's labels describe the state at frame t;
    action[t] is the command applied after frame t (normalised); motion[t] the displacement it caused."""

    rgb: torch.Tensor  # (B, L, 48, 64, 3) uint8
    depth: torch.Tensor  # (B, L, 48, 64)
    elevation: torch.Tensor  # (B, L, 32, 32)
    known: torch.Tensor  # (B, L, 32, 32) bool
    state: torch.Tensor  # (B, L, 15)
    waypoint: torch.Tensor  # (B, L, 2)
    action: torch.Tensor  # (B, L, 2) in [-1, 1]
    motion: torch.Tensor  # (B, L, 3) normalised displacement
    motion_mask: torch.Tensor  # (B, L) 1 where the next frame exists
    clearance: torch.Tensor  # (B, L, 8) metres
    obstacle: torch.Tensor  # (B, L) eq. (2) r_obs label
    failure: torch.Tensor  # (B, L) 1 where contact follows within cfg.failure_horizon frames
    contact: torch.Tensor  # (B, L) 1 at the frame where the trial failed
    ttc: torch.Tensor  # (B, L) time to collision along action[t]'s arc / cfg.ttc_cap
    speed: torch.Tensor  # (B, L) m/s
    # (B, L, K, 2) random normalised commands at frame t and (B, L, K) their time to collision
    # along their own arcs / cfg.ttc_cap (data.probe_labels); None in batches built without them
    probe_action: torch.Tensor | None = None
    probe_ttc: torch.Tensor | None = None
    sweeps: torch.Tensor | None = None  # (B, L, 24) footprint sweep clearances, metres; None when absent

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.action.shape[:2])  # type: ignore[return-value]


# Time-to-collision bands (seconds; the last holds the cap) that `ttc_band_balanced` weighs alike.
TTC_BAND_EDGES = (0.5, 1.0, 2.0, 2.99)


def band_balanced_mse(error: torch.Tensor, target_seconds: torch.Tensor) -> torch.Tensor:
    """The mean over TTC bands (`TTC_BAND_EDGES`) of each band's mean squared error: every band
    present carries the same weight, however many commands fall in it. Why: most commands read
    the cap (88 % on the arc-danger run's replay), and plain MSE taught the head to read it almost
    everywhere (true < 0.25 s read 0.88 s; docs/rider.md, "The TTC head regresses to its cap")."""
    band = torch.bucketize(target_seconds, torch.tensor(TTC_BAND_EDGES, dtype=target_seconds.dtype))
    weight = 1.0 / torch.bincount(band, minlength=len(TTC_BAND_EDGES) + 1).float()[band]
    return (weight * error.pow(2)).sum() / weight.sum()


def kl_warmup_scale(update: int, cfg: RiderConfig) -> float:
    """Linear warm-up of the KL weight: the heads first put information into z, then the KL
    shapes it (a full KL weight from step 0 collapses z toward the untrained prior)."""
    return 1.0 if cfg.kl_warmup <= 0 else min(1.0, update / cfg.kl_warmup)


def _head_losses(model: WorldModel, z: torch.Tensor, batch: SequenceBatch, sl: slice,
                 cfg: RiderConfig) -> dict[str, torch.Tensor]:
    """Head losses for latents z (B, T, q) standing for frames `sl` of the batch."""
    out = model.state_heads(z)
    clear_target = (batch.clearance[:, sl] / cfg.clearance_cap).clamp(0.0, 1.0)
    obstacle_target = batch.obstacle[:, sl].clamp(min=OBSTACLE_REWARD_FLOOR)
    # Failure frames are rarer: BCE on "failed" (logit = -continuation) with a positive-class weight.
    pos_weight = torch.tensor(cfg.continuation_pos_weight)
    cont = F.binary_cross_entropy_with_logits(-out.continuation_logit, batch.failure[:, sl],
                                              pos_weight=pos_weight)
    motion_pred = model.heads.motion_step(z, batch.action[:, sl])
    mask = batch.motion_mask[:, sl]
    denom = mask.sum().clamp_min(1.0)
    motion = ((motion_pred - batch.motion[:, sl]).pow(2).sum(-1) * mask).sum() / denom
    valid = mask > 0
    taken_error = (model.heads.time_to_collision(z, batch.action[:, sl]) - batch.ttc[:, sl])[valid]
    taken_target = batch.ttc[:, sl][valid]
    probe_error = probe_target = torch.zeros(0)
    if batch.probe_action is not None and batch.probe_action.shape[2] > 0:
        probes = batch.probe_action[:, sl]
        z_k = z.unsqueeze(2).expand(-1, -1, probes.shape[2], -1)
        probe_target = batch.probe_ttc[:, sl].reshape(-1)
        probe_error = model.heads.time_to_collision(z_k, probes).reshape(-1) - probe_target
    if cfg.ttc_band_balanced:  # the taken and the probe commands pooled, each band weighted alike
        ttc = band_balanced_mse(torch.cat([taken_error, probe_error]),
                                torch.cat([taken_target, probe_target]) * cfg.ttc_cap)
    else:  # the taken commands' mean squared error plus the probes'
        ttc = taken_error.pow(2).sum() / denom + (probe_error.pow(2).mean() if probe_error.numel() else 0.0)
    losses = {
        "motion": motion,
        "clearance": F.mse_loss(out.clearance, clear_target) * 8.0,
        "obstacle": F.huber_loss(out.obstacle, obstacle_target),
        "continuation": cont,
        "speed": F.mse_loss(out.speed, batch.speed[:, sl] / cfg.max_speed),
        "ttc": ttc,
    }
    if out.sweeps is not None and batch.sweeps is not None:  # scaled as the 8 sectors' loss
        sweep_target = (batch.sweeps[:, sl] / cfg.clearance_cap).clamp(0.0, 1.0)
        losses["sweeps"] = F.mse_loss(out.sweeps, sweep_target) * 8.0
    return losses


def _local_clearance_loss(local: torch.Tensor, batch: SequenceBatch, cfg: RiderConfig) -> torch.Tensor:
    """The encoder's cell scorer (`grid_local_clearance`) against the batch's clearance labels,
    scaled as the 8 sectors' head loss."""
    target = (batch.clearance / cfg.clearance_cap).clamp(0.0, 1.0)
    return F.mse_loss(local.reshape(target.shape), target) * 8.0


def head_weights(cfg: RiderConfig) -> dict[str, float]:
    """Each head loss's weight in the world-model objective (and in the D_v refit); a head whose
    loss a batch lacks (the sweeps, on episodes recorded before them) adds nothing."""
    return {"motion": cfg.motion_weight, "clearance": cfg.clearance_weight,
            "obstacle": cfg.obstacle_weight, "continuation": cfg.continuation_weight,
            "speed": cfg.speed_weight, "ttc": cfg.ttc_weight, "sweeps": cfg.clearance_weight}


def world_model_losses(model: WorldModel, batch: SequenceBatch, cfg: RiderConfig,
                       generator: torch.Generator | None, kl_scale: float = 1.0) -> dict[str, torch.Tensor]:
    """Eq. (1) over windows of L steps (one-step and open-loop KL), minus the entropy term,
    plus the head losses on T_u's latents and on D_v's open-loop latents. z is read as the
    Gaussians' means (the deterministic path); the std enters only the KL. `kl_scale` in
    [0, 1] is the warm-up factor on the KL weight (see `kl_warmup_scale`)."""
    del generator  # nothing is sampled: heads, rehearsals and execution read the means
    b, length = batch.shape
    image, grid, state = encoder_inputs(batch.rgb, batch.depth, batch.elevation, batch.known, batch.state,
                                        cfg.depth_range, cfg.elevation_scale)
    post_flat, local = model.encoder(image, grid, state, with_local=True)
    post = Gaussian(post_flat.mean.reshape(b, length, -1), post_flat.std.reshape(b, length, -1))
    z_post = post.mean
    # Eq. (1)'s KL trains D_v toward T_u and nothing else: T_u's side and D_v's inputs are
    # detached. Measured on the toy sequences (tests/test_rider.py): with gradient into T_u the
    # clearance head's error stayed at 0.85-0.97 of a constant predictor's after 150 updates, and
    # 0.04 without; the KL made z predictable by dropping what a new frame shows.
    z_in = z_post.detach()
    post_target = post.detach()
    # One-step prior: D_v(z_{t-1} from T_u, a_{t-1}) vs T_u at t.
    prior1 = model.dynamics(z_in[:, :-1], batch.action[:, :-1])
    post_next = Gaussian(post_target.mean[:, 1:], post_target.std[:, 1:])
    kl_one = kl_divergence(post_next, prior1).clamp_min(cfg.free_nats).mean()
    # Open loop, eq. (1) as written: z~ rolled by D_v from the window's first frame; the heads
    # read the same latents against the true labels k steps on, where rehearsals read them.
    z_open = z_in[:, 0]
    kl_open_terms, open_latents = [], []
    for t in range(1, length):
        prior_t = model.dynamics(z_open, batch.action[:, t - 1])
        post_t = Gaussian(post_target.mean[:, t], post_target.std[:, t])
        kl_open_terms.append(kl_divergence(post_t, prior_t).clamp_min(cfg.free_nats))
        z_open = prior_t.mean
        open_latents.append(z_open)
    kl_open = torch.stack(kl_open_terms, dim=1).mean()
    entropy = post.entropy().mean()
    heads_post = _head_losses(model, z_post, batch, slice(0, length), cfg)
    heads_open = _head_losses(model, torch.stack(open_latents, dim=1), batch, slice(1, length), cfg)
    weights = head_weights(cfg)
    head_total = sum(weights[k] * (heads_post[k] + cfg.open_loop_head_weight * heads_open[k])
                     for k in weights if k in heads_post)
    kl_total = kl_scale * cfg.kl_weight * (kl_one + cfg.overshoot_weight * kl_open)
    total = kl_total - cfg.entropy_weight * entropy + head_total
    with torch.no_grad():
        raw_kl = kl_divergence(post_next, prior1).mean()
    losses = {"total": total, "kl": kl_one, "kl_open": kl_open, "kl_raw": raw_kl, "entropy": entropy}
    if local is not None:  # the cell scorer's own fit to the clearance labels
        losses["local_clearance"] = _local_clearance_loss(local, batch, cfg)
        losses["total"] = total + cfg.clearance_weight * losses["local_clearance"]
    losses.update({f"head_{k}": v for k, v in heads_post.items()})
    losses.update({f"open_head_{k}": v for k, v in heads_open.items()})
    return losses


# The head losses a rendered frame has labels for (rendered.py): no motion, no continuation.
FRAME_HEADS = ("clearance", "obstacle", "speed", "ttc", "sweeps")


def frame_head_losses(model: WorldModel, batch: SequenceBatch, cfg: RiderConfig) -> dict[str, torch.Tensor]:
    """T_u and the heads on single frames cast without physics (`rendered.RenderedSet.sample`):
    the heads that read a frame, on T_u's posterior mean, with the world model's head weights.
    Nothing here reaches D_v: the frames have no dynamics to teach."""
    b, length = batch.shape
    image, grid, state = encoder_inputs(batch.rgb, batch.depth, batch.elevation, batch.known, batch.state,
                                        cfg.depth_range, cfg.elevation_scale)
    post, local = model.encoder(image, grid, state, with_local=True)
    z = post.mean.reshape(b, length, -1)
    heads = _head_losses(model, z, batch, slice(0, length), cfg)
    weights = head_weights(cfg)
    losses = {f"frame_{k}": heads[k] for k in FRAME_HEADS if k in heads}
    total = sum(weights[k] * heads[k] for k in FRAME_HEADS if k in heads)
    if local is not None:
        losses["frame_local_clearance"] = _local_clearance_loss(local, batch, cfg)
        total = total + cfg.clearance_weight * losses["frame_local_clearance"]
    losses["total"] = total
    return losses
