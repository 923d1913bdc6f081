"""The physics seam: one pure step `(state, motor_thrusts, vehicle) -> state` per backend."""

from __future__ import annotations

from typing import Any, Protocol

import jax.numpy as jnp
from flax import struct

from quadnav_jax.physics.model import QuadrotorSpec


@struct.dataclass
class Kinematics:
    """What the controller and the env read from any backend's state."""

    position: jnp.ndarray  # [3] world frame, body origin (centre of mass)
    quat: jnp.ndarray  # [4] w, x, y, z (body -> world)
    velocity: jnp.ndarray  # [3] world frame
    angular_velocity: jnp.ndarray  # [3] body frame


@struct.dataclass
class VehicleParams:
    """Per-episode model noise: the vehicle the episode flies (the controller does not know it)."""

    mass_scale: jnp.ndarray  # scales mass and inertia together (uniform density)
    thrust_scale: jnp.ndarray  # actual thrust = thrust_scale * commanded thrust

    @classmethod
    def nominal(cls) -> VehicleParams:
        """The vehicle of the MJCF itself, without noise."""
        return cls(mass_scale=jnp.float32(1.0), thrust_scale=jnp.float32(1.0))


class PhysicsBackend(Protocol):
    """A rigid quadrotor simulator; nothing else in the env knows which one runs."""

    spec: QuadrotorSpec

    def init_state(
        self, position: jnp.ndarray, quat: jnp.ndarray, angular_velocity: jnp.ndarray
    ) -> Any:
        """Physics state at `position`, attitude `quat`, body rates `angular_velocity`, no speed."""

    def step(self, state: Any, motor_thrusts: jnp.ndarray, vehicle: VehicleParams) -> Any:
        """Advance one physics timestep with the given (already clipped) rotor thrusts."""

    def kinematics(self, state: Any) -> Kinematics:
        """Position, attitude and velocities of the body."""
