"""DDPG learner, paper Algorithm 1 (section 3.4): one critic, no target smoothing, no delay.

Per update on a minibatch:
  y = r + gamma (1 - terminal) Q'(s', mu'(s'))            (target networks)
  critic: minimise mean (y - Q(s, a))^2
  actor:  maximise mean Q(s, mu(s))                      (deterministic policy gradient)
  targets: theta' <- tau theta + (1 - tau) theta'         (every update)
"""

from __future__ import annotations

from typing import Tuple

import jax

from quadnav_jax.agents.common import (
    Batch,
    LearnerHParams,
    LearnerState,
    Metrics,
    Params,
    QHeadsFn,
    actor_critic_update,
    init_learner,
    normalize_hparams,
    policy_apply,
    scan_updates,
)
from quadnav_jax.agents.networks import Critic

__all__ = ["init", "update", "multi_update", "policy_apply"]


def _critic(hparams: LearnerHParams) -> Critic:
    return Critic(hidden_sizes=hparams.critic_hidden_sizes, layer_norm=hparams.critic_layer_norm)


def _q_heads(hparams: LearnerHParams) -> QHeadsFn:
    critic = _critic(hparams)

    def q_heads(params: Params, obs: jax.Array, action: jax.Array) -> Tuple[jax.Array]:
        return (critic.apply(params, obs, action),)

    return q_heads


def init(
    key: jax.Array, obs_dim: int, action_dim: int, hparams: LearnerHParams = LearnerHParams()
) -> LearnerState:
    """Initial DDPG learner state (actor, single critic, their targets and Adam states)."""
    hparams = normalize_hparams(hparams)
    return init_learner(key, obs_dim, action_dim, hparams, _critic(hparams))


def update(state: LearnerState, batch: Batch, key: jax.Array) -> Tuple[LearnerState, Metrics]:
    """One DDPG update (Algorithm 1 inner loop); `key` is unused (DDPG's update is deterministic)."""
    return actor_critic_update(
        state, batch, key, _q_heads(state.hparams), policy_noise=0.0, noise_clip=0.0, policy_delay=1
    )


def multi_update(
    state: LearnerState, batches: Batch, key: jax.Array
) -> Tuple[LearnerState, Metrics]:
    """M DDPG updates via lax.scan over batches [M, B, ...]; metrics stacked [M]."""
    return scan_updates(update, state, batches, key)
