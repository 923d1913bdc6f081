"""The jitted training iteration: no retrace, no key reuse, replay tuples, vmapped seeds."""

import jax
import numpy as np
import pytest

from quadnav_jax.cli import compose_run_config
from quadnav_jax.training.loop import make_train, make_train_fns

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
