"""RIDER's actor executed as it drives in training: a sampled action, not its mean (`rider-sampled`).

Why (docs/rider.md, "Measured: the actor sampled at execution"): the actor's own training
episodes, which sample their actions (`trainer.ActorPolicy`), reach goals and seldom collide in
the last third of training (the 21 Dec 2-h run: 65 goals in 399 episodes of 25 s, 0.02 collisions
per 25 s), while the same run's final actor, executed by its mean as `rider` does, stalls or
collides in 22 of 24 validation trials. A tanh-Gaussian's mean can sit between two good
commands (a swerve left and one right averaged into straight on; a creep between going and
stopping), and sampling is what the rounds' actor did. So here each model period (1 / model_hz,
as collection chose its commands at the 7.5 Hz frames and held them) draws one action from the
actor's distribution, from a generator seeded by the trial seed, and holds it until the next
period; z and D_v run as in `rider`. Same checkpoint, nothing trained.
"""

from __future__ import annotations

import torch

from rider_bench.errors import UserError
from rider_bench.planner import Observation

from .features import goal_features
from .planner import RiderPlanner


class RiderSampledPlanner(RiderPlanner):
    """The actor's sampled action, drawn once per model period and held (`rider` runs its mean)."""

    name = "rider-sampled"

    def __init__(self, checkpoint=None) -> None:
        super().__init__(checkpoint)
        if self.nets.ensemble:
            raise UserError(f"rider-sampled draws from one actor; {self._path} has B_w members")
        self._generator = torch.Generator().manual_seed(0)
        self._held: torch.Tensor | None = None
        self._since_draw = 0.0  # seconds since the held action was drawn

    def config(self) -> dict:
        return {**super().config(), "execution": "sampled, one draw per model period"}

    def reset(self, task, seed: int) -> None:
        super().reset(task, seed)
        self._generator = torch.Generator().manual_seed(int(seed))
        self._held, self._since_draw = None, 0.0

    def _normalised_action(self, obs: Observation | None) -> torch.Tensor:
        if self._held is None or self._since_draw >= self._model_dt - 1e-9:
            goal = goal_features(self._waypoint, self.cfg.goal_feature_range)
            self._held = torch.tanh(self.nets.actor.sample(self._z, goal, self._generator))
            self._since_draw = 0.0
        self._since_draw += self._control_dt()
        return self._held
