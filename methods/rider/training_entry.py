"""`rider-bench train rider`: RIDER's trainer registered in the entry-point group rider_bench.trainers.

An adapter only: the budgets are rider/config.py's BUDGETS and the training is rider/trainer.py's
train(world, section, budget, out, seed, progress, resume, reset_actor, settings), imported when a
training starts.
"""

from __future__ import annotations

from pathlib import Path

from rider_bench.training import Trainer

from .config import BUDGETS


def _train(**settings) -> Path:
    from .trainer import train

    return train(**settings)


TRAINER = Trainer(budgets=tuple(BUDGETS), run=_train, resumable=True, configurable=True)
