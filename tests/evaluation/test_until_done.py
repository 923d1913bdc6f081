"""The periodic evaluation's early-stopping rollout gives run_episode's outcomes, and stops when
the last episode ends (not at the time limit)."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from quadnav_jax.agents import Actor
from quadnav_jax.config import EnvConfig, RunConfig
from quadnav_jax.envs import QuadNavEnv
from quadnav_jax.evaluation.registry import build_controllers, make_policy_controller
from quadnav_jax.evaluation.rollout import run_episode, run_episodes_until_done

NUM_EPISODES, NUM_STEPS = 12, 150  # 150: the default time limit


def test_outcomes_match_run_episode_and_the_loop_stops_at_the_last_end():
    config = EnvConfig(physics="rigid")
    env = QuadNavEnv(config)
    actor = Actor(hidden_sizes=(8,), action_dim=3).init(jax.random.PRNGKey(3), jnp.zeros(env.observation_size))
    controllers = dict(agent=(make_policy_controller(None, config, env), actor))
    pid = build_controllers(["pid2"], RunConfig(env=config), env)["pid2"]  # stateful (integrators)
    controllers["pid2"] = (pid, pid.params)
    reset_key, act_key = jax.random.split(jax.random.PRNGKey(11))
    states = jax.vmap(env.reset)(jax.random.split(reset_key, NUM_EPISODES))
    steps_run = {}
    for name, (controller, params) in controllers.items():
        reference = jax.jit(jax.vmap(functools.partial(run_episode, env, controller, params, num_steps=NUM_STEPS)))(
            states, jax.random.split(act_key, NUM_EPISODES))
        outcome = jax.jit(functools.partial(run_episodes_until_done, env, controller, params,
                                            num_steps=NUM_STEPS))(states, act_key)
        np.testing.assert_array_equal(outcome.success, reference.success, err_msg=name)
        np.testing.assert_allclose(outcome.episode_return, reference.episode_return, rtol=1e-5, err_msg=name)
        np.testing.assert_allclose(outcome.battery_used, reference.battery_used, rtol=1e-5, err_msg=name)
        # The loop ran exactly as long as the longest episode (or to the time limit).
        assert int(outcome.steps_run) == int(np.max(reference.length)), name
        steps_run[name] = int(outcome.steps_run)
    # PID2 reaches goal A in every episode (64 steps here): the loop stopped there, not at 150.
    assert steps_run["pid2"] < NUM_STEPS / 2
