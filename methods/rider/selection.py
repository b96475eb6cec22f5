"""Plans chosen by emulated rehearsal at execution: `rider-select`.

The paper executes a^{t:t+H} ~ B_w(z^t, g) directly. Here, once per model step when a frame
arrives, the actor's own plan (its mean, closed-loop in the model) and a fixed set of candidate
plans (each of 29 commands held for the whole horizon) are each rolled H steps
through the frozen D_v and scored by the same eq. (2) return the actor was trained on
(continuation as the discount, the critic's value at the end); the best one runs until the
next plan. Same checkpoint, same networks, nothing trained here: it asks whether the
learned model, used to plan, drives better than its actor (measured in `docs/rider.md`; the
stop diagnosis found the model rating "drive on" far above the actor's "stop").
"""

from __future__ import annotations

import torch

from rider_bench.planner import Observation
from rider_bench.rewards import FINAL_WEIGHTS

from .behavior import Actor, Critic
from .config import RiderConfig
from .planner import RiderPlanner
from .rehearsal import held_command_rollout, route_ahead
from .world_model import WorldModel

# Normalised (v, omega) of the candidate commands: v = -1 stands still, 1 is full speed.
SPEEDS = (-1.0, -0.5, 0.0, 0.5, 1.0)
TURNS = (-1.0, -0.5, -0.2, 0.0, 0.2, 0.5, 1.0)
# Model steps a candidate command is held before the actor takes over: the whole horizon. Chosen
# on the urban train route (docs/rider.md): with 0.4-s holds then the actor as candidates as well,
# trials stopped at 37 m (4 of 4, two of them planning on every frame: the actor's own stop came
# back in through the plans' tails);
# with whole-horizon holds only, 36.8-84.8 m in 4 trials.
HOLDS = (15,)
# Metres past the waypoint that a plan's rehearsal assumes the route goes on, straight along the
# line from the robot through it (the planner sees only the next waypoint). 10 m is the waypoint
# spacing of the training routes (routes.py), where the critic learned its values. Without it, a
# plan that passes the waypoint loses progress, alignment and the critic's value, and every trial of
# the steps model stood 1.1-1.3 m before a waypoint (docs/rider.md, "Measured: planning with the
# steps model").
ROUTE_AHEAD_M = 10.0


def candidate_plans() -> tuple[torch.Tensor, torch.Tensor]:
    """-> (commands (K, 2), hold steps (K,)): every (speed, turn) of SPEEDS x TURNS (standing
    still once) for each of HOLDS, after plan 0, the actor's own (hold 0)."""
    moves = [(v, w) for v in SPEEDS for w in TURNS if v > -1.0] + [(-1.0, 0.0)]
    commands = [(0.0, 0.0)] + [m for _ in HOLDS for m in moves]
    holds = [0] + [h for h in HOLDS for _ in moves]
    return torch.tensor(commands, dtype=torch.float32), torch.tensor(holds)


def score_plans(model: WorldModel, actor: Actor, critic: Critic, z0: torch.Tensor,
                waypoint0: torch.Tensor, commands: torch.Tensor, holds: torch.Tensor, cfg: RiderConfig,
                weights: tuple[float, float, float] = FINAL_WEIGHTS,
                waypoint_after0: torch.Tensor | None = None) -> torch.Tensor:
    """Imagined return of each plan from one encoded frame z0 (1, q), waypoint (1, 2): plan k
    holds commands[k] for holds[k] model steps, then follows the actor's mean, and the critic
    values where it ends (`rehearse_plans`' returns) -> (K,). `waypoint_after0` (1, 2): where the
    route goes on once the waypoint is reached (`rehearsal.pass_waypoint`)."""
    return rehearse_plans(model, actor, critic, z0, waypoint0, commands, holds, cfg, weights,
                          waypoint_after0)[0]


def rehearse_plans(model: WorldModel, actor: Actor, critic: Critic, z0: torch.Tensor,
                   waypoint0: torch.Tensor, commands: torch.Tensor, holds: torch.Tensor, cfg: RiderConfig,
                   weights: tuple[float, float, float] = FINAL_WEIGHTS,
                   waypoint_after0: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """`score_plans`, and each plan's chance of no predicted failure over the horizon (K,)
    (`rehearsal.held_command_rollout`)."""
    n = len(commands)
    after = None if waypoint_after0 is None else waypoint_after0.expand(n, -1)
    return held_command_rollout(model, actor, z0.expand(n, -1), waypoint0.expand(n, -1), commands, holds,
                                weights, cfg, critic=critic, waypoint_after0=after)


class RiderSelectPlanner(RiderPlanner):
    """RIDER's networks; at each model step with a fresh frame, the plan is picked by rehearsal
    among the actor's own and the candidates (`candidate_plans`)."""

    name = "rider-select"

    def __init__(self, checkpoint=None) -> None:
        super().__init__(checkpoint)
        self._commands, self._holds = candidate_plans()
        self._plan: tuple[torch.Tensor, int] | None = None  # (command (1, 2), model steps it is held)
        self._since_plan = float("inf")  # simulated seconds since the last plan
        self.last_scores: torch.Tensor | None = None  # for diagnostics

    def config(self) -> dict:
        # The candidate set is part of what a trial measured: it goes into the trial's key.
        return {**super().config(), "selection": {"speeds": SPEEDS, "turns": TURNS, "holds": HOLDS,
                                                   "route_ahead_m": ROUTE_AHEAD_M}}

    def reset(self, task, seed: int) -> None:
        super().reset(task, seed)
        self._plan = None
        self._since_plan = float("inf")

    def _plan_due(self, obs: Observation | None) -> bool:
        """Plan at most once per model step (the step the rehearsal is made of), on a frame."""
        return obs is not None and self._since_plan >= self._model_dt - 1e-9

    def _plan_running(self) -> bool:
        return self._plan is not None and self._since_plan < self._plan[1] * self._model_dt - 1e-9

    def _choose_plan(self) -> tuple[torch.Tensor, int] | None:
        """-> (command (1, 2), model steps it is held) of the best-scored plan; hold 0 (the actor's
        own) hands back to the actor."""
        scores = score_plans(self.nets.model, self.nets.actor, self.nets.critic, self._z,
                             self._waypoint, self._commands, self._holds, self.cfg,
                             waypoint_after0=route_ahead(self._waypoint, ROUTE_AHEAD_M))
        self.last_scores = scores
        best = int(torch.argmax(scores))
        return self._commands[best][None], int(self._holds[best])

    def _normalised_action(self, obs: Observation | None) -> torch.Tensor:
        dt = self._control_dt()
        self._since_plan += dt
        if self._plan_due(obs):
            self._plan = self._choose_plan()
            self._since_plan = 0.0
        if self._plan_running():
            return self._plan[0]
        return super()._normalised_action(obs)
