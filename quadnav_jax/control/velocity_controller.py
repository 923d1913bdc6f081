"""Cascaded velocity controller: the low-level loop that hector_quadrotor supplied in the paper.

velocity error -> desired acceleration -> collective thrust and desired attitude (yaw held at 0)
-> body torques (geometric attitude control on SO(3)) -> motor mixing -> clipped rotor thrusts.
It runs every physics substep; the policy only commands [Vx, Vy, Vz] once per control step.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from quadnav_jax.config import ControllerConfig
from quadnav_jax.physics.base import Kinematics
from quadnav_jax.physics.model import QuadrotorSpec
from quadnav_jax.physics.rotations import quat_to_rotation_matrix


def _vee(skew: jnp.ndarray) -> jnp.ndarray:
    """The vector of a 3x3 skew-symmetric matrix."""
    return jnp.stack([skew[2, 1], skew[0, 2], skew[1, 0]])


class VelocityController:
    """Turns a world-frame velocity command into four rotor thrusts; its state is an integrator."""

    def __init__(self, spec: QuadrotorSpec, config: ControllerConfig):
        self.spec = spec
        self.config = config
        inertia = np.asarray(spec.inertia)
        self._inertia = jnp.asarray(inertia)
        self._attitude_gain = jnp.asarray(inertia * config.attitude_frequency**2)
        self._rate_gain = jnp.asarray(inertia * 2 * config.attitude_damping * config.attitude_frequency)
        self._velocity_gain = jnp.asarray(
            [config.velocity_gain_xy, config.velocity_gain_xy, config.velocity_gain_z]
        )
        self._mixer_inverse = jnp.asarray(np.linalg.inv(spec.mixer_matrix()))
        self._max_horizontal_accel = spec.gravity * float(np.tan(config.max_tilt))

    def init_state(self) -> jnp.ndarray:
        """Zero integrated velocity error."""
        return jnp.zeros(3)

    def __call__(
        self, kinematics: Kinematics, velocity_command: jnp.ndarray, integral: jnp.ndarray
    ) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Rotor thrusts for one physics substep, and the updated integrator."""
        cfg, spec = self.config, self.spec
        velocity_error = velocity_command - kinematics.velocity
        integral = jnp.clip(
            integral + velocity_error * spec.timestep, -cfg.integral_limit, cfg.integral_limit
        )
        accel = self._velocity_gain * velocity_error + cfg.velocity_integral_gain * integral
        # Keep the requested tilt below max_tilt: scale the horizontal part, never the vertical.
        horizontal = jnp.linalg.norm(accel[:2])
        accel = accel.at[:2].multiply(
            jnp.minimum(1.0, self._max_horizontal_accel / jnp.maximum(horizontal, 1e-6))
        )
        force = spec.mass * (accel + jnp.array([0.0, 0.0, spec.gravity]))
        force = force.at[2].set(jnp.maximum(force[2], 0.1 * spec.mass * spec.gravity))

        rotation = quat_to_rotation_matrix(kinematics.quat)
        collective = jnp.dot(force, rotation[:, 2])
        # Desired attitude: body z along the force, heading (body x) as close to world x as it can.
        z_axis = force / jnp.linalg.norm(force)
        y_axis = jnp.cross(z_axis, jnp.array([1.0, 0.0, 0.0]))
        y_axis = y_axis / jnp.linalg.norm(y_axis)
        x_axis = jnp.cross(y_axis, z_axis)
        desired = jnp.stack([x_axis, y_axis, z_axis], axis=1)

        attitude_error = 0.5 * _vee(desired.T @ rotation - rotation.T @ desired)
        omega = kinematics.angular_velocity
        torque = (
            -self._attitude_gain * attitude_error
            - self._rate_gain * omega
            + jnp.cross(omega, self._inertia * omega)
        )
        thrusts = self._mixer_inverse @ jnp.concatenate([collective[None], torque])
        return jnp.clip(thrusts, spec.thrust_min, spec.thrust_max), integral
