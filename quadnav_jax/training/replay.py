"""The on-device replay buffer (flashbax) and the transitions it holds.

flashbax's trajectory buffer keeps one time axis per env: plain sampling draws single stored
steps from it (sequence length 1), and HER reads each drawn step's own future along that axis
(`sample_her_window`). brax's replay buffers were the alternative; flashbax is maintained on its
own, is pure-functional and donatable, and samples sequences.
"""

from __future__ import annotations

import flashbax as fbx
import jax
import jax.numpy as jnp
from flax import struct

from quadnav_jax.agents import Batch, her_relabel_future
from quadnav_jax.agents.her import GoalWriter, RewardFn
from quadnav_jax.config import OBS_POSITION, REPLAY_MIN_STEPS_PER_ENV, EnvConfig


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


def make_replay_buffer(num_envs: int, buffer_size: int, num_transitions: int, min_transitions: int):
    """A flashbax trajectory buffer of `buffer_size` transitions spread over `num_envs` rows that
    samples `num_transitions` single steps, once it holds `min_transitions`."""
    return fbx.make_trajectory_buffer(
        add_batch_size=num_envs,
        sample_batch_size=num_transitions,
        sample_sequence_length=1,
        period=1,
        min_length_time_axis=max(min_transitions // num_envs, 1),
        max_length_time_axis=max(buffer_size // num_envs, REPLAY_MIN_STEPS_PER_ENV),
    )


def transition_batch(transitions: StoredTransition) -> Batch:
    """The learners' Batch of stored transitions [N, ...]."""
    return Batch(
        obs=transitions.obs,
        action=transitions.action,
        reward=transitions.reward,
        next_obs=transitions.next_obs,
        terminal=transitions.terminal,
    )


def as_batch(transitions: StoredTransition) -> Batch:
    """Flatten sampled [B, T, ...] transitions into the learners' Batch [B*T, ...]."""
    return transition_batch(
        jax.tree_util.tree_map(lambda x: x.reshape((-1,) + x.shape[2:]), transitions)
    )


def her_window_steps(env: EnvConfig) -> int:
    """Steps of HER's "future" window: the longest episode, so that every window reaches the end
    of its episode (a 32-step window, 8 s, never drew goal A's 14.5 m for a start: BENCHMARKS.md)."""
    return env.max_episode_steps


def sample_her_window(
    buffer_state, key: jax.Array, num_rows: int, window: int
) -> tuple[StoredTransition, jax.Array, jax.Array]:
    """(rows [B], achieved [B, W, 3], window_end [B, W]) for HER from a trajectory buffer: `num_rows`
    stored steps drawn uniformly (env and time, as plain sampling draws them), the positions
    reached after each of the `window` steps that follow each one in its env's row (the row's
    own step first), and where those steps stop: an episode end, or the newest stored step (a
    running episode's future is not written yet). With `window` = the longest episode, every
    window reaches its episode's end: "future" goals from the whole rest of the episode."""
    experience = buffer_state.experience
    num_envs, time_axis = experience.reward.shape
    stored = jnp.where(buffer_state.is_full, time_axis, buffer_state.current_index)
    oldest = jnp.where(buffer_state.is_full, buffer_state.current_index, 0)  # flashbax's head
    env_key, time_key = jax.random.split(key)
    env = jax.random.randint(env_key, (num_rows,), 0, num_envs)
    start = jax.random.randint(time_key, (num_rows,), 0, stored)  # oldest stored step = 0
    ahead = start[:, None] + jnp.arange(window)  # in storage order: never wraps onto old data
    index = (oldest + jnp.minimum(ahead, stored - 1)) % time_axis  # [B, W] places on the axis
    rows = jax.tree_util.tree_map(lambda x: x[env, index[:, 0]], experience)
    # Only the positions and the end flags of the window are gathered, not whole transitions.
    position = jnp.arange(OBS_POSITION.start, OBS_POSITION.stop)
    achieved = experience.next_obs[env[:, None, None], index[:, :, None], position]
    window_end = (experience.episode_end[env[:, None], index] > 0) | (ahead >= stored - 1)
    return rows, achieved, window_end.astype(experience.episode_end.dtype)


def her_minibatch(
    rows: StoredTransition,
    achieved: jax.Array,
    window_end: jax.Array,
    key: jax.Array,
    relabel_prob: float,
    reward_fn: RewardFn,
    with_goal: GoalWriter,
) -> Batch:
    """The learners' Batch [B] from `sample_her_window`'s rows [B], HER-relabelled with goals
    their own env reached later in the same episode (agents/her.py); `with_goal` writes a goal
    into observations (`QuadNavEnv.with_goal`)."""
    return her_relabel_future(
        transition_batch(rows),
        rows.termination,
        achieved,
        window_end,
        key,
        relabel_prob,
        reward_fn,
        with_goal,
    )
