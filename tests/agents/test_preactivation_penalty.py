"""agent.preactivation_penalty: the actor's loss gains lambda x mean ||pre-tanh action||^2.

Reference: with a critic that gives the same Q to every action (all-zero weights, updated with a
negligible learning rate), dQ/da = 0, so the actor's whole gradient is the penalty's 2 lambda x
pre-activation. Adam's first step moves each weight by lr x sign(gradient): the output bias of a
saturated action (pre-activation -5) rises by exactly actor_lr, and without the penalty nothing
moves.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from agents_test_utils import algo_config, fast_jit
from test_learner_numpy_reference import ACT_DIM, OBS_DIM, fixed_batch

from quadnav_jax.agents import Hyperparams, actor_critic

update = fast_jit(actor_critic.update)


def saturated_state(penalty: float):
    agent = algo_config(
        "ddpg",
        actor_hidden_sizes=(16,),
        critic_hidden_sizes=(16,),
        critic_lr=1e-12,
        preactivation_penalty=penalty,
    )
    state = actor_critic.init(jax.random.key(0), obs_dim=OBS_DIM, action_dim=ACT_DIM, agent=agent)
    params = state.actor_params["params"]
    output = dict(params["output"], bias=jnp.full((ACT_DIM,), -5.0))
    actor_params = {"params": dict(params, output=output)}
    zero_critic = jax.tree.map(jnp.zeros_like, state.critic_params)
    return state.replace(
        actor_params=actor_params,
        critic_params=zero_critic,
        critic_target_params=zero_critic,
        hparams=Hyperparams.from_config(agent),
    ), agent


@pytest.mark.parametrize("penalty", [0.0, 0.5])
def test_penalty_pulls_a_saturated_action_back(penalty):
    state, agent = saturated_state(penalty)
    new_state, metrics = update(state, fixed_batch(), jax.random.key(0))
    old_bias = np.asarray(state.actor_params["params"]["output"]["bias"])
    new_bias = np.asarray(new_state.actor_params["params"]["output"]["bias"])
    expected_step = agent.actor_lr if penalty > 0 else 0.0
    np.testing.assert_allclose(
        new_bias - old_bias, expected_step, rtol=0, atol=1e-6
    )  # float32 ulp at 5: 5e-7
    # The reported actor loss stays -mean Q (here 0), without the penalty term.
    assert abs(float(metrics["actor_loss"])) < 1e-6


def test_penalty_is_traced():
    """A new penalty value reuses the compiled update (a traced hyperparameter, not static)."""
    compiled = jax.jit(actor_critic.update)
    for penalty in (0.0, 0.5):
        state, _ = saturated_state(penalty)
        compiled(state, fixed_batch(), jax.random.key(0))
    assert compiled._cache_size() == 1
