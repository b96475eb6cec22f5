"""The Warthog-like skid-steer UGV: loading, (v, omega) commands and wheel traction.

The URDF's wheels are frictionless supports in PyBullet; traction comes from the tyre model
(tyres.py, computed by kernels.tyre_forces),
applied at each wheel's contact point on every physics tick with the friction and rolling
resistance of the terrain class under that wheel.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pybullet as p

from rider_bench.sim import kernels
from rider_bench.sim.scene import GROUP_BODY, GROUP_GROUND, GROUP_OBSTACLE, GROUP_WHEEL
from rider_bench.sim.terrain import TerrainGrid
from rider_bench.sim.tyres import TyreParams

WHEEL_RADIUS = 0.30
# Skid-steer wheels slip when turning, so the effective track is wider than the geometric
# one; calibrated so a commanded omega is roughly met on concrete (see tests/test_sim.py).
EFFECTIVE_TRACK = 1.6
BASE_HEIGHT = 0.40  # base centre above flat ground at rest
WHEEL_NAMES = ("front_left_joint", "front_right_joint", "rear_left_joint", "rear_right_joint")
LEFT = (True, False, True, False)
# Tyre compliance: a wheel deflects ~2 cm under its share of the weight, so all four wheels
# carry load on uneven ground (rigid contacts rest on two diagonal wheels).
TYRE_STIFFNESS = 3.0e4  # N/m
TYRE_DAMPING = 2900.0  # N s/m, about critical for a quarter of the robot


def urdf_path() -> str:
    return str(resources.files("rider_bench.sim") / "assets" / "warthog.urdf")


def robot_parameters_digest() -> str:
    """sha256 (16 hex digits) of everything that sets the base's dynamics: the URDF (masses,
    inertias, geometry), the wheel and tyre constants and the tyre model's defaults. Its value is
    registered per robot-model name in `robot_model.ROBOT_MODEL_DIGESTS`."""
    import hashlib

    with open(urdf_path(), "rb") as urdf:
        digest = hashlib.sha256(urdf.read())
    digest.update(repr((WHEEL_RADIUS, EFFECTIVE_TRACK, BASE_HEIGHT, TYRE_STIFFNESS, TYRE_DAMPING,
                        TyreParams())).encode())
    return digest.hexdigest()[:16]


class Robot:
    def __init__(self, client: int, x: float, y: float, z: float, yaw: float, terrain: TerrainGrid,
                 friction: list[float], rolling: list[float], ground: int,
                 tyres: TyreParams = TyreParams()) -> None:
        self.client = client
        self.terrain = terrain
        self.friction = friction
        self.rolling = rolling
        self.ground = ground
        self.tyres = tyres
        self.body = p.loadURDF(urdf_path(), [x, y, z], p.getQuaternionFromEuler([0, 0, yaw]),
                               flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        names = {p.getJointInfo(self.body, j, physicsClientId=client)[1].decode(): j
                 for j in range(p.getNumJoints(self.body, physicsClientId=client))}
        self.wheels = tuple(names[n] for n in WHEEL_NAMES)
        self.slot = {link: k for k, link in enumerate(self.wheels)}
        p.setCollisionFilterGroupMask(self.body, -1, GROUP_BODY, GROUP_GROUND | GROUP_OBSTACLE,
                                      physicsClientId=client)
        for j in self.wheels:
            p.setCollisionFilterGroupMask(self.body, j, GROUP_WHEEL, GROUP_GROUND, physicsClientId=client)
            p.changeDynamics(self.body, j, lateralFriction=0.0, rollingFriction=0.0, spinningFriction=0.0,
                             contactStiffness=TYRE_STIFFNESS, contactDamping=TYRE_DAMPING,
                             physicsClientId=client)
        p.changeDynamics(self.body, -1, lateralFriction=0.6, physicsClientId=client)
        self.surface_speed = [0.0, 0.0, 0.0, 0.0]
        self.wheel_loads = [0.0, 0.0, 0.0, 0.0]
        self._sums = np.zeros((4, 7))
        self._out = np.zeros((4, 6))
        self._grid = np.array([terrain.origin_x, terrain.origin_y, terrain.inv_resolution, terrain.rows,
                               terrain.cols], dtype=np.float64)
        self._coeffs = np.array([friction, rolling], dtype=np.float64)
        self._params = np.array([tyres.stall_force, tyres.free_speed, tyres.slip_scale,
                                 tyres.slip_angle_scale, tyres.low_speed, tyres.rolling_smoothing])
        self.command(0.0, 0.0)

    def apply_traction(self, contacts: tuple, pos: tuple, quat: tuple, lin: tuple, ang: tuple) -> None:
        """Tyre forces for the next physics step, from this step's wheel contacts (hot path).

        The forces come from kernels.tyre_forces (the model of tyres.py); without numba the same
        function runs as plain Python."""
        acc = [0.0] * 28  # per wheel: load, load-weighted point (3) and normal (3)
        slot, ground = self.slot, self.ground
        for c in contacts:
            k = slot.get(c[3])
            f = c[9]
            if k is None or c[2] != ground or f <= 0.0:
                continue
            q, n = c[6], c[7]
            b = 7 * k
            acc[b] += f
            acc[b + 1] += f * q[0]
            acc[b + 2] += f * q[1]
            acc[b + 3] += f * q[2]
            acc[b + 4] += f * n[0]
            acc[b + 5] += f * n[1]
            acc[b + 6] += f * n[2]
        loads = acc[0::7]
        self.wheel_loads = loads
        if max(loads) <= 0.0:
            return
        kernels.tyre_forces(np.array(acc).reshape(4, 7), np.array(pos + quat + lin + ang), self._speed_array,
                            self.terrain.flat_terrain, self._grid, self._coeffs, self._params, self._out)
        for k, row in enumerate(self._out.tolist()):
            if loads[k] > 0.0:
                p.applyExternalForce(self.body, -1, row[:3], row[3:], p.WORLD_FRAME,
                                     physicsClientId=self.client)

    def command(self, v: float, omega: float) -> None:
        """Wheel surface speeds from (v, omega): v_left = v - omega * B / 2, v_right = v + omega * B / 2."""
        half = 0.5 * omega * EFFECTIVE_TRACK
        left, right = v - half, v + half
        self.surface_speed = [left if is_left else right for is_left in LEFT]
        self._speed_array = np.array(self.surface_speed)
        # Spin the (frictionless) wheels for the GUI; it has no effect on the dynamics.
        p.setJointMotorControlArray(self.body, self.wheels, p.VELOCITY_CONTROL,
                                    targetVelocities=[u / WHEEL_RADIUS for u in self.surface_speed],
                                    forces=[5.0] * 4, physicsClientId=self.client)

