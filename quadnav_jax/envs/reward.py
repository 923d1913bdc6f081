"""Reward shaping, eq. 4 of the paper."""

import jax.numpy as jnp


def navigation_reward(
    previous_distance: jnp.ndarray,
    distance: jnp.ndarray,
    drain: jnp.ndarray,
    reached_goal: jnp.ndarray,
    crashed_or_empty: jnp.ndarray,
    out_of_bounds: jnp.ndarray,
    *,
    progress_weight: float = 1.0,
    battery_divisor: float = 100.0,
    battery_in_reward: bool = True,
    goal_reward: float = 50.0,
    crash_penalty: float = 5.0,
    out_of_bounds_penalty: float = 5.0,
) -> jnp.ndarray:
    """Eq. 4, the four terms summed: progress ||X_g-X_{t-1}|| - ||X_g-X_t||, -drain/100,
    +50 on reaching the goal, -5 on a crash or an empty battery (and on leaving the arena)."""
    reward = progress_weight * (previous_distance - distance)
    if battery_in_reward:
        reward = reward - drain / battery_divisor
    reward = reward + goal_reward * reached_goal
    reward = reward - crash_penalty * crashed_or_empty - out_of_bounds_penalty * out_of_bounds
    return reward
