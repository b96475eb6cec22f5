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

# Time constants of the velocity lag. The simulated base reaches a commanded speed within a
# few tenths of a second (docs/mppi.md has the measured step response).
VELOCITY_TAU_S = 0.25
OMEGA_TAU_S = 0.15


@dataclass(frozen=True)
class SkidSteerModel:
    """x_{t+1} = f(x_t, u_t); `dt` is one control period."""

    dt: float
    velocity_tau: float = VELOCITY_TAU_S
    omega_tau: float = OMEGA_TAU_S
    _gains: torch.Tensor = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Exact discretisation of d(v, omega)/dt = (u - (v, omega)) / tau over one period.
        gains = [1.0 - math.exp(-self.dt / self.velocity_tau), 1.0 - math.exp(-self.dt / self.omega_tau)]
        object.__setattr__(self, "_gains", torch.tensor(gains, dtype=torch.float32))

    def velocity_step(self, velocity: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """(K, 2) velocities (v, omega) and (K, 2) commands -> (K, 2) velocities one period later."""
        return torch.lerp(velocity, control, self._gains)

    def integrate_pose(self, start: torch.Tensor, velocities: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """Poses after each step of (..., T, 2) velocity sequences from `start` (x, y, yaw).

        Returns x, y, yaw (..., T) and the unit direction of travel cos, sin (..., T) during each
        step (mid-period heading: second-order accurate in yaw).
        """
        v, omega = velocities.unbind(-1)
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
