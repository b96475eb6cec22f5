"""The latent as a filtered belief: `rider-filter`.

The paper's execution (`rider`) replaces z by T_u's mean whenever a frame arrives and rolls it
with D_v only between frames, so what one frame saw is gone at the next. Here z is a belief that
D_v carries on the model clock and that each frame corrects: at a frame, D_v's prediction (its
Gaussian from the previous belief and command, advanced by every model step due) and T_u's
posterior are multiplied, as a Kalman filter's update does with two diagonal Gaussians; the
belief's std is the product's, and a D_v step replaces it by D_v's own. Same checkpoint, same
actor, nothing trained.

Why (docs/rider.md, "Measured: the latent filtered"): near a tree trunk the commands of the
shipped networks (traced under rider-shield, the actor driving most frames) swing between hard
left and hard right from frame to frame while the robot creeps into the trunk, and over one model
step D_v's prediction misses the next frame's z by less (5.96, median norm) than the previous
frame's z does (6.83). On the shipped checkpoint every std of T_u and D_v sits at its ceiling
(0.5), so in effect the product is a fixed blend: a frame where a D_v step is due moves the belief
half way, the frame between (15-Hz frames, 7.5-Hz model) a third of the way. Validated at the
actor's 8 of 12 and 10 of 10 protocol failures: not in the tables.
"""

from __future__ import annotations

import torch

from .latent import Gaussian
from .planner import RiderPlanner


def fuse(prior: Gaussian, posterior: Gaussian) -> Gaussian:
    """The product of two diagonal Gaussians over z, normalised: the precision-weighted mean and
    the combined std (a Kalman update with the observation model z = z)."""
    prior_precision, posterior_precision = prior.std.pow(-2), posterior.std.pow(-2)
    precision = prior_precision + posterior_precision
    mean = (prior.mean * prior_precision + posterior.mean * posterior_precision) / precision
    return Gaussian(mean, precision.rsqrt())


class RiderFilterPlanner(RiderPlanner):
    """RIDER's actor on a belief over z that D_v predicts and each frame corrects (`fuse`)."""

    name = "rider-filter"

    def __init__(self, checkpoint=None) -> None:
        super().__init__(checkpoint)
        self._belief_std: torch.Tensor | None = None

    def config(self) -> dict:
        return {**super().config(), "latent": "filtered"}

    def reset(self, task, seed: int) -> None:
        super().reset(task, seed)
        self._belief_std = None

    def _on_frame(self, posterior: Gaussian, control_dt: float) -> None:
        if self._z is None:  # the first frame: nothing to predict from
            self._z, self._belief_std, self._pending = posterior.mean, posterior.std, 0.0
            return
        # The belief runs on the model clock: frames do not reset it, D_v steps when one is due.
        self._pending += control_dt
        self._advance()  # sets the belief's std to D_v's when it steps
        belief = fuse(Gaussian(self._z, self._belief_std), posterior)
        self._z, self._belief_std = belief.mean, belief.std

    def _advance(self) -> Gaussian | None:
        prior = super()._advance()
        if prior is not None:
            self._belief_std = prior.std
        return prior
