"""Wheel-ground forces of the skid-steer UGV, computed per wheel on every physics tick.

Why not PyBullet's own wheel friction: its sequential-impulse solver treats four rolling
wheels with sticking contacts as an over-constrained system and settles on a compromise in
which no contact slides, so a skid-steer barely turns while moving (measured: 0.07 rad/s for
a differential that should give 0.78 rad/s). Here the wheels are frictionless supports in
PyBullet and the robot adds the traction forces (compiled: kernels.tyre_forces, the one
implementation), from a standard slip-based tyre model:

* longitudinal: F_x = mu N (1 - exp(-|s| / s0)) sign(s), slip ratio s = (u - v_x) / max(|u|, |v_x|, V0),
  with u the wheel's surface speed set by the motor; capped by the motor's DC torque-speed line;
* lateral: F_y = -mu N (1 - exp(-|a| / a0)) sign(v_y), slip angle a = atan2(|v_y|, max(|v_x|, V0));
* friction circle |(F_x, F_y)| <= mu N (a sliding tyre has no spare lateral grip: that is
  what lets a skid-steer turn);
* rolling resistance F_rr = -C_rr N, smoothed through zero speed.

mu and C_rr come from the terrain class under the wheel's contact point, every tick, so mud
(low mu, high C_rr) slips and slows the robot. s0 grows as mu falls (soft ground needs more
slip to build traction).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TyreParams:
    radius: float = 0.30
    stall_force: float = 800.0  # N per wheel at zero speed (240 N m motor torque at 0.3 m)
    # m/s surface speed where the motor's torque reaches zero. The paper's Warthog "is capable of
    # navigating at a max speed of 5 m/s" (section IV), so its motors still pull above that; at
    # 3.6 m/s (warthog-1) the outer wheels of a turn at 2-3 m/s had no drive left and the robot
    # hardly turned while driving (docs/simulation.md, benchmarks/robot_turn_response.py).
    free_speed: float = 5.5
    slip_scale: float = 0.12  # s0 = slip_scale / mu
    slip_angle_scale: float = 0.45  # a0, radians: soft enough that the robot turns while moving
    low_speed: float = 1.0  # V0, m/s: keeps the model smooth (and explicit-step stable) near standstill
    rolling_smoothing: float = 0.1  # m/s

