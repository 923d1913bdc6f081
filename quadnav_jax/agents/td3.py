"""TD3 learner (Fujimoto et al. 2018): DDPG plus three fixes against Q overestimation.

  * clipped double Q: y = r + gamma (1 - terminal) min(Q1'(s', a'), Q2'(s', a')),
  * target policy smoothing: a' = clip(mu'(s') + clip(N(0, policy_noise^2), +-noise_clip), -1, 1),
  * delayed policy: actor and all targets move on every policy_delay-th critic update
    (the 2nd, 4th, ... for delay 2), selected branch-free so it vmaps over seeds.
The actor maximises Q1(s, mu(s)). `key` feeds the smoothing noise only.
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
from quadnav_jax.agents.networks import TwinCritic

__all__ = ["init", "update", "multi_update", "policy_apply"]


def _critic(hparams: LearnerHParams) -> TwinCritic:
    return TwinCritic(hidden_sizes=hparams.critic_hidden_sizes, layer_norm=hparams.critic_layer_norm)


def _q_heads(hparams: LearnerHParams) -> QHeadsFn:
    critic = _critic(hparams)

    def q_heads(params: Params, obs: jax.Array, action: jax.Array) -> Tuple[jax.Array, jax.Array]:
        return critic.apply(params, obs, action)

    return q_heads


def init(
    key: jax.Array, obs_dim: int, action_dim: int, hparams: LearnerHParams = LearnerHParams()
) -> LearnerState:
    """Initial TD3 learner state (actor, twin critic, their targets and Adam states)."""
    hparams = normalize_hparams(hparams)
    return init_learner(key, obs_dim, action_dim, hparams, _critic(hparams))


def update(state: LearnerState, batch: Batch, key: jax.Array) -> Tuple[LearnerState, Metrics]:
    """One TD3 update: twin-critic step always, actor and target step every policy_delay steps."""
    hp = state.hparams
    return actor_critic_update(
        state,
        batch,
        key,
        _q_heads(hp),
        policy_noise=hp.policy_noise,
        noise_clip=hp.noise_clip,
        policy_delay=hp.policy_delay,
    )


def multi_update(
    state: LearnerState, batches: Batch, key: jax.Array
) -> Tuple[LearnerState, Metrics]:
    """M TD3 updates via lax.scan over batches [M, B, ...]; metrics stacked [M]."""
    return scan_updates(update, state, batches, key)
