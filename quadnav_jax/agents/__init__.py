"""Learners' pure-functional core: networks, exploration noise, the actor-critic learner (DDPG and
TD3 as settings of one update), HER (no env dependency)."""

from quadnav_jax.agents import actor_critic
from quadnav_jax.agents.actor_critic import (
    Batch,
    LearnerState,
    policy_apply,
    soft_update,
    td_target,
)
from quadnav_jax.agents.her import her_relabel_future, last_in_episode
from quadnav_jax.agents.hyperparams import Hyperparams, LearnerStructure
from quadnav_jax.agents.networks import Actor, Critic, actor_from_params
from quadnav_jax.agents.noise import (
    OU_DT,
    OU_MU,
    OU_SIGMA,
    OU_THETA,
    clipped_gaussian_noise,
    epsilon_ticks,
    gaussian_noise,
    linear_epsilon,
    ou_closed_form_moments,
    ou_init,
    ou_reset_where,
    ou_sequence,
    ou_step,
)

__all__ = [
    "OU_DT",
    "OU_MU",
    "OU_SIGMA",
    "OU_THETA",
    "Actor",
    "Batch",
    "Critic",
    "Hyperparams",
    "LearnerState",
    "LearnerStructure",
    "actor_critic",
    "actor_from_params",
    "clipped_gaussian_noise",
    "epsilon_ticks",
    "gaussian_noise",
    "her_relabel_future",
    "last_in_episode",
    "linear_epsilon",
    "ou_closed_form_moments",
    "ou_init",
    "ou_reset_where",
    "ou_sequence",
    "ou_step",
    "policy_apply",
    "soft_update",
    "td_target",
]
