"""Probe problems with a known Q* (rejax's habit): the learners must recover Q* and the argmax.

Synthetic batches replace an environment, so these test only the learner.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from quadnav_jax.agents import Batch, LearnerHParams, ddpg, policy_apply, td3

PROBE_HP = LearnerHParams(
    actor_lr=1e-3, critic_lr=1e-3, tau=0.125, gamma=0.5, hidden_sizes=(64, 64), critic_hidden_sizes=(64, 64)
)
OBS_DIM, ACT_DIM = 2, 2
NUM_UPDATES, BATCH = 3000, 128


def optimal_action(obs: jax.Array) -> jax.Array:
    return 0.5 * obs  # inside (-1, 1) for obs in (-1, 1)


def bandit_batches(key: jax.Array) -> Batch:
    """One-step problem: r = -||a - a*(s)||^2 and always terminal, so Q*(s, a) = r(s, a)."""
    k_obs, k_act, k_next = jax.random.split(key, 3)
    obs = jax.random.uniform(k_obs, (NUM_UPDATES, BATCH, OBS_DIM), minval=-1, maxval=1)
    action = jax.random.uniform(k_act, (NUM_UPDATES, BATCH, ACT_DIM), minval=-1, maxval=1)
    reward = -jnp.sum(jnp.square(action - optimal_action(obs)), axis=-1)
    next_obs = jax.random.uniform(k_next, obs.shape, minval=-1, maxval=1)
    return Batch(obs, action, reward, next_obs, jnp.ones(reward.shape))


def bootstrap_batches(key: jax.Array) -> Batch:
    """r = 1 always; terminal iff obs[0] > 0; s' uniform. With gamma = 0.5:
    Q*(terminal-state) = 1, Q*(other) = V with V = 1 + gamma (1/2 * 1 + 1/2 * V) = 5/3."""
    k_obs, k_act, k_next = jax.random.split(key, 3)
    obs = jax.random.uniform(k_obs, (NUM_UPDATES, BATCH, OBS_DIM), minval=-1, maxval=1)
    action = jax.random.uniform(k_act, (NUM_UPDATES, BATCH, ACT_DIM), minval=-1, maxval=1)
    next_obs = jax.random.uniform(k_next, obs.shape, minval=-1, maxval=1)
    terminal = (obs[..., 0] > 0).astype(jnp.float32)
    return Batch(obs, action, jnp.ones(terminal.shape), next_obs, terminal)


@functools.partial(jax.jit, static_argnums=(0, 1))
def train(alg, make_batches, key: jax.Array):
    init_key, data_key, update_key = jax.random.split(key, 3)
    state = alg.init(init_key, OBS_DIM, ACT_DIM, PROBE_HP)
    state, metrics = alg.multi_update(state, make_batches(data_key), update_key)
    return state


def critic_q(alg, state, obs, action):
    critic = (alg._critic)(state.hparams)
    out = critic.apply(state.critic_params, obs, action)
    return out[0] if isinstance(out, tuple) else out


@pytest.mark.parametrize("alg", [ddpg, td3], ids=["ddpg", "td3"])
def test_bandit_probe_learns_q_and_optimal_action(alg):
    state = train(alg, bandit_batches, jax.random.key(0))
    test_key = jax.random.key(123)
    obs = jax.random.uniform(test_key, (512, OBS_DIM), minval=-0.9, maxval=0.9)
    action = jax.random.uniform(jax.random.fold_in(test_key, 1), (512, ACT_DIM), minval=-1, maxval=1)
    q_star = -np.sum((np.asarray(action) - 0.5 * np.asarray(obs)) ** 2, axis=-1)  # range [-4.5, 0]
    q = np.asarray(critic_q(alg, state, obs, action))
    assert np.mean(np.abs(q - q_star)) < 0.05
    greedy = np.asarray(policy_apply(state.actor_params, obs))
    error = np.abs(greedy - 0.5 * np.asarray(obs))
    # The untrained (~zero) policy scores mean |error| 0.225 and mean regret 0.167 on these states;
    # the critic's fit error near the argmax (~0.03 per axis) bounds what the actor can reach.
    assert np.mean(error) < 0.06
    assert np.mean(np.sum(error**2, axis=-1)) < 0.01


@pytest.mark.parametrize("alg", [ddpg, td3], ids=["ddpg", "td3"])
def test_bootstrap_probe_learns_discounted_value(alg):
    state = train(alg, bootstrap_batches, jax.random.key(1))
    obs = jax.random.uniform(jax.random.key(9), (1024, OBS_DIM), minval=-1, maxval=1)
    action = policy_apply(state.actor_params, obs)
    q = np.asarray(critic_q(alg, state, obs, action))
    is_terminal = np.asarray(obs[:, 0] > 0)
    # Away from the decision boundary x = 0, where the MLP must interpolate a step.
    far = np.abs(np.asarray(obs[:, 0])) > 0.1
    np.testing.assert_allclose(np.mean(q[is_terminal & far]), 1.0, atol=0.05)
    np.testing.assert_allclose(np.mean(q[~is_terminal & far]), 5.0 / 3.0, atol=0.05)
