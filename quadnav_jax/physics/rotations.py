"""Quaternion helpers shared by the controller and the physics backends (MuJoCo's w-x-y-z order)."""

import jax.numpy as jnp


def quat_to_rotation_matrix(quat: jnp.ndarray) -> jnp.ndarray:
    """Rotation matrix (body -> world) of a unit quaternion [w, x, y, z]."""
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    row0 = jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1)
    row1 = jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1)
    row2 = jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)
    return jnp.stack([row0, row1, row2], -2)


def euler_to_quat(roll: jnp.ndarray, pitch: jnp.ndarray, yaw: jnp.ndarray) -> jnp.ndarray:
    """Unit quaternion [w, x, y, z] of intrinsic z-y-x (yaw, pitch, roll) Euler angles."""
    cr, sr = jnp.cos(roll / 2), jnp.sin(roll / 2)
    cp, sp = jnp.cos(pitch / 2), jnp.sin(pitch / 2)
    cy, sy = jnp.cos(yaw / 2), jnp.sin(yaw / 2)
    return jnp.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        -1,
    )


def cos_tilt(quat: jnp.ndarray) -> jnp.ndarray:
    """Cosine of the angle between the body z axis and the world z axis (no transcendental)."""
    x, y = quat[..., 1], quat[..., 2]
    return 1 - 2 * (x * x + y * y)


def tilt_angle(quat: jnp.ndarray) -> jnp.ndarray:
    """Angle between the body z axis and the world z axis (radians)."""
    return jnp.arccos(jnp.clip(cos_tilt(quat), -1.0, 1.0))
