"""Observation -> network inputs, shared by collection, training and the planner.

One place turns an `Observation` into the arrays T_u reads, so training and execution
can never preprocess differently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from rider_bench.planner import CAMERA_SHAPE, ELEVATION_SHAPE, STATE_DIM, Observation

# RobotState.vector() = position(3), orientation(3), lin vel(3), ang vel(3), lin acc(3).
# World-frame position and yaw do not transfer between worlds (marsh is never trained on),
# so they are zeroed; roll, pitch, velocities and accelerations are kept.
STATE_KEEP = np.array([0, 0, 0, 1, 1, 0] + [1] * 9, dtype=np.float32)
STATE_SCALE = np.array([1, 1, 1, 1, 1, 1, 3, 3, 3, 2, 2, 2, 10, 10, 10], dtype=np.float32)
assert STATE_KEEP.shape == (STATE_DIM,)


@dataclass
class FrameArrays:
    """Compact storage form of one frame (what the replay buffer keeps)."""

    rgb: np.ndarray  # CAMERA_SHAPE + (3,) uint8
    depth: np.ndarray  # CAMERA_SHAPE float16 metres
    elevation: np.ndarray  # ELEVATION_SHAPE float16 metres
    known: np.ndarray  # ELEVATION_SHAPE bool
    state: np.ndarray  # (STATE_DIM,) float32
    waypoint: np.ndarray  # (2,) float32 robot frame


def frame_arrays(obs: Observation) -> FrameArrays:
    return FrameArrays(
        rgb=np.asarray(obs.rgb, dtype=np.uint8).reshape(*CAMERA_SHAPE, 3),
        depth=np.asarray(obs.depth, dtype=np.float16).reshape(CAMERA_SHAPE),
        elevation=np.asarray(obs.elevation, dtype=np.float16).reshape(ELEVATION_SHAPE),
        known=np.asarray(obs.elevation_known, dtype=bool).reshape(ELEVATION_SHAPE),
        state=obs.state.vector().astype(np.float32),
        waypoint=np.asarray(obs.waypoint, dtype=np.float32).reshape(2),
    )


def elevation_grid(elevation: np.ndarray | torch.Tensor, known: np.ndarray | torch.Tensor,
                   elevation_scale: float) -> torch.Tensor:
    """Batched elevation maps and known-masks -> the encoder's (N, 2, 32, 32) grid: height (over
    `elevation_scale`, clipped to [-2, 2], 0 where unknown) and known-mask, float32."""
    elev = _tensor(elevation).reshape(-1, 1, *ELEVATION_SHAPE).to(torch.float32)
    elev = torch.nan_to_num(elev / elevation_scale).clamp_(-2.0, 2.0)
    mask = _tensor(known).reshape(-1, 1, *ELEVATION_SHAPE).to(torch.float32)
    return torch.cat([elev * mask, mask], dim=1)


def encoder_inputs(rgb: np.ndarray | torch.Tensor, depth: np.ndarray | torch.Tensor,
                   elevation: np.ndarray | torch.Tensor, known: np.ndarray | torch.Tensor,
                   state: np.ndarray | torch.Tensor, depth_range: float,
                   elevation_scale: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Batched storage arrays (leading dims N) -> (image N,4,H,W; grid N,2,32,32; state N,15), float32."""
    rgb_t = _tensor(rgb).reshape(-1, *CAMERA_SHAPE, 3).to(torch.float32).div_(255.0)
    rgb_t = rgb_t.permute(0, 3, 1, 2)
    depth_t = _tensor(depth).reshape(-1, 1, *CAMERA_SHAPE).to(torch.float32)
    depth_t = (depth_t / depth_range).clamp_(0.0, 1.0)
    image = torch.cat([rgb_t, depth_t], dim=1)
    grid = elevation_grid(elevation, known, elevation_scale)
    state_t = _tensor(state).reshape(-1, STATE_DIM).to(torch.float32)
    state_t = torch.nan_to_num(state_t * torch.from_numpy(STATE_KEEP) / torch.from_numpy(STATE_SCALE))
    state_t = state_t.clamp_(-5.0, 5.0)
    return image, grid, state_t


# The left-right mirror (y -> -y in the robot frame). The body, the camera (on the centre line,
# symmetric field of view) and the robot-centred grid are symmetric, so a mirrored frame is one
# the robot could see in the mirrored world. State entries whose sign flips: roll (3), lateral
# velocity (7), roll and yaw rate (9, 11), lateral acceleration (13).
MIRROR_STATE_SIGN = torch.ones(STATE_DIM)
MIRROR_STATE_SIGN[[3, 7, 9, 11, 13]] = -1.0
MIRROR_PLANE = torch.tensor([1.0, -1.0])  # (x, y) waypoints, and (v, omega) commands alike


def mirror_inputs(image: torch.Tensor, grid: torch.Tensor,
                  state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """`encoder_inputs`' outputs of a frame -> those of its mirror image: camera columns reversed
    (image N,4,H,W), grid columns (which run along +y) reversed, the state's lateral signs flipped."""
    return image.flip(-1), grid.flip(-1), state * MIRROR_STATE_SIGN


def _tensor(a: np.ndarray | torch.Tensor) -> torch.Tensor:
    """A tensor view of a batch; observation arrays are read-only (the episode freezes them), and
    torch warns on those, so they are copied (a frame is a few kB)."""
    if isinstance(a, torch.Tensor):
        return a
    a = np.asarray(a)
    return torch.from_numpy(a if a.flags.writeable else a.copy())


def goal_features(waypoint: torch.Tensor, feature_range: float) -> torch.Tensor:
    """(..., 2) robot-frame waypoint -> (..., 3): unit bearing (cos, sin) and clipped distance."""
    dist = waypoint.norm(dim=-1, keepdim=True)
    unit = waypoint / dist.clamp_min(1e-6)
    return torch.cat([unit, (dist / feature_range).clamp(max=1.0)], dim=-1)


GOAL_FEATURES = 3
