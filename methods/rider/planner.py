"""RiderPlanner: execution as the paper's section III-B describes, with the actor's mean (`rider-mean`).

z comes from T_u when a frame arrives and from D_v between frames; the waypoint g is moved
by the motion head between frames; the action is the actor's mean (deterministic), or, for a
checkpoint whose B_w has several members (`Budget.behavior_members`), the mean of their means.
`rider` itself draws the action, as eq. (4) writes it (`sampled.RiderSampledPlanner`); this class
is its base, the base of every other RIDER variant, and the mean-action ablation. The model
advances one D_v step per model period (1 / cfg.model_hz), so the planner can act
faster than frames arrive and faster than it was trained (e.g. 45 Hz with frames at 8-10 Hz).
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import numpy as np
import torch

from rider_bench.planner import Action, Observation, Task

from .behavior import normalise_action, scale_action
from .checkpoint import load_checkpoint
from .features import encoder_inputs, frame_arrays, goal_features
from .latent import Gaussian
from .world_model import move_waypoint

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent.parent / "checkpoints" / "rider.pt"


class RiderPlanner:
    name = "rider-mean"
    default_checkpoint: ClassVar[Path | None] = DEFAULT_CHECKPOINT

    def __init__(self, checkpoint: str | Path | None = None) -> None:
        torch.set_num_threads(1)
        self._path = Path(checkpoint) if checkpoint is not None else DEFAULT_CHECKPOINT
        self.nets = load_checkpoint(self._path)
        self.cfg = self.nets.cfg
        self._task: Task | None = None
        self._z: torch.Tensor | None = None
        self._waypoint = torch.zeros(2)
        self._last = torch.zeros(2)  # last normalised action
        self._model_dt = 1.0 / self.cfg.model_hz
        self._pending = 0.0  # simulated seconds since the latent was last advanced

    def checkpoint_path(self) -> Path | None:
        return self._path

    def config(self) -> dict:
        return self.cfg.key_dict()

    def reset(self, task: Task, seed: int) -> None:
        # The policy is the actor's mean, so the seed changes nothing; kept for the protocol.
        del seed
        self._task = task
        self._z = None
        self._waypoint = torch.zeros(2)
        self._last = torch.zeros(2)
        self._pending = 0.0

    def _limits(self) -> tuple[float, float]:
        task = self._task
        if task is None:
            return self.cfg.max_speed, self.cfg.max_omega
        return min(task.max_speed, self.cfg.max_speed), min(task.max_omega, self.cfg.max_omega)

    def _control_dt(self) -> float:
        """Seconds between act() calls: the task's control period (the model's, before a task)."""
        return self._task.control_dt if self._task is not None else self._model_dt

    def _normalised_action(self, obs: Observation | None) -> torch.Tensor:
        """(1, 2) normalised (v, omega) for the current latent: the actor's mean, averaged over
        B_w's members when there are several. `obs` says whether a frame has just arrived (a
        subclass may plan only then)."""
        del obs
        goal = goal_features(self._waypoint, self.cfg.goal_feature_range)
        if not self.nets.ensemble:
            return self.nets.actor.mode(self._z, goal)
        return torch.stack([actor.mode(self._z, goal) for actor, _ in self.nets.members()]).mean(dim=0)

    def _on_frame(self, posterior: Gaussian, control_dt: float) -> None:
        """A frame arrived: z is T_u's mean (the paper's execution); a subclass may fuse it."""
        del control_dt
        self._z = posterior.mean
        self._pending = 0.0

    def _advance(self) -> Gaussian | None:
        """Emulated rehearsal between frames: D_v's mean and the motion head move (z, g) on by
        every whole model period pending -> D_v's last Gaussian (None if no step was due)."""
        model, prior = self.nets.model, None
        while self._pending >= self._model_dt - 1e-9:
            self._waypoint = move_waypoint(self._waypoint, model.displacement(self._z, self._last))
            prior = model.dynamics(self._z, self._last)
            self._z = prior.mean
            self._pending -= self._model_dt
        return prior

    @torch.inference_mode()
    def act(self, obs: Observation | None) -> Action:
        model, cfg = self.nets.model, self.cfg
        control_dt = self._control_dt()
        if obs is not None:
            f = frame_arrays(obs)
            image, grid, state = encoder_inputs(f.rgb[None], f.depth[None], f.elevation[None], f.known[None],
                                                f.state[None], cfg.depth_range, cfg.elevation_scale)
            self._on_frame(model.encode(image, grid, state), control_dt)
            self._waypoint = torch.as_tensor(f.waypoint, dtype=torch.float32)[None]
        elif self._z is None:
            return Action(0.0, 0.0)  # no frame yet: stand still
        else:
            self._pending += control_dt
            self._advance()
        action = self._normalised_action(obs)[0]
        v_max, w_max = self._limits()
        v, omega = scale_action(action, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction).tolist()
        v = float(np.clip(v, -cfg.reverse_fraction * v_max, v_max))
        omega = float(np.clip(omega, -w_max, w_max))
        self._last = normalise_action(v, omega, cfg.max_speed, cfg.max_omega, cfg.reverse_fraction)[None]
        return Action(v, omega)
