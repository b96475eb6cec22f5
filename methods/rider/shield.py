"""The actor, overruled by a rehearsal only when the rehearsal foresees a failure: `rider-shield`.

The paper executes the actor's plan directly (`rider`). `rider-select` instead runs, every model
step, whichever of 30 plans its rehearsal scores best, and stops where the model rates standing
still above the actor's drive (docs/rider.md). Here the actor drives unless its own plan, rolled
H steps through the frozen D_v as rider-select rolls it, keeps a probability of no predicted
failure (the same survival eq. (2)'s failure term reads in training) below 1 - SHIELD_RISK;
then the plan the rehearsal scores best (the actor's own among them) runs for the whole hold it
was scored for with `SHIELD_COMMIT`, else until the next plan (the default). Same checkpoint,
nothing trained.

Why: on the urban eval route the shipped actor turns right into a tree at 221 m in 5 of 5
trials while its own model ranks a swerve left best there (docs/rider.md, "Measured: a second
seed"); across 14 draws of that actor, the world model's ranking is the part that does not vary.
Measured on the train section's worlds, it validates at 7 of 12 goals (committed to its plans,
1 of 12), the actor alone at 8 of 12, so it was not driven on eval (docs/rider.md, "Measured: a
rehearsal shield").
"""

from __future__ import annotations

import torch

from rider_bench.planner import Observation

from .rehearsal import route_ahead
from .selection import ROUTE_AHEAD_M, RiderSelectPlanner, rehearse_plans

# The shield acts when its rehearsal gives the actor's own plan a chance of failure above this
# within the horizon (2 s). 0.5, the threshold for a foreseen collision: fixed before
# any trial of this planner ran, not tuned.
SHIELD_RISK = 0.5
# Whether an overruling plan runs for the whole hold it was scored for (2 s) before the shield
# plans again. Off (the first version) it plans again at the next model step: near a trunk the
# risk flickered between plans and the override ran one step at a time; on, a command held blind
# for 2 s drove into what later frames showed (validation 7 and 1 of 12 goals; docs/rider.md).
SHIELD_COMMIT = False


class RiderShieldPlanner(RiderSelectPlanner):
    """RIDER's actor; at each model step with a fresh frame while the actor drives, its plan is
    rehearsed, and if the rehearsal foresees a failure the best-scored plan of rider-select's set
    runs instead (for its whole hold with SHIELD_COMMIT). For a checkpoint with several B_w
    members the rehearsal reads the first member's actor and critic (as rider-select does), not
    the members' mean."""

    name = "rider-shield"

    def __init__(self, checkpoint=None) -> None:
        super().__init__(checkpoint)
        self.last_risk: float | None = None  # the actor's plan's P(failure) at the last plan, for diagnostics
        self.overrides = 0  # plans where the shield overruled the actor, since reset

    def config(self) -> dict:
        return {**super().config(), "shield": {"risk": SHIELD_RISK, "commit": SHIELD_COMMIT}}

    def reset(self, task, seed: int) -> None:
        super().reset(task, seed)
        self.last_risk = None
        self.overrides = 0

    def _plan_scores(self) -> tuple[torch.Tensor, float]:
        """-> (the imagined return of every plan (K,), plan 0 the actor's own; P(failure) of the
        actor's plan within the horizon)."""
        scores, alive = rehearse_plans(self.nets.model, self.nets.actor, self.nets.critic, self._z,
                                       self._waypoint, self._commands, self._holds, self.cfg,
                                       waypoint_after0=route_ahead(self._waypoint, ROUTE_AHEAD_M))
        return scores, 1.0 - float(alive[0])

    def _plan_due(self, obs: Observation | None) -> bool:
        # A committed override is not rehearsed again until its hold is over.
        return super()._plan_due(obs) and not (SHIELD_COMMIT and self._plan_running())

    def _choose_plan(self) -> tuple[torch.Tensor, int] | None:
        """The best-scored plan if the actor's own is risky and another scores better; else None
        (the actor drives)."""
        scores, risk = self._plan_scores()
        self.last_scores, self.last_risk = scores, risk
        best = int(torch.argmax(scores))
        if risk > SHIELD_RISK and best != 0:  # plan 0, the actor's own, may still score best
            self.overrides += 1
            return self._commands[best][None], int(self._holds[best])
        return None
