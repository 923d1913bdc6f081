"""The gymnasium adapters: check_env passes; the vector env is numpy in and out, tells terminated
from truncated by the termination reason, and has the Box spaces of the velocity limit and arena."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")  # the optional extra [gym]; the test extra installs it

from gymnasium.utils.env_checker import check_env

from quadnav_jax.config import EnvConfig
from quadnav_jax.envs import QuadNavEnv, load
from quadnav_jax.envs.gymnasium_adapter import (
    OBSERVATION_MARGIN,
    QuadNavGymEnv,
    QuadNavVectorEnv,
    observation_space,
    register_envs,
)
from quadnav_jax.envs.terminations import BATTERY_EMPTY, TIME_LIMIT

N = 4
VELOCITY_LIMIT = (1.0, 2.0, 0.5)


def test_check_env_passes_on_the_registered_env():
    assert "quadnav_jax/goalB-v0" in register_envs()
    env = gymnasium.make("quadnav_jax/goalA-v0", physics="rigid", battery_capacity=150.0)
    assert env.unwrapped.env.config.battery_capacity == 150.0  # keywords reach EnvConfig
    check_env(env.unwrapped, skip_render_check=True)


def test_single_env_matches_the_jax_env_step_by_step():
    gym_env = QuadNavGymEnv("goalA", physics="rigid", velocity_limit=VELOCITY_LIMIT)
    obs, _ = gym_env.reset(seed=3)
    state = gym_env._state  # the same start: replay the same actions on the jax env itself
    raw_step = jax.jit(gym_env.env.step)
    for command in ([0.5, -1.0, 0.5], [-1.0, 2.0, 0.25], [0.0, 0.0, 0.5]):
        obs, reward, terminated, truncated, info = gym_env.step(np.asarray(command, np.float32))
        state = raw_step(state, jnp.asarray(command) / jnp.asarray(VELOCITY_LIMIT))
        assert isinstance(obs, np.ndarray) and obs.dtype == np.float32 and isinstance(reward, float)
        np.testing.assert_allclose(obs, np.asarray(state.obs), rtol=1e-6)
        np.testing.assert_allclose(reward, float(state.reward), rtol=1e-6)
        np.testing.assert_allclose(np.asarray(state.info["commanded_velocity"]), command, rtol=1e-6)
        assert not terminated and not truncated and not info["is_success"]


def test_spaces_come_from_the_velocity_limit_and_the_arena():
    env = QuadNavVectorEnv("goalA", num_envs=N, physics="rigid", velocity_limit=VELOCITY_LIMIT)
    config = env.env.config
    np.testing.assert_array_equal(env.single_action_space.high, VELOCITY_LIMIT)
    np.testing.assert_array_equal(env.single_action_space.low, -np.asarray(VELOCITY_LIMIT))
    w, m = config.arena_half_width, OBSERVATION_MARGIN
    high = env.single_observation_space.high
    np.testing.assert_array_equal(high[:6], [w + m, w + m, config.arena_z_max + m] * 2)
    assert high[6] == config.battery_capacity
    # goal A observes the unit vector toward the goal after eq. 1 (observation=direction)
    np.testing.assert_array_equal(high[7:], [1.0, 1.0, 1.0])
    assert env.action_space.shape == (N, 3) and env.observation_space.shape == (N, 10)
    # eq. 1 without the battery, then the unit vector toward the goal
    assert QuadNavGymEnv(load("goalA_nobattery", physics="rigid")).observation_space.shape == (9,)


@pytest.fixture(scope="module")
def vector_env():
    """Hovering drains sqrt(3)^1.1 = 1.83 a step (eq. 3): a 6.0 battery empties on step 4 (the
    limit is 10); an 8.0 one lasts past the 4-step limit, which ends its episodes instead."""
    return {
        capacity: QuadNavVectorEnv(
            "goalA",
            num_envs=N,
            physics="rigid",
            battery_capacity=capacity,
            max_episode_steps=4 if capacity > 7 else 10,
        )
        for capacity in (6.0, 8.0)
    }


@pytest.mark.parametrize("capacity, reason", [(6.0, BATTERY_EMPTY), (8.0, TIME_LIMIT)])
def test_vector_env_terminated_or_truncated_from_the_reason(vector_env, capacity, reason):
    env = vector_env[capacity]
    obs, info = env.reset(seed=0)
    assert obs.shape == (N, 10) and obs.dtype == np.float32 and np.all(obs[:, 6] == capacity)
    hover = np.zeros((N, 3), np.float32)
    for t in range(1, 5):
        previous = obs
        obs, reward, terminated, truncated, info = env.step(hover)
        assert all(isinstance(x, np.ndarray) for x in (obs, reward, terminated, truncated))
        assert env.observation_space.contains(obs) and reward.shape == (N,)
        if t < 4:
            assert not terminated.any() and not truncated.any() and not info["_final_obs"].any()
            np.testing.assert_array_equal(obs, info["final_obs"])
    assert np.all(info["termination"] == reason)
    np.testing.assert_array_equal(terminated, reason != TIME_LIMIT)
    np.testing.assert_array_equal(truncated, reason == TIME_LIMIT)
    # Same-step auto-reset: obs is the next episode's first, final_obs where this one ended.
    assert np.all(info["_final_obs"]) and np.all(obs[:, 6] == capacity)
    np.testing.assert_allclose(info["final_obs"][:, 6], capacity - info["battery_used"], rtol=1e-5)
    assert np.all(info["final_obs"][:, 6] < previous[:, 6])
    np.testing.assert_array_equal(obs[:, 3:6], np.tile([-10.0, 10.0, 3.0], (N, 1)))


def test_relative_observation_space_holds_the_offsets_of_the_whole_arena():
    """observation=relative: 10 entries, and goal - position within the box for a goal and a
    vehicle in opposite corners of the arena (plus its margin)."""
    config = EnvConfig(physics="rigid", observation="relative")
    space = observation_space(config)
    w, m, top = config.arena_half_width, OBSERVATION_MARGIN, config.arena_z_max
    assert space.shape == (config.observation_size,) == (10,)
    low, high = np.array([-w - m, -w - m, -m]), np.array([w + m, w + m, top + m])
    far = np.concatenate([low, high, [config.battery_capacity], high - low]).astype(np.float32)
    assert space.contains(far) and space.contains(
        np.concatenate([high, low, [0.0], low - high]).astype(np.float32)
    )
    assert not space.contains(far + np.float32(0.5))
    state = QuadNavEnv(config).reset(jax.random.PRNGKey(0))
    assert space.contains(np.asarray(state.obs))


def test_direction_observation_space_holds_unit_vectors_and_passes_check_env():
    """observation=direction: 10 entries, the last three in [-1, 1]; a rollout of random
    commands stays inside the box and gymnasium's own checker accepts the env."""
    config = EnvConfig(physics="rigid", observation="direction", max_episode_steps=30)
    space = observation_space(config)
    assert space.shape == (10,)
    np.testing.assert_array_equal(space.low[7:], [-1.0] * 3)
    np.testing.assert_array_equal(space.high[7:], [1.0] * 3)
    env = QuadNavGymEnv(QuadNavEnv(config))
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        assert space.contains(obs)
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, _ = env.reset(seed=int(rng.integers(1000)))
    check_env(QuadNavGymEnv(QuadNavEnv(config)), skip_render_check=True)
