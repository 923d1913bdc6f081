"""HER on real replay: eq. 4 and the episode's end recomputed for a relabelled goal, against numpy.

A run is stepped with random exploration towards a goal 1 m above the start, so that its buffer
holds successes, time limits and failures (leaving the arena, an empty battery); the
minibatches are then checked row by row against a numpy transcription of eq. 4 and of the env's
ending priority (docs/task.md, "Reward (eq. 4)" and "Episode endings").
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import OBS_GOAL
from quadnav_jax.training.loop import HER_SEGMENT_LENGTH, make_train_fns

# The env's ending codes, written out (quadnav_jax/envs/terminations.py is what is tested).
RUNNING, SUCCESS, CRASH, UNSTABLE, BATTERY_EMPTY, OUT_OF_BOUNDS, TIME_LIMIT, INVALID = range(8)
CRASH_LIKE = (CRASH, UNSTABLE, BATTERY_EMPTY, INVALID)

NEAR_GOAL_RUN = [
    "env.physics=rigid",
    "env.goals=[[0.0,0.0,1.0]]",
    "env.max_episode_steps=14",
    "env.arena_z_max=2.0",  # random climbs leave the arena: failures in the buffer
    "env.battery_capacity=30.0",  # empty within 14 steps unless hovering: crash-like endings
    "num_envs=16",
    "env_steps_per_iteration=8",
    "updates_per_iteration=0",  # the policy stays the random initial one: exploration only
    "batch_size=512",
    "buffer_size=4096",
    "learning_starts=8",
    "eval_episodes=2",
    "eval_every_episodes=2",
    "total_env_steps=4096",
    "agent.epsilon_start=1.0",
    "agent.epsilon_min=1.0",
]


@pytest.fixture(scope="module", params=["shaped", "sparse"])
def filled(request):
    """(config, train fns, buffer state) after 64 steps of 16 envs under env.reward=<param>."""
    config = compose_run_config(
        NEAR_GOAL_RUN + [f"env.reward={request.param}", "her_relabel_prob=0.5"]
    )
    fns = make_train_fns(config)
    carry = jax.jit(fns.init)(jax.random.PRNGKey(4))
    block = jax.jit(fns.run_iterations)
    carry, _ = block(carry, 8)
    return config, fns, carry.buffer


def numpy_relabelled(env, obs, next_obs, goal, termination):
    """(reward, terminal) of a stored step that ended as `termination` under its own goal, for
    another `goal`: the ending by the env's priority (crash-like endings outrank success, success
    outranks leaving the arena and the time limit), then eq. 4 in the env.reward variant."""
    goal = np.asarray(goal, np.float64)
    before = np.linalg.norm(goal - obs[0:3])
    after = np.linalg.norm(goal - next_obs[0:3])
    x, y, z = next_obs[0:3]
    w = env.arena_half_width
    outside = abs(x) > w or abs(y) > w or z > env.arena_z_max or z < env.arena_z_min
    if termination in CRASH_LIKE:
        ending = termination
    elif after < env.goal_radius:
        ending = SUCCESS
    elif termination == SUCCESS:  # the old goal's success hid leaving the arena / the time limit
        ending = OUT_OF_BOUNDS if outside else RUNNING
    else:
        ending = termination
    reward = 50.0 * (ending == SUCCESS) - 5.0 * (ending in CRASH_LIKE or ending == OUT_OF_BOUNDS)
    if ending == INVALID:
        reward = -5.0
    elif env.reward == "shaped":
        reward += (before - after) - (obs[6] - next_obs[6]) / 100.0
    return reward, float(ending not in (RUNNING, TIME_LIMIT))


def stored_row(stored, filled_steps, obs_row, action_row):
    """(env, t) of the one stored transition with this position and action."""
    matches = np.argwhere(
        np.all(np.isclose(stored.obs[:, :filled_steps, :3], obs_row[:3], atol=1e-5), axis=-1)
        & np.all(np.isclose(stored.action[:, :filled_steps], action_row, atol=1e-6), axis=-1)
    )
    assert len(matches) == 1, "each minibatch row is one stored transition"
    return tuple(matches[0])


def test_the_buffer_holds_every_kind_of_ending(filled):
    _, _, buffer = filled
    stored = jax.device_get(buffer.experience)
    endings = set(np.unique(stored.termination[:, : int(buffer.current_index)]).tolist())
    assert {RUNNING, SUCCESS, OUT_OF_BOUNDS, TIME_LIMIT} <= endings
    assert endings & set(CRASH_LIKE)


def test_own_goal_gives_back_the_env_reward_and_terminal(filled):
    """The relabelling reward with a step's own goal is what the env's step gave: one reward."""
    config, fns, buffer = filled
    stored = jax.device_get(buffer.experience)
    steps = int(buffer.current_index)
    flat = jax.tree_util.tree_map(lambda x: x[:, :steps].reshape((-1,) + x.shape[2:]), stored)
    reward, terminal = jax.jit(jax.vmap(fns.env.goal_conditioned_reward))(
        flat.obs, flat.action, flat.next_obs, flat.obs[:, OBS_GOAL], flat.termination
    )
    np.testing.assert_allclose(reward, flat.reward, atol=2e-5)
    np.testing.assert_array_equal(terminal, flat.terminal)


def test_relabelled_rows_match_numpy_eq4_inside_their_episode(filled):
    """Every minibatch row: its goal is in the observation's goal slice (obs and next_obs alike),
    either the stored goal with the stored reward and terminal, or a position its own env reached
    at or after that step and before its episode ended, with reward and terminal recomputed."""
    config, fns, buffer = filled
    stored = jax.device_get(buffer.experience)
    steps = int(buffer.current_index)
    batch = jax.device_get(jax.jit(fns.sample_batch)(buffer, jax.random.PRNGKey(3)))
    scale = np.asarray(fns.env.observation_scale())
    obs, next_obs = batch.obs * scale, batch.next_obs * scale  # the buffer holds unscaled eq. 1
    relabelled = 0
    kinds = set()
    for row in range(config.batch_size):
        env_index, t = stored_row(stored, steps, obs[row], batch.action[row])
        # The learner's row comes from a full segment: its window never runs past the buffer.
        assert t + HER_SEGMENT_LENGTH <= steps
        np.testing.assert_allclose(obs[row, 6], stored.obs[env_index, t, 6], rtol=1e-6)
        np.testing.assert_allclose(next_obs[row, 0:3], stored.next_obs[env_index, t, 0:3], 1e-5)
        goal = obs[row, 3:6]
        np.testing.assert_allclose(next_obs[row, 3:6], goal, rtol=1e-6)
        if np.allclose(goal, stored.obs[env_index, t, 3:6], atol=1e-5):
            assert batch.reward[row] == stored.reward[env_index, t]
            assert batch.terminal[row] == stored.terminal[env_index, t]
            continue
        relabelled += 1
        window = []
        for t_future in range(t, t + HER_SEGMENT_LENGTH):
            window.append(stored.next_obs[env_index, t_future, :3])
            if stored.episode_end[env_index, t_future]:
                break
        assert np.min(np.linalg.norm(np.asarray(window) - goal, axis=1)) < 1e-4
        termination = int(stored.termination[env_index, t])
        kinds.add(termination)
        reward, terminal = numpy_relabelled(
            config.env,
            stored.obs[env_index, t].astype(np.float64),
            stored.next_obs[env_index, t].astype(np.float64),
            goal,
            termination,
        )
        np.testing.assert_allclose(batch.reward[row], reward, atol=1e-4)
        assert batch.terminal[row] == terminal
    # The relabel ratio, measured: binomial around her_relabel_prob, 5 standard errors (a row whose
    # drawn goal equals its own goal counts as kept; with a goal 1 m up that is never exact).
    p, n = config.her_relabel_prob, config.batch_size
    assert abs(relabelled / n - p) < 5 * np.sqrt(p * (1 - p) / n)
    assert kinds & (set(CRASH_LIKE) | {OUT_OF_BOUNDS}), "failures were relabelled and checked"


def test_a_crash_stays_a_crash_under_the_goal_it_crashed_at(filled):
    """A crash-like step relabelled with its own end position (t' = 0 is in every window) gets the
    crash penalty and no goal bonus, as the env would give it: the crash outranks the success."""
    config, fns, buffer = filled
    stored = jax.device_get(buffer.experience)
    steps = int(buffer.current_index)
    crashed = np.isin(stored.termination[:, :steps], CRASH_LIKE)
    env_index, t = np.argwhere(crashed)[0]
    reward, terminal = jax.jit(fns.env.goal_conditioned_reward)(
        stored.obs[env_index, t],
        stored.action[env_index, t],
        stored.next_obs[env_index, t],
        stored.next_obs[env_index, t, 0:3],
        stored.termination[env_index, t],
    )
    want, _ = numpy_relabelled(
        config.env,
        stored.obs[env_index, t].astype(np.float64),
        stored.next_obs[env_index, t].astype(np.float64),
        stored.next_obs[env_index, t, 0:3],
        int(stored.termination[env_index, t]),
    )
    assert float(terminal) == 1.0 and float(reward) < 0
    np.testing.assert_allclose(reward, want, atol=1e-4)
