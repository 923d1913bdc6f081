"""Hindsight Experience Replay, "future" strategy (Andrychowicz et al. 2017; paper section 4.4).

Input: for each minibatch row, the transition learned from (step 0 of a sampled segment of one
env's consecutive steps, flashbax trajectory-buffer style) and the segment's positions reached
after each step, `achieved[b, t]` = next_obs[b, t, 0:3], with its episode-end flags.

Window. The "future" of row b is the part of its segment in the same episode as step 0: steps
0 .. last[b], where last[b] is the first step whose episode ended (terminal or truncated), or the
segment's last step if none did (`last_in_episode`). A goal never leaks across episodes.

Relabelling. With probability relabel_prob, draw t' uniformly from [0, last[b]] and take the
achieved goal achieved[b, t'] (the baselines "future" convention, so t' = 0, "the goal I just
reached", is allowed). The goal of obs and next_obs is rewritten by `with_goal` (the env's: its
goal entries, and goal - position under observation=relative), and reward and terminal are
recomputed by `reward_fn` for the new goal from the stored step and how it ended (`ending`, the
env's termination code: a crash stays a crash under any goal, since in the env it outranks
reaching the goal); a row not relabelled keeps its stored reward and terminal exactly, so
relabel_prob = 0 is the identity. Only the rows learned from are relabelled: B reward
evaluations per minibatch, not B x segment length.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from quadnav_jax.agents.actor_critic import Batch
from quadnav_jax.config import OBS_GOAL

# reward_fn(obs, action, next_obs, goal, ending) -> (reward, terminal) for ONE transition
# (obs [obs_dim], action [act_dim], next_obs [obs_dim], goal [3], ending []: how the stored step
# ended under its own goal); vmapped over the rows here.
RewardFn = Callable[
    [jax.Array, jax.Array, jax.Array, jax.Array, jax.Array], tuple[jax.Array, jax.Array]
]
# with_goal(obs [B, obs_dim], goal [B, 3]) -> obs for that goal: the goal entries and whatever the
# observation derives from them (the goal-relative vector of observation=relative).
GoalWriter = Callable[[jax.Array, jax.Array], jax.Array]


def last_in_episode(episode_end: jax.Array) -> jax.Array:
    """[B] index of the first step of each segment [B, T] whose episode ended (T - 1 if none)."""
    ended = episode_end > 0
    return jnp.where(jnp.any(ended, axis=1), jnp.argmax(ended, axis=1), episode_end.shape[1] - 1)


def her_relabel_future(
    transition: Batch,
    ending: jax.Array,
    achieved: jax.Array,
    episode_end: jax.Array,
    key: jax.Array,
    relabel_prob: float,
    reward_fn: RewardFn,
    with_goal: GoalWriter,
) -> Batch:
    """HER "future" relabelling of the rows `transition` [B] (which ended as `ending` [B]) with
    goals from their segments' `achieved` positions [B, T, 3] inside the episode window given by
    `episode_end` [B, T]; `with_goal` writes a goal into observations (`QuadNavEnv.with_goal`)."""
    batch_size = transition.reward.shape[0]
    relabel_key, future_key = jax.random.split(key)
    relabel = jax.random.uniform(relabel_key, (batch_size,)) < relabel_prob
    future = jax.random.randint(future_key, (batch_size,), 0, last_in_episode(episode_end) + 1)
    future_goal = jnp.take_along_axis(achieved, future[:, None, None], axis=1)[:, 0]
    goal = jnp.where(relabel[:, None], future_goal, transition.obs[:, OBS_GOAL])
    obs = with_goal(transition.obs, goal)
    next_obs = with_goal(transition.next_obs, goal)
    new_reward, new_terminal = jax.vmap(reward_fn)(obs, transition.action, next_obs, goal, ending)
    return Batch(
        obs=obs,
        action=transition.action,
        reward=jnp.where(relabel, new_reward.astype(transition.reward.dtype), transition.reward),
        next_obs=next_obs,
        terminal=jnp.where(
            relabel, new_terminal.astype(transition.terminal.dtype), transition.terminal
        ),
    )
