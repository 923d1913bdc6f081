"""The on-device replay buffer (flashbax) and the transitions it holds.

flashbax's trajectory buffer keeps one time axis per env, so the same buffer serves plain
transition sampling (sequence length 1) and HER, which needs segments of consecutive steps of
one env to find future achieved goals. brax's replay buffers were the alternative; flashbax is
maintained on its own, is pure-functional and donatable, and samples sequences.
"""

from __future__ import annotations

import flashbax as fbx
import jax
import jax.numpy as jnp
from flax import struct

from quadnav_jax.agents import Batch, her_relabel_future
from quadnav_jax.agents.her import GoalWriter, RewardFn
from quadnav_jax.config import OBS_POSITION


@struct.dataclass
class StoredTransition:
    """One env step as stored: what the learner needs, plus what HER needs to relabel it."""

    obs: jnp.ndarray  # [obs_dim]
    action: jnp.ndarray  # [3] normalised
    reward: jnp.ndarray  # eq. 4 reward as received
    next_obs: jnp.ndarray  # the true final observation at an episode end (not the reset one)
    terminal: jnp.ndarray  # 1 for crash / unstable / battery empty / out of bounds / goal
    episode_end: jnp.ndarray  # terminal or time-limit truncation: where an episode stops
    termination: jnp.ndarray  # the env's reason code (RUNNING while the episode goes on): HER
    # recomputes eq. 4 and the ending for a new goal from it


def make_replay_buffer(
    num_envs: int, buffer_size: int, num_segments: int, segment_length: int, min_transitions: int
):
    """A flashbax trajectory buffer of `buffer_size` transitions spread over `num_envs` rows, that
    samples `num_segments` runs of `segment_length` consecutive steps (1: plain transitions)."""
    time_axis = max(buffer_size // num_envs, segment_length + 1)
    return fbx.make_trajectory_buffer(
        add_batch_size=num_envs,
        sample_batch_size=num_segments,
        sample_sequence_length=segment_length,
        period=1,
        min_length_time_axis=max(min_transitions // num_envs, segment_length),
        max_length_time_axis=time_axis,
    )


def as_batch(transitions: StoredTransition) -> Batch:
    """Flatten sampled [B, T, ...] transitions into the learners' Batch [B*T, ...]."""
    flat = jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:]), transitions)
    return Batch(
        obs=flat.obs,
        action=flat.action,
        reward=flat.reward,
        next_obs=flat.next_obs,
        terminal=flat.terminal,
    )


def her_minibatch(
    segments: StoredTransition,
    key: jax.Array,
    relabel_prob: float,
    reward_fn: RewardFn,
    with_goal: GoalWriter,
) -> Batch:
    """The learners' Batch [B] from sampled segments [B, T]: each segment's step 0, HER-relabelled
    with goals its own env reached later in the same episode (agents/her.py); `with_goal` writes
    a goal into observations (`QuadNavEnv.with_goal`)."""
    first = jax.tree_util.tree_map(lambda x: x[:, :1], segments)  # the rows learned from, [B, 1]
    return her_relabel_future(
        as_batch(first),
        first.termination[:, 0],
        segments.next_obs[..., OBS_POSITION],
        segments.episode_end,
        key,
        relabel_prob,
        reward_fn,
        with_goal,
    )
