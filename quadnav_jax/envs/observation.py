"""The observation vector: eq. 1's entries, and the goal-dependent ones `EnvConfig.observation` adds.

Its layout is written once, in config/observation.py (OBS_POSITION, OBS_GOAL, OBS_BATTERY,
`EnvConfig.observation_features`); these functions are the only code that fills it, so the env,
HER's goal relabelling and the policy's observation adapter agree by construction.
"""

from __future__ import annotations

import jax.numpy as jnp

from quadnav_jax.config import OBS_GOAL, OBS_POSITION, EnvConfig

DIRECTION_EPSILON = 1e-6
"""Metres added in quadrature to the distance that normalises the unit vector toward the goal."""


def make_observation(
    config: EnvConfig, position: jnp.ndarray, goal: jnp.ndarray, battery: jnp.ndarray | None
) -> jnp.ndarray:
    """[..., observation_size] from position and goal [..., 3] and the battery level [...]
    (ignored, and may be None, where `config` does not observe it)."""
    parts = [position, goal]
    if config.observe_battery:
        parts.append(jnp.asarray(battery)[..., None])
    if config.goal_features_slice is not None:
        parts.append(goal_features(config, position, goal))
    return jnp.concatenate(parts, axis=-1).astype(jnp.float32)


def goal_features(config: EnvConfig, position: jnp.ndarray, goal: jnp.ndarray) -> jnp.ndarray:
    """The [..., 3] entries `config.observation` appends to eq. 1: goal - position ('relative')
    or the unit vector toward the goal ('direction')."""
    offset = goal - position
    if config.observation == "relative":
        return offset
    # A smoothed norm (+ DIRECTION_EPSILON^2 under the root): finite, with finite gradients through
    # the simulator, even at the goal itself.
    distance = jnp.sqrt(jnp.sum(jnp.square(offset), axis=-1, keepdims=True) + DIRECTION_EPSILON**2)
    return offset / distance


def with_goal(config: EnvConfig, obs: jnp.ndarray, goal: jnp.ndarray) -> jnp.ndarray:
    """`obs` [..., D] as if the goal were `goal` [..., 3]: the goal entries and those
    `config.observation` derives from it replaced (HER's relabelling)."""
    goal = jnp.broadcast_to(goal, obs.shape[:-1] + (3,)).astype(obs.dtype)
    obs = obs.at[..., OBS_GOAL].set(goal)
    appended = config.goal_features_slice
    if appended is not None:
        obs = obs.at[..., appended].set(goal_features(config, obs[..., OBS_POSITION], goal))
    return obs
