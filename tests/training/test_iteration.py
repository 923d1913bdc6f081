"""The jitted training iteration: no retrace, no key reuse, replay tuples, vmapped seeds."""

import jax
import numpy as np
import pytest

from quadnav_jax.cli import compose_run_config
from quadnav_jax.training.loop import HER_SEGMENT_LENGTH, make_train, make_train_fns, split_seed_key

SMALL = ["env.physics=rigid", "num_envs=4", "env_steps_per_iteration=3", "updates_per_iteration=2",
         "batch_size=8", "buffer_size=256", "learning_starts=8", "env.max_episode_steps=6",
         "eval_episodes=2", "eval_every_episodes=2", "total_env_steps=48"]


@pytest.fixture(scope="module")
def config():
    return compose_run_config(SMALL)


def test_no_retrace_and_no_key_reuse(config):
    fns = make_train_fns(config)
    traces = []

    def counted(carry):
        traces.append(1)
        return fns.iteration(carry)

    with jax.debug_key_reuse(True):
        carry = jax.jit(fns.init)(jax.random.PRNGKey(0))
        step = jax.jit(counted, donate_argnums=0)
        for _ in range(4):
            carry, metrics = step(carry)
    assert len(traces) == 1
    assert float(metrics["updating"]) == 1.0  # learning started once enough transitions came in
    assert int(carry.vector_steps) == 12


def test_replay_holds_true_final_observation(config):
    """Episodes end every 6 steps (time limit): the stored next_obs of a truncated step is the
    pre-reset observation, and the truncation is not a terminal."""
    fns = make_train_fns(config)
    carry = jax.jit(fns.init)(jax.random.PRNGKey(1))
    step = jax.jit(fns.iteration)
    for _ in range(3):
        carry, _ = step(carry)
    experience = jax.device_get(carry.buffer.experience)
    filled = int(carry.buffer.current_index)
    ends = experience.episode_end[:, :filled] > 0
    assert ends.any()
    np.testing.assert_array_equal(experience.terminal[:, :filled][ends], 0.0)  # time limits only
    nxt = experience.next_obs[:, :filled]
    obs = experience.obs[:, :filled]
    # Within an episode next_obs[t] == obs[t+1]; at an episode end obs[t+1] is the new start.
    for env in range(nxt.shape[0]):
        for t in range(filled - 1):
            if ends[env, t]:
                assert np.linalg.norm(obs[env, t + 1, :3] - nxt[env, t, :3]) > 1e-3
                assert obs[env, t + 1, 6] == config.env.battery_capacity
            else:
                np.testing.assert_allclose(obs[env, t + 1], nxt[env, t], rtol=1e-6)


def test_vmapped_seeds_train_independently(config):
    train = jax.jit(jax.vmap(make_train(config)))
    out = train(jax.random.split(jax.random.PRNGKey(0), 2))
    leaf = jax.tree_util.tree_leaves(out["final_actor_params"])[0]
    assert leaf.shape[0] == 2
    assert not np.allclose(leaf[0], leaf[1])
    assert out["curve"]["eval_return"].shape[0] == 2


def test_python_loop_and_in_graph_train_are_the_same_learner(config):
    """`train seed=s` (jitted iteration called from Python, donated) and `make_train`'s in-graph
    loop (lax.fori_loop) start from one key derivation and run the same iteration: bitwise equal."""
    fns = make_train_fns(config)
    init_key, _ = split_seed_key(jax.random.PRNGKey(5))
    carry = jax.jit(fns.init)(init_key)
    step = jax.jit(fns.iteration, donate_argnums=0)
    for _ in range(4):
        carry, _ = step(carry)
    in_graph = jax.jit(lambda key: jax.lax.fori_loop(
        0, 4, lambda _, c: fns.iteration(c)[0], fns.init(key)))(init_key)
    assert int(carry.learner.step) > 0  # updates ran
    for a, b in zip(jax.tree_util.tree_leaves(carry.learner), jax.tree_util.tree_leaves(in_graph.learner)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_her_minibatch_rows_are_relabelled_with_their_own_future():
    """With her_relabel_prob=1 every minibatch row's goal is a position its own env reached at or
    after that step, in the same episode, and its reward is eq. 4 recomputed for that goal."""
    config = compose_run_config(SMALL + ["her_relabel_prob=1.0", "env.max_episode_steps=20"])
    fns = make_train_fns(config)
    carry = jax.jit(fns.init)(jax.random.PRNGKey(2))
    step = jax.jit(fns.iteration)
    for _ in range(HER_SEGMENT_LENGTH // 3 + 2):
        carry, _ = step(carry)
    batch = jax.device_get(jax.jit(fns.sample_batch)(carry.buffer, jax.random.PRNGKey(3)))
    stored = jax.device_get(carry.buffer.experience)
    filled = int(carry.buffer.current_index)
    scale = np.asarray(fns.env.observation_scale())
    obs, next_obs = batch.obs * scale, batch.next_obs * scale  # the buffer holds unscaled eq. 1
    assert obs.shape[0] == config.batch_size
    for row in range(config.batch_size):
        matches = np.argwhere(np.all(np.isclose(stored.obs[:, :filled, :3], obs[row, :3], atol=1e-5), axis=-1)
                              & np.all(np.isclose(stored.action[:, :filled], batch.action[row], atol=1e-6), axis=-1))
        assert len(matches) == 1, "each minibatch row is one stored transition"
        env_index, t = matches[0]
        goal = obs[row, 3:6]
        np.testing.assert_allclose(next_obs[row, 3:6], goal, rtol=1e-5)
        future = []
        for t_future in range(t, filled):
            future.append(stored.next_obs[env_index, t_future, :3])
            if stored.episode_end[env_index, t_future]:
                break
        assert np.min(np.linalg.norm(np.asarray(future) - goal, axis=1)) < 1e-4
        reward, terminal = fns.env.goal_conditioned_reward(
            stored.obs[env_index, t], stored.action[env_index, t], stored.next_obs[env_index, t], goal)
        penalty = stored.failure_penalty[env_index, t]
        np.testing.assert_allclose(batch.reward[row], float(reward) - penalty, rtol=1e-5, atol=1e-5)
        assert batch.terminal[row] == max(float(terminal), float(stored.failure[env_index, t]))
