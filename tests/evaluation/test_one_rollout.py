"""`evaluate_controllers` flies every controller in one rollout of all their episodes: with rigid
physics each controller's episodes must be bit for bit those it flies alone (the one-controller
call, a rollout of its own), and the env step must be traced once, not once per controller."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from quadnav_jax.agents import Actor
from quadnav_jax.agents.policy import make_policy_controller
from quadnav_jax.config import EnvConfig, RunConfig, replace
from quadnav_jax.controller_registry import build_controllers
from quadnav_jax.envs import QuadNavEnv
from quadnav_jax.evaluation.evaluator import evaluate_controllers

EPISODES = 6
STEPS = 60


@pytest.fixture(scope="module")
def env() -> QuadNavEnv:
    return QuadNavEnv(EnvConfig(physics="rigid", max_episode_steps=STEPS))


@pytest.fixture(scope="module")
def controllers(env):
    """PID1 (stateful: an integrator), PID2, the straight line and two random actors: episodes
    of different lengths and endings, controller states of different structures."""
    classical = build_controllers(
        ["pid1", "pid2", "straight_line"], replace(RunConfig(), env=env.config), env
    )
    obs_dim = env.observation_size
    actors = {
        f"actor{seed}": make_policy_controller(
            Actor(hidden_sizes=(16,), action_dim=3).init(
                jax.random.PRNGKey(seed), jnp.zeros(obs_dim)
            ),
            env.config,
            env,
        )
        for seed in (0, 1)
    }
    return {**classical, **actors}


def test_each_controller_flies_what_it_flies_alone(env, controllers):
    key = jax.random.PRNGKey(7)
    together = evaluate_controllers(env, controllers, key, num_episodes=EPISODES)
    lengths = set()
    for name, controller in controllers.items():
        alone = evaluate_controllers(env, {name: controller}, key, num_episodes=EPISODES)[name]
        lengths.add(int(np.max(alone.length)))
        for field in alone.__dataclass_fields__:
            np.testing.assert_array_equal(
                np.asarray(getattr(together[name], field)),
                np.asarray(getattr(alone, field)),
                err_msg=f"{name}.{field}",
            )
    # The comparison means something only if the controllers' longest episodes differ: the
    # shared rollout runs on after a controller's own episodes have all ended.
    assert len(lengths) > 1


def test_the_env_step_is_traced_once(env, controllers, monkeypatch):
    calls = []
    step = QuadNavEnv.step

    def counting_step(self, state, action):
        calls.append(1)
        return step(self, state, action)

    monkeypatch.setattr(QuadNavEnv, "step", counting_step)
    # A fresh episode count: a new trace, not the cached program of the test above.
    evaluate_controllers(env, controllers, jax.random.PRNGKey(0), num_episodes=EPISODES + 1)
    assert len(calls) == 1
