"""RIDER's actor with its turn direction held once it turns hard: `rider-commit`.

Why (docs/rider.md, "Measured: the turn direction held"): three of the traced crashes end in the
same indecision. Close to an obstacle the actor's mean turn changes sign from one frame to the
next (eval world 1: +0.40, -0.03, -1.01, +0.36, +0.80, -0.96 rad/s), so the robot neither stops nor
goes round and creeps into it; a rehearsal shield only added a third voice, and a filtered latent
did not settle it. A skid-steer turning hard either way at walking pace clears the obstacle if it
keeps turning the same way, so here a hard turn (at least `HARD_TURN` of the turn limit) sets a
direction that holds for `HOLD_S` seconds after the last hard turn; within that time a turn the
other way is mirrored into the held direction, at the actor's magnitude and speed. Same
checkpoint, same actor, nothing trained; D_v steps with the command executed.

Both constants were fixed before any trial ran: half the turn limit is "hard", and one second at
the turn limit (2 rad/s) turns the body about 115 degrees, from facing an obstacle to passing it.
"""

from __future__ import annotations

import math

from rider_bench.planner import Action, Observation

from .behavior import normalise_action
from .planner import RiderPlanner

HARD_TURN = 0.5  # a turn of at least this fraction of the turn limit commits to its direction
HOLD_S = 1.0  # seconds a committed direction holds after the last hard turn


def held_turn(omega: float, direction: int, hard: bool) -> tuple[float, int]:
    """The turn to execute and the direction held after it. `direction` is the held sign (0: none);
    a held direction mirrors a turn the other way, and a hard turn with nothing held sets it."""
    if direction == 0:
        return omega, (int(math.copysign(1, omega)) if hard and omega != 0.0 else 0)
    return direction * abs(omega), direction


class RiderCommitPlanner(RiderPlanner):
    """RIDER's actor whose hard turns commit to a direction for `HOLD_S` seconds (`held_turn`)."""

    name = "rider-commit"

    def __init__(self, checkpoint=None) -> None:
        super().__init__(checkpoint)
        self._direction = 0
        self._held_for = 0.0  # seconds since the last hard turn

    def config(self) -> dict:
        return {**super().config(), "turn_commit": {"hard_turn": HARD_TURN, "hold_s": HOLD_S}}

    def reset(self, task, seed: int) -> None:
        super().reset(task, seed)
        self._direction, self._held_for = 0, 0.0

    def act(self, obs: Observation | None) -> Action:
        action = super().act(obs)
        control_dt = self._task.control_dt if self._task is not None else self._model_dt
        w_max = self._limits()[1]
        self._held_for += control_dt
        if self._direction != 0 and self._held_for > HOLD_S:
            self._direction = 0
        hard = abs(action.omega) >= HARD_TURN * w_max
        omega, self._direction = held_turn(action.omega, self._direction, hard)
        if hard:
            self._held_for = 0.0
        if omega == action.omega:
            return action
        # D_v's next steps roll on the command executed, not the one the actor gave.
        self._last = normalise_action(action.v, omega, self.cfg.max_speed, self.cfg.max_omega,
                                      self.cfg.reverse_fraction)[None]
        return Action(action.v, omega)
