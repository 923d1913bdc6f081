"""HER's "future" window on a hand-filled replay buffer: which goals each stored step can draw.

Two envs write steps 0, 1, 2, ... into a flashbax buffer of 64 steps per env; a step's position
after it is (step, env, 1), so every achieved goal names the step that reached it. The goals a
step may be relabelled with are written out by hand below from the episode ends: the steps from
it to its episode's end, or to the newest stored step while its episode still runs. Episodes of
50 and 34 steps are longer than a 32-step cap on the window.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from quadnav_jax.training.replay import (
    StoredTransition,
    her_minibatch,
    make_replay_buffer,
    sample_her_window,
)

STEPS_PER_ENV = 64
WINDOW = 150  # the longest episode of the default env, longer than the whole buffer here
EPISODE_ENDS = {0: (20, 70), 1: (45,)}  # steps whose transition ended an episode, per env

# (steps added, {env: [(first stored step, last step, goals of each step in the range)]}):
# a step s of a range may draw the goals of steps s .. last.
CASES = {
    # Not yet full: steps 0-39 stored; env 0's second episode (from 21) and env 1's first are
    # still running at step 39.
    "filling": (
        40,
        {
            0: [(0, 20), (21, 39)],
            1: [(0, 39)],
        },
    ),
    # Full and wrapped: steps 16-79 stored (80 added to 64 places, steps 0-15 overwritten).
    # Env 0: the end of an episode that began before step 16 (16-20), a 50-step episode
    # (21-70), a running one (71-79). Env 1: 16-45, then a 34-step episode still running.
    "wrapped": (
        80,
        {
            0: [(16, 20), (21, 70), (71, 79)],
            1: [(16, 45), (46, 79)],
        },
    ),
}


def filled_buffer(steps: int):
    """The buffer state after `steps` steps of both envs, added 4 at a time as training does."""
    buffer = make_replay_buffer(2, 2 * STEPS_PER_ENV, 8, 8)
    dummy = StoredTransition(
        obs=jnp.zeros(7),
        action=jnp.zeros(3),
        reward=jnp.zeros(()),
        next_obs=jnp.zeros(7),
        terminal=jnp.zeros(()),
        episode_end=jnp.zeros(()),
        termination=jnp.zeros((), jnp.int32),
    )
    state = buffer.init(dummy)
    for first in range(0, steps, 4):
        step = np.arange(first, first + 4, dtype=np.float32)
        ended = np.stack([np.isin(step, EPISODE_ENDS[env]) for env in (0, 1)]).astype(np.float32)
        next_obs = np.zeros((2, 4, 7), np.float32)
        next_obs[..., 0] = step
        next_obs[..., 1] = np.arange(2)[:, None]
        next_obs[..., 2] = 1.0
        obs = np.zeros((2, 4, 7), np.float32)
        obs[..., 0] = step - 1.0
        obs[..., 3:6] = 100.0  # the stored goal, never reached
        batch = StoredTransition(
            obs=obs,
            action=np.zeros((2, 4, 3), np.float32),
            reward=np.zeros((2, 4), np.float32),
            next_obs=next_obs,
            terminal=ended,
            episode_end=ended,
            termination=np.zeros((2, 4), np.int32),
        )
        state = buffer.add(state, batch)
    return state


def hand_goals(case: str) -> dict[tuple[int, int], set[int]]:
    """{(env, step): the steps whose positions that step may draw as its goal}, from CASES."""
    _, ranges = CASES[case]
    return {
        (env, s): set(range(s, last + 1))
        for env, spans in ranges.items()
        for first, last in spans
        for s in range(first, last + 1)
    }


@pytest.mark.parametrize("case", sorted(CASES))
def test_every_window_runs_to_its_episode_end_or_the_newest_step(case):
    """Each drawn step's window, up to its first end flag, is exactly the hand-written set; every
    stored step of both envs is drawn, no overwritten one."""
    state = filled_buffer(CASES[case][0])
    rows, achieved, window_end = jax.device_get(
        jax.jit(sample_her_window, static_argnums=(2, 3))(
            state, jax.random.PRNGKey(0), 4096, WINDOW
        )
    )
    want = hand_goals(case)
    drawn = set()
    for b in range(rows.reward.shape[0]):
        env, step = int(rows.next_obs[b, 1]), int(rows.next_obs[b, 0])
        drawn.add((env, step))
        last = int(np.argmax(window_end[b] > 0))
        assert window_end[b].any(), "every window ends"
        assert np.all(achieved[b, : last + 1, 1] == env)
        assert set(achieved[b, : last + 1, 0].astype(int).tolist()) == want[(env, step)]
        assert achieved[b, 0, 0] == step, "the row's own step comes first"
    assert drawn == set(want)


def first_position_goal(obs, goal):
    """The goal writer of a layout with the goal at entries 3-5 (eq. 1's)."""
    return obs.at[:, 3:6].set(goal)


def reached_reward(obs, action, next_obs, goal, ending):
    """Stand-in for eq. 4: 1 and terminal when the step ends at the goal."""
    at_goal = jnp.linalg.norm(next_obs[0:3] - goal) < 0.5
    return at_goal.astype(jnp.float32), at_goal.astype(jnp.float32)


def test_relabelled_goals_cover_exactly_the_rest_of_the_episode():
    """With relabel_prob 1, the goals drawn for a step over many minibatches are all the positions
    of the rest of its episode (the 50-step episode's last step included) and nothing else."""
    state = filled_buffer(CASES["wrapped"][0])
    want = hand_goals("wrapped")

    @jax.jit
    def minibatch(key):
        sample_key, her_key = jax.random.split(key)
        rows, achieved, window_end = sample_her_window(state, sample_key, 16384, WINDOW)
        batch = her_minibatch(
            rows, achieved, window_end, her_key, 1.0, reached_reward, first_position_goal
        )
        return rows.next_obs, batch

    drawn: dict[tuple[int, int], set[int]] = {}
    for seed in range(8):
        next_obs, batch = jax.device_get(minibatch(jax.random.PRNGKey(seed)))
        for b in range(next_obs.shape[0]):
            env, step = int(next_obs[b, 1]), int(next_obs[b, 0])
            goal = batch.obs[b, 3:6]
            assert goal[1] == env and goal[2] == 1.0
            np.testing.assert_array_equal(batch.next_obs[b, 3:6], goal)
            drawn.setdefault((env, step), set()).add(int(goal[0]))
            assert batch.terminal[b] == float(goal[0] == step)  # only its own end is reached
    for key, goals in drawn.items():
        assert goals <= want[key], key
    # The start of the 50-step episode drew goals from all of it, its end 49 steps ahead included.
    assert drawn[(0, 21)] == want[(0, 21)] == set(range(21, 71))
    assert drawn[(1, 46)] == set(range(46, 80))
