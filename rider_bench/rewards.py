"""The paper's reward, eq. (2): R = l1 * r_goal + l2 * r_align + l3 * r_obs.

Used by the Gymnasium environment and by RIDER's reward heads, so both optimise the same thing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The paper's three-stage curriculum (lambda_1, lambda_2, lambda_3) for initial, middle and final stages.
CURRICULUM: tuple[tuple[float, float, float], ...] = ((0.1, 0.7, 0.2), (0.1, 0.4, 0.5), (0.4, 0.2, 0.4))
FINAL_WEIGHTS = CURRICULUM[-1]
D_MIN = 2.0  # metres; obstacles nearer than this are penalised (the paper does not give its value)


@dataclass(frozen=True)
class RewardTerms:
    goal: float  # r_goal = d^{t-1} - d^t, metres of progress toward the goal this step
    align: float  # r_align = max(-1, -|theta|), theta the heading error to the goal
    obstacle: float  # r_obs = sum over obstacles within d_min of -1 / d_i

    def total(self, weights: tuple[float, float, float] = FINAL_WEIGHTS) -> float:
        return weights[0] * self.goal + weights[1] * self.align + weights[2] * self.obstacle


def reward_terms(prev_goal_distance: float, goal_distance: float, heading_error: float,
                 obstacle_distances: np.ndarray, d_min: float = D_MIN) -> RewardTerms:
    """The three terms of eq. (2). `obstacle_distances` are surface distances in metres."""
    d = np.asarray(obstacle_distances, dtype=float)
    near = d[d <= d_min]
    # Clip at 0.1 m so a touching obstacle gives a large but finite penalty.
    r_obs = -float(np.sum(1.0 / np.maximum(near, 0.1)))
    return RewardTerms(goal=float(prev_goal_distance - goal_distance),
                       align=max(-1.0, -abs(float(heading_error))), obstacle=r_obs)


def curriculum_weights(progress: float) -> tuple[float, float, float]:
    """Weights for training progress in [0, 1]: thirds map to the paper's three stages."""
    stage = min(int(np.clip(progress, 0.0, 1.0) * len(CURRICULUM)), len(CURRICULUM) - 1)
    return CURRICULUM[stage]
