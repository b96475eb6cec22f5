"""TRAL-style baseline (after Siva et al., RSS 2019): joint terrain representation and apprenticeship
learning as one sparse regression from multi-sensory features to the demonstrated (v, omega).

Features (:mod:`terrain_features`) are z-scored; the solver (:mod:`sparse_regression`) weighs whole
modalities with an L2,1 norm over modality groups and single features with an L2,1 norm over rows,
so the learned modality weights say which senses the behaviour rests on. At run time the planner
is a linear map from the current frame's features to the command; between frames it holds it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from rider_bench.methods.lfd_model import (
    CHECKPOINT_DIR,
    Z_CLIP,
    LinearBehaviour,
    load_checkpoint,
    save_checkpoint,
)
from rider_bench.methods.terrain_features import FEATURE_MODALITY, FEATURE_NAMES, MODALITIES, FeatureExtractor
from rider_bench.planner import Action, Observation, Task

DEFAULT_CHECKPOINT = CHECKPOINT_DIR / "tral.npz"

# Features that echo the command itself: the last command and the velocities it produces. A model
# that sees them learns to repeat its previous command (the "copycat" failure of behaviour cloning:
# a fit with them reaches 0.05 m/s RMSE on the demos and puts 99.9% of its weight on the history)
# and never reacts to the terrain or the route, so the expected-behaviour model does without them.
COMMAND_ECHO = ("last_command_v", "last_command_omega", "velocity_forward", "velocity_lateral", "yaw_rate",
                "speed_mean_1s", "speed_trend_1s", "yaw_rate_mean_1s", "slip_v_1s", "slip_omega_1s")
EXPECTED_INDEX = np.array([i for i, n in enumerate(FEATURE_NAMES) if n not in COMMAND_ECHO])
EXPECTED_NAMES: tuple[str, ...] = tuple(FEATURE_NAMES[i] for i in EXPECTED_INDEX)
EXPECTED_GROUPS = FEATURE_MODALITY[EXPECTED_INDEX]


def expected_input(x: np.ndarray) -> np.ndarray:
    """The expected-behaviour model's columns of full feature vectors (..., N_FEATURES)."""
    return np.asarray(x)[..., EXPECTED_INDEX]


@dataclass(frozen=True)
class TRALFitConfig:
    lam_group: float = 0.02  # group (modality) sparsity
    lam_row: float = 0.005  # row (feature) sparsity


# How much demonstration each budget records: (episodes, route length in metres or None for the whole).
BUDGETS: dict[str, tuple[int, float | None]] = {"quick": (1, 10.0), "full": (4, None)}


def budget_plan(budget: str) -> tuple[int, float | None]:
    from rider_bench.errors import UserError

    if budget not in BUDGETS:
        raise UserError(f"unknown budget '{budget}' (known: {', '.join(BUDGETS)})")
    return BUDGETS[budget]


def training_demos(world: str, section: str, budget: str, out: Path, seed: int,
                   progress: bool) -> tuple[Path, np.ndarray, np.ndarray]:
    """Record (or reuse) the expert demonstrations a budget asks for; returns (path, features, actions).

    Shared by TRAL's and ECGM's trainers, so both fit the same demonstrations."""
    from rider_bench.methods.expert import record_demos

    episodes, route_length = budget_plan(budget)
    # Quick runs keep their demos beside the checkpoint (shared by TRAL and ECGM, never the real ones).
    demos_path = out.parent / f"{Path(world).stem}_{section}_quick_demos.npz" if budget == "quick" else None
    demos = record_demos(world=world, episodes=episodes, out=demos_path, seed=seed, section=section,
                         progress=progress, route_length=route_length)
    with np.load(demos, allow_pickle=False) as d:
        return demos, d["features"], d["actions"]


def fit_expected_behaviour(features: np.ndarray, actions: np.ndarray,
                           cfg: TRALFitConfig = TRALFitConfig()) -> LinearBehaviour:
    """The demonstrated behaviour model: full features (n, N_FEATURES) -> expert (v, omega) (n, 2)."""
    model, _ = LinearBehaviour.fit(expected_input(features), actions, EXPECTED_NAMES, EXPECTED_GROUPS,
                                   MODALITIES, lam_group=cfg.lam_group, lam_row=cfg.lam_row)
    return model


def clip_command(v: float, omega: float, task: Task) -> Action:
    """Forward-only commands inside the task's limits (the demonstrations never reverse)."""
    return Action(float(np.clip(v, 0.0, task.max_speed)),
                  float(np.clip(omega, -task.max_omega, task.max_omega)))


class TRALPlanner:
    """Linear features -> (v, omega) policy learned from the expert's demonstrations."""

    name = "tral"
    default_checkpoint: ClassVar[Path | None] = DEFAULT_CHECKPOINT

    def __init__(self, checkpoint: str | Path | None = None, model: LinearBehaviour | None = None) -> None:
        self._checkpoint = Path(checkpoint) if checkpoint is not None else DEFAULT_CHECKPOINT
        if model is None:
            models, self.meta = load_checkpoint(self._checkpoint, "tral", ("expected",),
                                                {"expected": EXPECTED_NAMES})
            model = models["expected"]
        else:
            self._checkpoint = None
            self.meta = {}
        self.model = model
        self.extractor = FeatureExtractor()
        self._task: Task | None = None
        self._last = Action(0.0, 0.0)

    def config(self) -> dict:
        return {"model": "tral-linear", "z_clip": Z_CLIP, **asdict(TRALFitConfig())}

    def checkpoint_path(self) -> Path | None:
        return self._checkpoint

    def reset(self, task: Task, seed: int) -> None:
        self._task = task
        self.extractor.reset(task.obs_hz, task)
        self._last = Action(0.0, 0.0)

    def act(self, obs: Observation | None) -> Action:
        if obs is None or self._task is None:
            return self._last
        x = self.extractor.features(obs, self._last)
        v, omega = self.model.predict(expected_input(x)[None])[0]
        self._last = clip_command(v, omega, self._task)
        return self._last


def print_modality_weights(model: LinearBehaviour, title: str) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    table.add_column("modality")
    table.add_column("weight", justify="right")
    table.add_column("active features", justify="right")
    for name, share, active in model.modality_table():
        total = int(np.sum(model.groups == model.modalities.index(name)))
        table.add_row(name, f"{share:.3f}", f"{active}/{total}")
    Console().print(table)


def train(world: str = "urban", section: str = "train", budget: str = "full", out: Path | None = None,
          seed: int = 0, progress: bool = True) -> Path:
    """Record expert demonstrations, fit the sparse behaviour model, write the checkpoint."""
    out = Path(out) if out is not None else DEFAULT_CHECKPOINT
    demos, x, y = training_demos(world, section, budget, out, seed, progress)
    cfg = TRALFitConfig()
    model = fit_expected_behaviour(x, y, cfg)
    rmse = np.sqrt(np.mean((model.predict(expected_input(x)) - y) ** 2, axis=0))
    save_checkpoint(out, "tral", {"expected": model}, {
        "world": world, "section": section, "budget": budget, "seed": seed, "n_samples": len(x),
        "lam_group": cfg.lam_group, "lam_row": cfg.lam_row, "train_rmse_v": float(rmse[0]),
        "train_rmse_omega": float(rmse[1]), "demos": str(demos)})
    print_modality_weights(model, f"TRAL modality weights ({len(x)} frames, "
                                  f"fit RMSE v {rmse[0]:.3f} m/s, omega {rmse[1]:.3f} rad/s)")
    return out
