"""Eq. 4 as QuadNavEnv pays it: the terms of a step by how it ended (the `env.reward` variant,
an invalid action's penalty), the arena's bounds (section 3.5), and the reward of a stored step
recomputed for another goal (HER relabelling)."""

from __future__ import annotations

import jax.numpy as jnp

from quadnav_jax.config import OBS_BATTERY, OBS_POSITION, EnvConfig
from quadnav_jax.envs.reward import navigation_reward_terms
from quadnav_jax.envs.terminations import (
    INVALID_ACTION,
    OUT_OF_BOUNDS,
    RUNNING,
    SUCCESS,
    TIME_LIMIT,
    is_crash,
)


def outside_arena(config: EnvConfig, position: jnp.ndarray, taken_off: jnp.ndarray) -> jnp.ndarray:
    """Past the arena's bounds (section 3.5); the floor bound counts once taken off."""
    w = config.arena_half_width
    return (
        (jnp.abs(position[0]) > w)
        | (jnp.abs(position[1]) > w)
        | (position[2] > config.arena_z_max)
        | (taken_off & (position[2] < config.arena_z_min))
    )


def step_reward_terms(
    config: EnvConfig,
    previous_distance: jnp.ndarray,
    distance: jnp.ndarray,
    drain: jnp.ndarray,
    termination: jnp.ndarray,
) -> dict[str, jnp.ndarray]:
    """Eq. 4's terms (REWARD_TERMS) of a step that ended for `termination` (RUNNING: it goes
    on), in the `env.reward` variant: the one reward of `step` and of HER relabelling."""
    terms = navigation_reward_terms(
        previous_distance,
        distance,
        drain,
        termination == SUCCESS,
        is_crash(termination),
        termination == OUT_OF_BOUNDS,
        progress_weight=config.progress_weight,
        battery_divisor=config.battery_reward_divisor,
        battery_in_reward=config.battery_in_reward,
        goal_reward=config.goal_reward,
        crash_penalty=config.crash_penalty,
        out_of_bounds_penalty=config.out_of_bounds_penalty,
        shaped=config.reward == "shaped",
    )
    # An invalid action earns the crash penalty alone.
    invalid = termination == INVALID_ACTION
    return {
        name: jnp.where(
            invalid, -config.crash_penalty if name == "reward_penalty" else 0.0, term
        ).astype(jnp.float32)
        for name, term in terms.items()
    }


def relabelled_reward(
    config: EnvConfig,
    obs: jnp.ndarray,
    next_obs: jnp.ndarray,
    goal: jnp.ndarray,
    termination: jnp.ndarray,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(reward, terminal) of a stored step obs -> next_obs that ended for `termination`
    (under its own goal), recomputed for another `goal` (HER relabelling): eq. 4 by
    `step_reward_terms`, the battery term from the drop of the observed battery."""
    position = next_obs[OBS_POSITION]
    previous = jnp.linalg.norm(goal - obs[OBS_POSITION])
    distance = jnp.linalg.norm(goal - position)
    drain = obs[OBS_BATTERY] - next_obs[OBS_BATTERY] if config.observe_battery else jnp.zeros(())
    # The ending under the new goal, in `step`'s priority order: a crash, instability, empty
    # battery or invalid action stays what it was (it outranks success); otherwise reaching
    # the new goal is a success; a success for the old goal hid leaving the arena (recomputed
    # here; a vehicle that met a goal has taken off) and the time limit (RUNNING: both
    # bootstrap).
    termination = jnp.where(
        is_crash(termination),
        termination,
        jnp.where(
            distance < config.goal_radius,
            SUCCESS,
            jnp.where(
                termination == SUCCESS,
                jnp.where(outside_arena(config, position, True), OUT_OF_BOUNDS, RUNNING),
                termination,
            ),
        ),
    )
    reward = sum(step_reward_terms(config, previous, distance, drain, termination).values())
    terminal = (termination != RUNNING) & (termination != TIME_LIMIT)
    return reward, terminal.astype(jnp.float32)
