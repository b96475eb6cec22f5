"""RIDER executed as the paper's eq. (4) writes it: a^{t:t+H} ~ B_w*(z^t, g), a draw (`rider`).

Each model period (1 / model_hz; collection chose its commands at the 7.5 Hz frames and held
them) one action is drawn from the actor's tanh-Gaussian, from a generator seeded by the trial
seed, and held until the next period; z and D_v run as in `RiderPlanner`, the actor's mean,
which is the ablation `rider-mean`. Why a draw (docs/rider.md, "Measured: the paper's execution,
a draw"): eq. (4) writes "~", and it is how the rounds' actor drove every training episode. A
tanh-Gaussian's mean can sit between two good commands (a swerve left and one right averaged
into straight on; a creep between going and stopping): the shipped actor's mean creeps to half a
metre of one urban eval lamp post where every forward command touches it, which its draws pass.
With B_w as several members the draw is from their mixture: a member picked uniformly, then its
action. Until 22 Dec (session 27) this class was `rider-sampled` and `rider` ran the mean.
"""

from __future__ import annotations

import torch

from rider_bench.planner import Observation

from .features import goal_features
from .planner import RiderPlanner


class RiderSampledPlanner(RiderPlanner):
    """The actor's action drawn once per model period and held (`rider-mean` runs its mean)."""

    name = "rider"

    def __init__(self, checkpoint=None) -> None:
        super().__init__(checkpoint)
        self._generator = torch.Generator().manual_seed(0)
        self._held: torch.Tensor | None = None
        self._since_draw = 0.0  # seconds since the held action was drawn

    def config(self) -> dict:
        return {**super().config(), "execution": "sampled, one draw per model period"}

    def reset(self, task, seed: int) -> None:
        super().reset(task, seed)
        self._generator = torch.Generator().manual_seed(int(seed))
        self._held, self._since_draw = None, 0.0

    def _actor(self):
        """The actor to draw from: the one actor, or a member of B_w picked uniformly."""
        if not self.nets.ensemble:
            return self.nets.actor
        members = self.nets.members()
        pick = int(torch.randint(len(members), (1,), generator=self._generator))
        return members[pick][0]

    def _normalised_action(self, obs: Observation | None) -> torch.Tensor:
        if self._held is None or self._since_draw >= self._model_dt - 1e-9:
            goal = goal_features(self._waypoint, self.cfg.goal_feature_range)
            self._held = torch.tanh(self._actor().sample(self._z, goal, self._generator))
            self._since_draw = 0.0
        self._since_draw += self._control_dt()
        return self._held
