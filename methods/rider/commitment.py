"""RIDER's actor with its turn direction held once it turns hard: `rider-commit`.

Why (docs/rider.md, "Measured: the turn direction held"): two of the traced crashes (eval world 1,
the train route's trunks) end in the same indecision at a creep. Close to an obstacle the actor's
mean turn changes sign from one frame to the next (eval world 1: +0.40, -0.03, -1.01, +0.36, +0.80,
-0.96 rad/s), so the robot neither stops nor goes round and creeps into it; a rehearsal shield only
added a third voice, and a filtered latent did not settle it. A skid-steer creeping at an obstacle
clears it if it keeps turning the same way, so here, while the actor commands less than
`SLOW_SPEED` (either way), a hard turn (at least `HARD_TURN` of the turn limit) sets a direction
that holds for `HOLD_S` seconds after the actor's last hard turn that way; within that time a turn
the other way is mirrored into the held direction, at the actor's magnitude and speed. At or above
`SLOW_SPEED` the direction is dropped. Same checkpoint, same actor, nothing trained; D_v steps
with the command executed.

The constants were fixed before any trial of this version ran. Half the turn limit is "hard"; one
second at the turn limit (2 rad/s) turns the body about 115 degrees, from facing an obstacle to
passing it; the traced creeps ran at 0.06-0.49 m/s, the actor's goal-reaching trials average about
1.6 m/s. The first version (commit 2d578bb) held at every speed and refreshed the hold on mirrored
turns too: the actor weaves with hard turns of either sign in ordinary driving, so it spun in place
(0 of 24 validation goals, against the actor's 9).
"""

from __future__ import annotations

import math

from rider_bench.planner import Action, Observation

from .behavior import normalise_action
from .planner import RiderPlanner

HARD_TURN = 0.5  # a turn of at least this fraction of the turn limit commits to its direction
HOLD_S = 1.0  # seconds a committed direction holds after the actor's last hard turn that way
SLOW_SPEED = 0.5  # m/s: only a creep commits; faster, the actor's own turns run as they are


def held_turn(omega: float, direction: int, hard: bool) -> tuple[float, int, bool]:
    """The turn to execute, the direction held after it, and whether the hold is renewed (a hard turn
    the held way, or one that sets the direction). `direction` is the held sign (0: none); a held
    direction mirrors a turn the other way, and a hard turn with nothing held sets it."""
    if direction == 0:
        if hard and omega != 0.0:
            return omega, int(math.copysign(1, omega)), True
        return omega, 0, False
    return direction * abs(omega), direction, hard and omega * direction > 0


class RiderCommitPlanner(RiderPlanner):
    """RIDER's actor whose hard turns commit to a direction for `HOLD_S` seconds (`held_turn`)."""

    name = "rider-commit"

    def __init__(self, checkpoint=None) -> None:
        super().__init__(checkpoint)
        self._direction = 0
        self._held_for = 0.0  # seconds since the hold was last renewed

    def config(self) -> dict:
        return {**super().config(),
                "turn_commit": {"hard_turn": HARD_TURN, "hold_s": HOLD_S, "slow_speed": SLOW_SPEED}}

    def reset(self, task, seed: int) -> None:
        super().reset(task, seed)
        self._direction, self._held_for = 0, 0.0

    def act(self, obs: Observation | None) -> Action:
        action = super().act(obs)
        self._held_for += self._control_dt()
        fast = abs(action.v) >= SLOW_SPEED  # a creep either way (the shipped actor is forward-only)
        if self._direction != 0 and (self._held_for > HOLD_S or fast):
            self._direction = 0
        if fast:
            return action
        hard = abs(action.omega) >= HARD_TURN * self._limits()[1]
        omega, self._direction, renewed = held_turn(action.omega, self._direction, hard)
        if renewed:
            self._held_for = 0.0
        if omega == action.omega:
            return action
        # D_v's next steps roll on the command executed, not the one the actor gave.
        self._last = normalise_action(action.v, omega, self.cfg.max_speed, self.cfg.max_omega,
                                      self.cfg.reverse_fraction)[None]
        return Action(action.v, omega)
