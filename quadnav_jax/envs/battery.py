"""Battery drain, eq. 3 of the paper."""

import jax.numpy as jnp


def battery_drain(velocity: jnp.ndarray, exponent: float = 1.1) -> jnp.ndarray:
    """Eq. 3: ||V||^1.1 with V = [1+|vx|, 1+|vy|, 1+|vz|] (the amount the battery falls by).

    The +1 makes hovering drain sqrt(3)^1.1 = 1.83 per control step. `velocity` has shape [..., 3].
    """
    shifted = 1.0 + jnp.abs(velocity)
    return jnp.linalg.norm(shifted, axis=-1) ** exponent
