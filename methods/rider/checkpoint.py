"""Saving and loading RIDER checkpoints: state dicts + config dict + a format version.

Saved so that `torch.load(weights_only=True)` reads them (tensors, numbers, strings, lists,
dicts only). A wrong version or a shape mismatch is a one-line `UserError`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import torch

from rider_bench.errors import UserError

from .behavior import Actor, Critic
from .config import CHECKPOINT_FORMAT, RiderConfig
from .world_model import WorldModel


@dataclass
class RiderNetworks:
    cfg: RiderConfig
    model: WorldModel
    actor: Actor
    critic: Critic
    meta: dict = field(default_factory=dict)  # what the training did (budget, episodes, steps, minutes)
    # Further (actor, critic) pairs fitted on the same frozen world model (`rider-ensemble`); the
    # pair above is the first member. Empty for a single-actor checkpoint.
    ensemble: list[tuple[Actor, Critic]] = field(default_factory=list)

    def members(self) -> list[tuple[Actor, Critic]]:
        """Every behaviour learner of the checkpoint, the primary one first."""
        return [(self.actor, self.critic), *self.ensemble]

    @classmethod
    def create(cls, cfg: RiderConfig, seed: int = 0) -> RiderNetworks:
        # Initialisation draws from torch's global RNG; fork it so the caller's state is untouched.
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            return cls(cfg=cfg, model=WorldModel(cfg), actor=Actor(cfg), critic=Critic(cfg))


def save_checkpoint(nets: RiderNetworks, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": CHECKPOINT_FORMAT,
        "method": "rider",
        "config": nets.cfg.to_dict(),
        "encoder": nets.model.encoder.state_dict(),
        "dynamics": nets.model.dynamics.state_dict(),
        "heads": nets.model.heads.state_dict(),
        "actor": nets.actor.state_dict(),
        "critic": nets.critic.state_dict(),
        "meta": nets.meta,
    }
    if nets.ensemble:  # absent for one actor: such a checkpoint stays byte-for-byte what it was
        payload["ensemble"] = [{"actor": a.state_dict(), "critic": c.state_dict()} for a, c in nets.ensemble]
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    os.replace(tmp, path)  # atomic: a killed run never leaves a half-written checkpoint
    return path


def load_checkpoint(path: str | Path) -> RiderNetworks:
    path = Path(path)
    if not path.is_file():
        raise UserError(f"RIDER checkpoint not found: {path} (train one with `rider-bench train rider`)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the same user mistake
        raise UserError(f"cannot read RIDER checkpoint {path}: {type(exc).__name__}") from None
    if not isinstance(payload, dict) or payload.get("method") != "rider":
        raise UserError(f"{path} is not a RIDER checkpoint")
    if payload.get("format") != CHECKPOINT_FORMAT:
        raise UserError(f"RIDER checkpoint {path} has format {payload.get('format')}, this code reads "
                        f"{CHECKPOINT_FORMAT}; retrain with `rider-bench train rider`")
    cfg = RiderConfig.from_dict(payload["config"])
    nets = RiderNetworks.create(cfg)
    try:
        nets.model.encoder.load_state_dict(payload["encoder"])
        nets.model.dynamics.load_state_dict(payload["dynamics"])
        nets.model.heads.load_state_dict(payload["heads"])
        nets.actor.load_state_dict(payload["actor"])
        nets.critic.load_state_dict(payload["critic"])
        for saved in payload.get("ensemble", []):
            actor, critic = Actor(cfg), Critic(cfg)
            actor.load_state_dict(saved["actor"])
            critic.load_state_dict(saved["critic"])
            nets.ensemble.append((actor, critic))
    except (RuntimeError, KeyError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserError(f"RIDER checkpoint {path} does not match the networks: {first[:160]}") from None
    nets.meta = dict(payload.get("meta", {}))
    for module in (nets.model, *(m for pair in nets.members() for m in pair)):
        module.eval()
    return nets
