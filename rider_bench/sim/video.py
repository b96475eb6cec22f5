"""Real rendered images through PyBullet's TinyRenderer, for pictures and videos only.

The benchmark's camera is ray-cast (sensors.py): getCameraImage costs tens of ms a frame
and grows with the world. This chase view is for looking at a trial, never for planners.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from rider_bench.sim.episode import Episode


def chase_image(ep: Episode, width: int = 320, height: int = 240, distance: float = 6.0,
                elevation_deg: float = 25.0, fov_deg: float = 60.0) -> np.ndarray:
    """(height, width, 3) uint8 view from behind and above the robot."""
    pos, q = p.getBasePositionAndOrientation(ep.robot.body, physicsClientId=ep.client)
    yaw = p.getEulerFromQuaternion(q)[2]
    el = math.radians(elevation_deg)
    eye = [pos[0] - distance * math.cos(el) * math.cos(yaw), pos[1] - distance * math.cos(el) * math.sin(yaw),
           pos[2] + distance * math.sin(el)]
    view = p.computeViewMatrix(eye, list(pos), [0, 0, 1], physicsClientId=ep.client)
    proj = p.computeProjectionMatrixFOV(fov_deg, width / height, 0.1, 100.0, physicsClientId=ep.client)
    _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                                        physicsClientId=ep.client)
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3]
