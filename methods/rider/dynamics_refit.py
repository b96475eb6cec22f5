"""D_v refitted on T_u's frozen latents: the last phase of training before the final behaviour fit.

In the rounds, D_v learns beside T_u and the heads from windows that pass every frame through
the encoder. Measured on the 16 Dec run (docs/rider.md): its open-loop clearance loss stayed at
about 0.26 (against 0.05 for the encoder's own latents) whatever the KL weight or learning rate
of 25 more minutes of joint fitting, and one open-loop step already lost 42 % of the clearance
variance. Here T_u and the heads are frozen and every replay frame is encoded once, so D_v trains
on latent windows alone (no convolutions: about 10x the updates per minute). D_v's loss is
where rehearsals use it: the frozen heads read on its open-loop latents k = 1..L-1 against the true
labels at k, plus the squared error to T_u's latent at k (each dimension scaled by its spread
over the replay), which keeps the rollout on the encoder's manifold. D_v's std is not fitted
(rehearsals and execution read its mean).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from .checkpoint import RiderNetworks
from .data import LABEL_KEYS, ReplayBuffer
from .diagnostics import episode_latents
from .dynamics import DynamicsInference
from .losses import SequenceBatch, _head_losses, head_weights


class LatentReplay:
    """The replay's episodes with their latents; windows drawn as `ReplayBuffer.sample` draws them."""

    def __init__(self, nets: RiderNetworks, buffer: ReplayBuffer, progress=None,
                 spread: torch.Tensor | None = None) -> None:
        self.buffer = buffer
        self.latents: dict[int, torch.Tensor] = {}
        for episode in buffer.episodes:
            self.latents[id(episode)] = episode_latents(nets, episode)
            if progress is not None:
                progress()
        if spread is None:  # per-dimension scale of the latent error (a held-out set takes the train's)
            spread = torch.cat(list(self.latents.values())).std(0).clamp_min(1e-3)
        self.spread = spread

    def sample(self, batch: int, length: int, rng: np.random.Generator) -> tuple[torch.Tensor, SequenceBatch]:
        """-> (latents (B, L, q), the windows' labels; their image fields are left empty)."""
        picks = self.buffer.pick_windows(batch, length, rng)
        z = torch.stack([self.latents[id(ep)][s:s + length] for ep, s in picks])
        labels = {k: torch.from_numpy(np.stack([ep.arrays[k][s:s + length] for ep, s in picks])).float()
                  for k in LABEL_KEYS}
        empty = torch.empty(0)
        return z, SequenceBatch(rgb=empty, depth=empty, elevation=empty, known=empty, state=empty,
                                waypoint=empty, **labels)


def open_loop_losses(nets: RiderNetworks, z: torch.Tensor, batch: SequenceBatch,
                     spread: torch.Tensor) -> dict[str, torch.Tensor]:
    """D_v rolled from each window's first latent with the recorded commands: the frozen heads'
    losses on its latents k = 1..L-1 and the scaled latent error to T_u's."""
    model, cfg = nets.model, nets.cfg
    z_open, rolled = z[:, 0], []
    for t in range(1, z.shape[1]):
        z_open = model.dynamics(z_open, batch.action[:, t - 1]).mean
        rolled.append(z_open)
    rolled_t = torch.stack(rolled, dim=1)
    heads = _head_losses(model, rolled_t, batch, slice(1, z.shape[1]), cfg)
    latent = ((rolled_t - z[:, 1:]) / spread).pow(2).mean()
    return {"latent": latent, **heads}


def refit_dynamics(nets: RiderNetworks, replay: LatentReplay, updates: int, rng: np.random.Generator,
                   lr: float = 1e-3, batch_windows: int = 64, latent_weight: float = 0.5, fresh: bool = True,
                   progress=None) -> list[dict]:
    """Fit D_v (a new one if `fresh`, with the config's residual flag) for `updates` steps;
    T_u and the heads stay as they are. -> per-update loss rows."""
    cfg = nets.cfg
    if fresh:
        nets.model.dynamics = DynamicsInference(cfg)
    dynamics = nets.model.dynamics
    opt = torch.optim.Adam(dynamics.parameters(), lr=lr)
    weights = head_weights(cfg)
    nets.model.requires_grad_(False)
    dynamics.requires_grad_(True).train()
    rows = []
    try:
        for _ in range(updates):
            z, batch = replay.sample(batch_windows, cfg.window, rng)
            losses = open_loop_losses(nets, z, batch, replay.spread)
            heads = sum(w * losses[k] for k, w in weights.items() if k in losses)
            total = latent_weight * losses["latent"] + heads
            opt.zero_grad()
            total.backward()
            torch.nn.utils.clip_grad_norm_(dynamics.parameters(), cfg.grad_clip)
            opt.step()
            rows.append({"total": float(total.detach()), **{k: float(v.detach()) for k, v in losses.items()}})
            if progress is not None:
                progress()
    finally:
        nets.model.requires_grad_(True)
        nets.model.eval()
    return rows


@torch.no_grad()
def held_out_report(nets: RiderNetworks, replay: LatentReplay, windows: int, seed: int = 0) -> dict:
    """Mean open-loop losses on `windows` windows drawn with a fixed seed (for before/after)."""
    z, batch = replay.sample(windows, nets.cfg.window, np.random.default_rng(seed))
    return {k: round(float(v), 4) for k, v in open_loop_losses(nets, z, batch, replay.spread).items()}


def residual_config(nets: RiderNetworks) -> None:
    """Switch a loaded (older) checkpoint's config to the residual D_v before a fresh refit."""
    nets.cfg = dataclasses.replace(nets.cfg, dynamics_residual=True)
    nets.model.cfg = nets.cfg
