"""The observation vector: eq. 1's entries, and the goal-relative ones of `observation=relative`.

Its layout is written once, in config/observation.py (OBS_POSITION, OBS_GOAL, OBS_BATTERY,
`EnvConfig.observation_features`); these functions are the only code that fills it, so the env,
HER's goal relabelling and the policy's observation adapter agree by construction.
"""

from __future__ import annotations

import jax.numpy as jnp

from quadnav_jax.config import OBS_GOAL, OBS_POSITION, EnvConfig


def make_observation(
    config: EnvConfig, position: jnp.ndarray, goal: jnp.ndarray, battery: jnp.ndarray | None
) -> jnp.ndarray:
    """[..., observation_size] from position and goal [..., 3] and the battery level [...]
    (ignored, and may be None, where `config` does not observe it)."""
    parts = [position, goal]
    if config.observe_battery:
        parts.append(jnp.asarray(battery)[..., None])
    if config.observation == "relative":
        parts.append(goal - position)
    return jnp.concatenate(parts, axis=-1).astype(jnp.float32)


def with_goal(config: EnvConfig, obs: jnp.ndarray, goal: jnp.ndarray) -> jnp.ndarray:
    """`obs` [..., D] as if the goal were `goal` [..., 3]: the goal entries and, under
    observation=relative, goal - position replaced (HER's relabelling)."""
    goal = jnp.broadcast_to(goal, obs.shape[:-1] + (3,)).astype(obs.dtype)
    obs = obs.at[..., OBS_GOAL].set(goal)
    offset = config.goal_offset_slice
    if offset is not None:
        obs = obs.at[..., offset].set(goal - obs[..., OBS_POSITION])
    return obs
