"""Learners' pure-functional core: networks, exploration noise, DDPG, TD3, HER (no env dependency)."""

from quadnav_jax.agents import ddpg, td3
from quadnav_jax.agents.common import (
    Batch,
    LearnerHParams,
    LearnerState,
    masked_mean,
    policy_apply,
    soft_update,
    td_target,
)
from quadnav_jax.agents.her import GOAL_SLICE, POSITION_SLICE, her_relabel_future, same_episode_mask
from quadnav_jax.agents.networks import Actor, Critic, TwinCritic, actor_from_params
from quadnav_jax.agents.noise import (
    OU_DT,
    OU_MU,
    OU_SIGMA,
    OU_THETA,
    clipped_gaussian_noise,
    gaussian_noise,
    linear_epsilon,
    ou_closed_form_moments,
    ou_init,
    ou_reset_where,
    ou_sequence,
    ou_step,
)

__all__ = [
    "Actor",
    "Batch",
    "Critic",
    "GOAL_SLICE",
    "LearnerHParams",
    "LearnerState",
    "OU_DT",
    "OU_MU",
    "OU_SIGMA",
    "OU_THETA",
    "POSITION_SLICE",
    "TwinCritic",
    "actor_from_params",
    "clipped_gaussian_noise",
    "ddpg",
    "gaussian_noise",
    "her_relabel_future",
    "linear_epsilon",
    "masked_mean",
    "ou_closed_form_moments",
    "ou_init",
    "ou_reset_where",
    "ou_sequence",
    "ou_step",
    "policy_apply",
    "same_episode_mask",
    "soft_update",
    "td3",
    "td_target",
]
