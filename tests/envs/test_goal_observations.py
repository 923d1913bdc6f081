"""The goal-dependent observations (env.observation=relative and direction) against a numpy
transcription of their documented layouts: eq. 1's entries in their places, then goal - position
or the unit vector toward the goal."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from envs_test_utils import FOUR_GOALS

from quadnav_jax.config import OBS_BATTERY, EnvConfig
from quadnav_jax.envs import QuadNavEnv
from quadnav_jax.envs.observation import make_observation, with_goal

RELATIVE = EnvConfig(physics="rigid", goals=FOUR_GOALS, observation="relative")


def numpy_observation(
    position, goal, battery, observe_battery: bool, observation: str = "relative"
) -> np.ndarray:
    """[x, y, z, gx, gy, gz, (battery,) gx - x, gy - y, gz - z] under 'relative', the last three
    divided by the distance under 'direction', written from the docstring."""
    position, goal = np.asarray(position, np.float64), np.asarray(goal, np.float64)
    battery_part = [np.asarray(battery, np.float64)[..., None]] if observe_battery else []
    offset = goal - position
    if observation == "direction":
        offset = offset / np.linalg.norm(offset, axis=-1, keepdims=True)
    return np.concatenate([position, goal, *battery_part, offset], axis=-1)


def random_rollout(config: EnvConfig):
    """Eight envs of four goals over 20 random steps under `config`: (env, [states])."""
    env = QuadNavEnv(config)
    reset, step = jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))
    state = reset(jax.random.split(jax.random.PRNGKey(0), 8))
    states, key = [state], jax.random.PRNGKey(1)
    for _ in range(20):
        key, action_key = jax.random.split(key)
        state = step(state, jax.random.uniform(action_key, (8, 3), minval=-1.0, maxval=1.0))
        states.append(state)
    return env, states


@pytest.fixture(scope="module")
def rollout():
    """`random_rollout` under observation=relative."""
    return random_rollout(RELATIVE)


def test_relative_observation_matches_numpy_every_step(rollout):
    env, states = rollout
    assert env.observation_size == 10 and RELATIVE.goal_features_slice == slice(7, 10)
    for state in states:
        quad = state.pipeline_state
        want = numpy_observation(
            state.info["position"], quad.goal, quad.battery, observe_battery=True
        )
        np.testing.assert_allclose(np.asarray(state.obs), want, rtol=1e-6, atol=1e-5)


def test_relative_observation_without_battery_and_eq1_unchanged():
    nobattery = dataclasses.replace(RELATIVE, observe_battery=False)
    state = jax.jit(QuadNavEnv(nobattery).reset)(jax.random.PRNGKey(3))
    want = numpy_observation(
        state.info["position"], state.pipeline_state.goal, None, observe_battery=False
    )
    assert nobattery.observation_features[6:] == ("goal_dx", "goal_dy", "goal_dz")
    np.testing.assert_allclose(np.asarray(state.obs), want, rtol=1e-6, atol=1e-6)
    # The same episode under eq. 1: the relative observation's first 7 entries, exactly.
    eq1 = dataclasses.replace(RELATIVE, observation="eq1")
    relative_state = jax.jit(QuadNavEnv(RELATIVE).reset)(jax.random.PRNGKey(3))
    eq1_state = jax.jit(QuadNavEnv(eq1).reset)(jax.random.PRNGKey(3))
    assert eq1.observation_size == 7 and eq1.goal_features_slice is None
    np.testing.assert_array_equal(eq1_state.obs, relative_state.obs[:7])


def test_scaled_offset_is_scaled_goal_minus_scaled_position(rollout):
    """Learners divide by observation_scale: the offset's scale keeps it the difference."""
    env, states = rollout
    scaled = np.asarray(states[-1].obs) / np.asarray(env.observation_scale())
    np.testing.assert_allclose(scaled[:, 7:10], scaled[:, 3:6] - scaled[:, 0:3], atol=1e-6)
    assert env.observation_scale()[OBS_BATTERY] == RELATIVE.battery_capacity


@pytest.mark.parametrize("observation", ["eq1", "relative", "direction"])
@pytest.mark.parametrize("observe_battery", [True, False])
def test_with_goal_rewrites_the_goal_and_its_offset(observation, observe_battery):
    config = dataclasses.replace(RELATIVE, observation=observation, observe_battery=observe_battery)
    rng = np.random.default_rng(0)
    position, old_goal, new_goal = (rng.uniform(-10, 10, (5, 3)) for _ in range(3))
    battery = rng.uniform(0, 200, 5)
    make = lambda goal: numpy_observation(  # noqa: E731
        position, goal, battery, observe_battery, observation
    )
    obs = make(old_goal)
    if observation == "eq1":  # eq. 1 alone: the numpy layout without the offset
        obs, want = obs[:, :-3], make(new_goal)[:, :-3]
    else:
        want = make(new_goal)
    got = with_goal(config, jnp.asarray(obs, jnp.float32), jnp.asarray(new_goal, jnp.float32))
    assert got.shape == (5, config.observation_size)
    np.testing.assert_allclose(np.asarray(got), want, rtol=1e-6, atol=1e-5)


DIRECTION = dataclasses.replace(RELATIVE, observation="direction")


def test_direction_observation_matches_numpy_every_step():
    """The same eight episodes as `rollout` under observation=direction: eq. 1's entries, then
    (goal - position) / distance, of unit length, at scale 1 for the learners."""
    env, states = random_rollout(DIRECTION)
    assert DIRECTION.observation_features[7:] == ("goal_ux", "goal_uy", "goal_uz")
    assert DIRECTION.goal_features_slice == slice(7, 10)
    np.testing.assert_array_equal(env.observation_scale()[7:], [1.0, 1.0, 1.0])
    for state in states:
        quad = state.pipeline_state
        want = numpy_observation(
            state.info["position"], quad.goal, quad.battery, True, observation="direction"
        )
        np.testing.assert_allclose(np.asarray(state.obs), want, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(state.obs[:, 7:], axis=-1), 1.0, atol=1e-5)


def test_direction_is_finite_with_finite_gradients_at_the_goal():
    """At the goal itself the unit vector is undefined: the smoothed distance makes it zero, and
    its gradient with respect to the position finite (gradients flow through the simulator)."""
    goal = jnp.asarray(FOUR_GOALS[0], jnp.float32)

    def direction_sum(position):
        return jnp.sum(make_observation(DIRECTION, position, goal, jnp.asarray(100.0))[7:])

    np.testing.assert_array_equal(make_observation(DIRECTION, goal, goal, 100.0)[7:], 0.0)
    assert np.all(np.isfinite(jax.grad(direction_sum)(goal)))
    assert np.all(np.isfinite(jax.grad(direction_sum)(goal + 1.0)))
