"""The batched kinematic skid-steer model both MPPI variants roll out.

A unicycle whose linear and angular velocity follow the command through a first-order lag
(a skid-steer base cannot change speed instantly). The full state is (x, y, yaw, v, omega)
in a local frame fixed at the robot's pose when the last sensor frame arrived, so the cost
map built from that frame stays valid while the planner acts between frames.

The model is split where it pays: the velocity lag is the recursive part and is what
pytorch-mppi steps, K samples at a time, T times; the pose is the integral of the velocity
sequence and is computed for all K x T states in one batched pass (`integrate_pose`), which
costs a fraction of stepping it T times. `predict` composes both for one state, so the
planner's own prediction between frames is the same model the sampler optimises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch

STATE_DIM = 5  # x, y, yaw, v, omega
VELOCITY_DIM = 2  # v, omega: the part of the state the sampler steps
CONTROL_DIM = 2  # commanded v, omega

# Time constants of the velocity lag, fitted to the simulated base's step response on flat concrete
# (warthog-2, 0 -> 3 m/s: 1.94 m/s after 0.4 s, 2.77 after 0.6 s; benchmarks/robot_turn_response.py,
# docs/mppi.md).
VELOCITY_TAU_S = 0.35
OMEGA_TAU_S = 0.10

# A skid-steer base turns by scrubbing its tyres sideways, and the simulated one (like a real
# one) turns less the faster it goes: asked for more, it scrubs and slows down instead. Measured
# steady yaw rates on flat concrete (warthog-2, docs/mppi.md): 2.25 rad/s in place, about 1.7 held
# at 1 m/s, 1.6 at 1.4 m/s, 1.27 at 1.7 m/s, 1.14 at 2.5 m/s, 1.04 at 2.9 m/s. The model caps the
# yaw rate at the least of these three limits:
YAW_RATE_AT_REST = 1.7  # rad/s: at 1 m/s a 2 rad/s command already slows the base to 0.56 m/s
LATERAL_ACCELERATION = 2.5  # m/s^2: v * omega the tyres hold while keeping the speed (1.5-2.5 m/s)
WHEEL_SPEED_LIMIT = 5.5  # m/s: the motors' free speed, v + omega * half track <= this
HALF_EFFECTIVE_TRACK = 0.95  # m: the simulated base's effective track (1.9 m, skid) over two


@dataclass(frozen=True)
class SkidSteerModel:
    """x_{t+1} = f(x_t, u_t); `dt` is one control period."""

    dt: float
    max_speed: float = 3.0  # the episode clamps commands to these limits, so the model does too
    min_speed: float = -1.0
    max_omega: float = 2.0
    velocity_tau: float = VELOCITY_TAU_S
    omega_tau: float = OMEGA_TAU_S
    _gains: torch.Tensor = field(init=False, repr=False, compare=False)
    _low: torch.Tensor = field(init=False, repr=False, compare=False)
    _high: torch.Tensor = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Exact discretisation of d(v, omega)/dt = (u - (v, omega)) / tau over one period.
        gains = [1.0 - math.exp(-self.dt / self.velocity_tau), 1.0 - math.exp(-self.dt / self.omega_tau)]
        object.__setattr__(self, "_gains", torch.tensor(gains, dtype=torch.float32))
        object.__setattr__(self, "_low", torch.tensor([self.min_speed, -self.max_omega]))
        object.__setattr__(self, "_high", torch.tensor([self.max_speed, self.max_omega]))

    def limit(self, control: torch.Tensor) -> torch.Tensor:
        """Commands clamped to what the robot accepts."""
        return torch.clamp(control, self._low, self._high)

    def command_for(self, control: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """The command to send from full state (5,): limits, and no more turn than the base holds at
        its speed (a skid-steer asked for more scrubs and slows down instead of turning harder)."""
        control = self.limit(control)
        cap = float(self.yaw_rate_limit(state[3:4])[0])
        return torch.stack((control[0], control[1].clamp(-cap, cap)))

    def yaw_rate_limit(self, v: torch.Tensor) -> torch.Tensor:
        """Largest yaw rate the base holds at speed v (same shape as v)."""
        speed = v.abs()
        by_grip = LATERAL_ACCELERATION / speed.clamp(min=1e-3)
        by_wheels = (WHEEL_SPEED_LIMIT - speed).mul_(1.0 / HALF_EFFECTIVE_TRACK)
        return torch.minimum(by_grip, by_wheels).clamp_(0.0, YAW_RATE_AT_REST)

    def velocity_step(self, velocity: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """(K, 2) velocities (v, omega) and (K, 2) commands -> (K, 2) velocities one period later."""
        return torch.lerp(velocity, self.limit(control), self._gains)

    def integrate_pose(self, start: torch.Tensor, velocities: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """Poses after each step of (..., T, 2) velocity sequences from `start` (x, y, yaw).

        The yaw rate is the lagged omega capped by `yaw_rate_limit`. Returns x, y, yaw (..., T)
        and the unit direction of travel cos, sin (..., T) during each step (mid-period heading:
        second-order accurate in yaw).
        """
        v, omega = velocities.unbind(-1)
        limit = self.yaw_rate_limit(v)
        omega = torch.maximum(torch.minimum(omega, limit), -limit)
        yaw = torch.cumsum(omega, dim=-1).mul_(self.dt).add_(start[2])
        yaw_mid = torch.add(yaw, omega, alpha=-0.5 * self.dt)
        cos, sin = torch.cos(yaw_mid), torch.sin(yaw_mid)
        x = torch.cumsum(v * cos, dim=-1).mul_(self.dt).add_(start[0])
        y = torch.cumsum(v * sin, dim=-1).mul_(self.dt).add_(start[1])
        return x, y, yaw, cos, sin

    def predict(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """One full state (5,) and command (2,) -> the state one control period later."""
        velocity = self.velocity_step(state[3:].view(1, VELOCITY_DIM), control.view(1, CONTROL_DIM))
        x, y, yaw, _, _ = self.integrate_pose(state[:3], velocity.view(1, 1, VELOCITY_DIM))
        return torch.cat((x.view(1), y.view(1), yaw.view(1), velocity.view(VELOCITY_DIM)))
