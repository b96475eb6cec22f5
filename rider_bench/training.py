"""Trainers: what `rider-bench train NAME` runs, registered like planners.

A trainer is any object with `budgets` (the names `--budget` accepts), `default_budget` and
`train(world, section, budget, out, seed, progress) -> Path` (the checkpoint written); one that
can continue an interrupted run also has `resumable = True` and takes `resume` (a checkpoint) and
`reset_actor` keywords; one whose settings can be changed per run has `configurable = True` and
takes `settings` ({name: value}, from `--set NAME=VALUE`). It is
found through the entry-point group `rider_bench.trainers` (the built-ins are registered the
same way, in this project's pyproject.toml), so a plugin that ships a planner can ship its
trainer too. :class:`Trainer` is a ready-made one.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from rider_bench.errors import UserError
from rider_bench.registry import registered
from rider_bench.suggest import unknown

ENTRY_POINT_GROUP = "rider_bench.trainers"

TrainFunction = Callable[..., Path]  # (world, section, budget, out, seed, progress) -> checkpoint path


class TrainerProtocol(Protocol):
    budgets: tuple[str, ...]
    default_budget: str

    def train(self, world: str, section: str, budget: str, out: Path | None, seed: int,
              progress: bool) -> Path: ...


@dataclass(frozen=True)
class Trainer:
    """A trainer from a train function and the budgets it knows (`default_budget` among them)."""

    budgets: tuple[str, ...]
    run: TrainFunction
    default_budget: str = "full"
    resumable: bool = False  # run() takes resume= and reset_actor= (rider's trainer)
    configurable: bool = False  # run() takes settings= (rider's trainer: RiderConfig fields)

    def __post_init__(self) -> None:
        if self.default_budget not in self.budgets:
            raise ValueError(f"default budget {self.default_budget!r} is not one of {self.budgets}")

    def train(self, world: str, section: str, budget: str, out: Path | None, seed: int,
              progress: bool, **extra) -> Path:
        return self.run(world=world, section=section, budget=budget, out=out, seed=seed, progress=progress,
                        **extra)


def trainer_names() -> list[str]:
    return sorted(registered(ENTRY_POINT_GROUP))


def find_trainer(name: str) -> TrainerProtocol:
    """The trainer registered as `name`; an unknown or broken one is a one-line UserError."""
    found = registered(ENTRY_POINT_GROUP)
    if name not in found:
        raise UserError(unknown("method", name, sorted(found)))
    try:
        trainer = found[name].load()
    except Exception as exc:  # a plugin that does not import must not crash the CLI
        raise UserError(f"method '{name}' is unavailable: {type(exc).__name__}: {exc}") from None
    if not callable(getattr(trainer, "train", None)) or not getattr(trainer, "budgets", None):
        raise UserError(f"method '{name}' ({found[name].value}) is not a trainer (it needs budgets and "
                        "train())")
    return trainer


def chosen_budget(name: str, trainer: TrainerProtocol, budget: str | None) -> str:
    """`budget`, or the trainer's default; one it does not know is a one-line UserError."""
    if budget is None:
        return getattr(trainer, "default_budget", None) or trainer.budgets[-1]
    if budget not in trainer.budgets:
        raise UserError(unknown(f"budget for {name}", budget, trainer.budgets))
    return budget


def resume_settings(name: str, trainer: TrainerProtocol, resume: Path | None, reset_actor: bool) -> dict:
    """The keywords that continue an interrupted run, checked: only a resumable trainer takes
    them, and the checkpoint must exist."""
    if resume is None:
        if reset_actor:
            raise UserError("--reset-actor needs --resume CHECKPOINT")
        return {}
    if not getattr(trainer, "resumable", False):
        raise UserError(f"method '{name}' cannot resume a run (train it again from the start)")
    if not resume.is_file():
        raise UserError(f"--resume checkpoint {resume} not found")
    return {"resume": resume, "reset_actor": reset_actor}


def config_settings(name: str, trainer: TrainerProtocol, pairs: list[str]) -> dict:
    """`--set NAME=VALUE` pairs as the `settings` keyword, checked: only a configurable trainer
    takes them, and each needs a name and a value. A value is read as JSON (true, 0.5, "text"),
    else kept as text; the trainer checks names and types against its own settings."""
    if not pairs:
        return {}
    if not getattr(trainer, "configurable", False):
        raise UserError(f"method '{name}' takes no --set settings")
    settings = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise UserError(f"--set {pair!r}: expected NAME=VALUE")
        try:
            settings[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            settings[key.strip()] = value
    return {"settings": settings}
