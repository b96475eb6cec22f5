"""The Warthog-like skid-steer UGV: loading, (v, omega) drive and per-wheel terrain contact."""

from __future__ import annotations

import math
from importlib import resources

import pybullet as p

from rider_bench.sim.scene import GROUP_BODY, GROUP_GROUND, GROUP_OBSTACLE, GROUP_WHEEL

WHEEL_RADIUS = 0.30
TRACK_WIDTH = 1.16  # metres between left and right wheel centres
WHEELBASE = 1.0
# Skid-steer wheels slip sideways when turning, so the effective track is wider than the
# geometric one; calibrated so a commanded omega is met on concrete (see tests/test_sim.py).
EFFECTIVE_TRACK = 1.9
BASE_HEIGHT = 0.40  # base centre above flat ground at rest
MAX_WHEEL_TORQUE = 120.0  # N m per wheel: about 4.8 m/s^2 of traction on flat ground
WHEEL_NAMES = ("front_left_joint", "front_right_joint", "rear_left_joint", "rear_right_joint")
WHEEL_OFFSETS = ((0.5, 0.58), (0.5, -0.58), (-0.5, 0.58), (-0.5, -0.58))  # robot-frame x, y
LEFT = (True, False, True, False)


def urdf_path() -> str:
    return str(resources.files("rider_bench.sim") / "assets" / "warthog.urdf")


class Robot:
    def __init__(self, client: int, x: float, y: float, z: float, yaw: float) -> None:
        self.client = client
        self.body = p.loadURDF(urdf_path(), [x, y, z], p.getQuaternionFromEuler([0, 0, yaw]),
                               flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        names = {p.getJointInfo(self.body, j, physicsClientId=client)[1].decode(): j
                 for j in range(p.getNumJoints(self.body, physicsClientId=client))}
        self.wheels = tuple(names[n] for n in WHEEL_NAMES)
        p.setCollisionFilterGroupMask(self.body, -1, GROUP_BODY, GROUP_GROUND | GROUP_OBSTACLE,
                                      physicsClientId=client)
        for j in self.wheels:
            p.setCollisionFilterGroupMask(self.body, j, GROUP_WHEEL, GROUP_GROUND, physicsClientId=client)
            p.changeDynamics(self.body, j, lateralFriction=1.0, rollingFriction=0.0, spinningFriction=0.0,
                             physicsClientId=client)
        p.changeDynamics(self.body, -1, lateralFriction=0.6, physicsClientId=client)
        self.wheel_class = [-1, -1, -1, -1]
        self.drive(0.0, 0.0)

    def drive(self, v: float, omega: float) -> None:
        """Wheel speeds from (v, omega): v_left = v - omega * B / 2, v_right = v + omega * B / 2."""
        half = 0.5 * omega * EFFECTIVE_TRACK
        left, right = (v - half) / WHEEL_RADIUS, (v + half) / WHEEL_RADIUS
        p.setJointMotorControlArray(
            self.body, self.wheels, p.VELOCITY_CONTROL,
            targetVelocities=[left if is_left else right for is_left in LEFT],
            forces=[MAX_WHEEL_TORQUE] * 4, physicsClientId=self.client)

    def wheel_points(self, x: float, y: float, yaw: float) -> list[tuple[float, float]]:
        """World (x, y) under each wheel from the base pose (plain math: runs every physics tick)."""
        c, s = math.cos(yaw), math.sin(yaw)
        return [(x + c * ox - s * oy, y + s * ox + c * oy) for ox, oy in WHEEL_OFFSETS]

    def set_wheel_terrain(self, wheel: int, class_index: int, friction: float, rolling: float) -> None:
        """Contact dynamics of one wheel; PyBullet calls are made only when the class changes."""
        if self.wheel_class[wheel] == class_index:
            return
        self.wheel_class[wheel] = class_index
        p.changeDynamics(self.body, self.wheels[wheel], lateralFriction=friction, rollingFriction=rolling,
                         physicsClientId=self.client)
