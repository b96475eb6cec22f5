"""The left-right mirror of a frame and the actor's mirror asymmetry (RiderConfig.actor_mirror_weight)."""

from __future__ import annotations

import numpy as np
import torch

from rider_bench.methods.rider.behavior import Actor, mirror_asymmetry
from rider_bench.methods.rider.config import RiderConfig
from rider_bench.methods.rider.features import (
    MIRROR_PLANE,
    MIRROR_STATE_SIGN,
    encoder_inputs,
    goal_features,
    mirror_inputs,
)
from rider_bench.planner import CAMERA_SHAPE, ELEVATION_SHAPE, STATE_DIM, Observation

CFG = RiderConfig(latent_dim=4, actor_hidden=16, critic_hidden=16)


def a_frame_with_a_box_on_the_left():
    """Storage arrays of one frame: a 0.8 m box 2 m ahead and 1.5 m to the left in the grid, the
    left half of the camera image bright, the robot yawing left while sliding right."""
    rgb = np.zeros((*CAMERA_SHAPE, 3), dtype=np.uint8)
    rgb[:, : CAMERA_SHAPE[1] // 2] = 200  # column 0 is the image's left edge
    depth = np.full(CAMERA_SHAPE, 10.0, dtype=np.float32)
    elevation = np.zeros(ELEVATION_SHAPE, dtype=np.float32)
    known = np.ones(ELEVATION_SHAPE, dtype=bool)
    rows, cols = np.meshgrid(range(ELEVATION_SHAPE[0]), range(ELEVATION_SHAPE[1]), indexing="ij")
    xy = np.vectorize(Observation.elevation_cell_center)(rows, cols)
    box = (np.abs(xy[0] - 2.0) < 0.3) & (np.abs(xy[1] - 1.5) < 0.3)
    elevation[box] = 0.8
    state = np.zeros(STATE_DIM, dtype=np.float32)
    state[3], state[7], state[11], state[6] = 0.1, -0.4, 0.5, 2.0  # roll, vy, yaw rate, vx
    inputs = encoder_inputs(rgb[None], depth[None], elevation[None], known[None], state[None], 10.0, 1.0)
    return inputs, xy, box


def test_the_mirror_puts_a_left_obstacle_on_the_right_and_undoes_itself():
    (image, grid, state), xy, box = a_frame_with_a_box_on_the_left()
    m_image, m_grid, m_state = mirror_inputs(image, grid, state)
    # the box's cells now stand at the mirrored (x, -y): 1.5 m to the right
    raised = (m_grid[0, 0] > 0.5).numpy()
    assert raised.sum() == box.sum()
    assert np.allclose(np.sort(xy[1][raised]), np.sort(-xy[1][box]))
    assert np.allclose(xy[0][raised].mean(), 2.0, atol=0.3)
    # the bright half of the image moves to the right; the yaw rate and sideways speed change sign
    half = CAMERA_SHAPE[1] // 2
    assert m_image[0, :3, :, half:].min() > 0.7 and m_image[0, :3, :, :half].max() < 0.1
    assert m_state[0, 11] < 0 < state[0, 11] and m_state[0, 7] > 0 > state[0, 7]
    assert m_state[0, 6] == state[0, 6]  # forward speed is the same
    assert int((MIRROR_STATE_SIGN < 0).sum()) == 5
    again = mirror_inputs(m_image, m_grid, m_state)
    for a, b in zip(again, (image, grid, state), strict=True):
        assert torch.equal(a, b)


def test_the_asymmetry_is_zero_for_a_mirror_symmetric_actor_and_training_on_it_removes_a_left_bias():
    torch.manual_seed(0)
    actor = Actor(CFG)
    z = torch.randn(256, CFG.latent_dim)
    z_mirror = z * torch.tensor([1.0, 1.0, -1.0, -1.0])  # a toy latent whose mirror flips two dims
    waypoint = torch.randn(256, 2) * 5
    goal = goal_features(waypoint, CFG.goal_feature_range)
    goal_mirror = goal_features(waypoint * MIRROR_PLANE, CFG.goal_feature_range)

    class Symmetric(torch.nn.Module):  # omega odd and speed even in the mirrored inputs
        def forward(self, z, goal):
            odd = z[..., 2] + goal[..., 1]
            return torch.stack([z[..., 0] ** 2, odd], dim=-1), torch.zeros(*z.shape[:-1], 2)

    assert float(mirror_asymmetry(Symmetric(), z, goal, z_mirror, goal_mirror)) < 1e-10
    with torch.no_grad():  # a bias toward turning left everywhere
        actor.net[-1].bias[1] += 1.0
    turn = lambda: float(actor(z, goal)[0][:, 1].mean().detach())  # noqa: E731
    before = float(mirror_asymmetry(actor, z, goal, z_mirror, goal_mirror).detach())
    assert before > 1.0 and turn() > 0.5
    opt = torch.optim.Adam(actor.parameters(), lr=1e-2)
    for _ in range(200):
        opt.zero_grad()
        mirror_asymmetry(actor, z, goal, z_mirror, goal_mirror).backward()
        opt.step()
    assert float(mirror_asymmetry(actor, z, goal, z_mirror, goal_mirror).detach()) < 0.05 * before
    assert abs(turn()) < 0.1
