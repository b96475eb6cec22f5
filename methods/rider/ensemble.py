"""B_w's members chosen between by rehearsal, not averaged: `rider-ensemble`.

Why: 300-update refits of one frozen model's actor, differing only in their seed, finish the
urban eval route in 0, 3, 3 and 3 of 5 trials, each failing at a different obstacle
(docs/rider.md, "Measured: a second seed"); the model ranks braking or swerving above driving
on at 92-95 % of pre-contact frames while a given actor may not follow it. Here every member
(actor, critic) of a checkpoint (`RiderNetworks.members`) proposes its own plan, its mean
policy closed-loop through the frozen D_v for H steps; each plan is scored by the eq. (2)
return all members were trained on (continuation as the discount, the member's critic at the
end), and the best member drives until the next frame. `rider` drives the mean of the members'
commands instead (with four refits of one actor: 3 of 5 urban eval goals for this choice, 5 of 5
for the mean; docs/rider.md, "Measured: B_w as four members"). Nothing is trained here, and with
one member it is `rider`.
"""

from __future__ import annotations

import torch

from rider_bench.planner import Observation
from rider_bench.rewards import FINAL_WEIGHTS

from .behavior import Actor, Critic
from .config import RiderConfig
from .features import goal_features
from .planner import RiderPlanner
from .rehearsal import ImaginationModel, held_command_returns


class _RowWise:
    """The K members as one batched policy and critic for `held_command_returns`: row i of a
    (K, q) batch is member i's."""

    def __init__(self, members: list[tuple[Actor, Critic]]) -> None:
        self.members = members

    def mode(self, z: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return torch.cat([actor.mode(z[i:i + 1], goal[i:i + 1]) for i, (actor, _) in enumerate(self.members)])

    def __call__(self, z: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:  # the critics' values
        return torch.cat([critic(z[i:i + 1], goal[i:i + 1]) for i, (_, critic) in enumerate(self.members)])


def member_returns(model: ImaginationModel, members: list[tuple[Actor, Critic]], z0: torch.Tensor,
                   waypoint0: torch.Tensor, cfg: RiderConfig,
                   weights: tuple[float, float, float] = FINAL_WEIGHTS) -> torch.Tensor:
    """Imagined H-step return of each member's mean policy from one start z0 (1, q), waypoint0
    (1, 2), the K rollouts batched through the model -> (K,): `rehearsal.held_command_returns`
    with nothing held, member i's actor and critic on row i."""
    k = len(members)
    rows = _RowWise(members)
    return held_command_returns(model, rows, z0.expand(k, -1), waypoint0.expand(k, -1), torch.zeros(k, 2),
                                torch.zeros(k, dtype=torch.long), weights, cfg, critic=rows)


class RiderEnsemblePlanner(RiderPlanner):
    """RIDER's world model with every behaviour learner of its checkpoint; on each frame the
    member whose plan rehearses best (`member_returns`) drives, D_v carrying it between frames."""

    name = "rider-ensemble"

    def __init__(self, checkpoint=None) -> None:
        super().__init__(checkpoint)
        self._members = self.nets.members()
        self._driving = 0  # index of the member whose actor drives
        self.last_scores: torch.Tensor | None = None  # for diagnostics

    def config(self) -> dict:
        # How many members there are is part of what a trial measured (their weights are in the
        # checkpoint's hash).
        return {**super().config(), "ensemble_members": len(self._members)}

    def reset(self, task, seed: int) -> None:
        super().reset(task, seed)
        self._driving = 0

    def _normalised_action(self, obs: Observation | None) -> torch.Tensor:
        if obs is not None and len(self._members) > 1:
            scores = member_returns(self.nets.model, self._members, self._z, self._waypoint, self.cfg)
            self._driving = int(torch.argmax(scores))
            self.last_scores = scores
        actor = self._members[self._driving][0]
        return actor.mode(self._z, goal_features(self._waypoint, self.cfg.goal_feature_range))

