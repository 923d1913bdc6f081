"""jit / vmap / scan behaviour of the learners: seeds, recompilation, key reuse.

Compiles are the cost on CPU, so a handful of jitted functions are built once per module and
shared between tests, and the networks have one hidden layer (compile time grows with depth;
depth itself is covered by test_learner_numpy_reference.py).
"""

from __future__ import annotations

import functools
from typing import Dict, List

import jax
import numpy as np
import pytest

from agents_test_utils import fast_jit
from quadnav_jax.agents import Batch, LearnerHParams, ddpg, policy_apply, td3

OBS_DIM, ACT_DIM, B, M, SEEDS = 7, 3, 32, 4, 3
HP = LearnerHParams(hidden_sizes=(16,), critic_hidden_sizes=(12,))
ALGS = pytest.mark.parametrize("alg", [ddpg, td3], ids=["ddpg", "td3"])

TRACES: Dict[str, List[int]] = {"ddpg": [], "td3": []}


def _counted_multi_update(alg, state, batches, key):
    TRACES[alg.__name__.rsplit(".", 1)[-1]].append(1)  # Python side effect: runs only while tracing
    return alg.multi_update(state, batches, key)


JIT_MULTI = {alg: fast_jit(functools.partial(_counted_multi_update, alg)) for alg in (ddpg, td3)}


def random_batches(seed: int, lead: tuple) -> Batch:
    """Host-side numpy data (eager jax.random calls would each compile a kernel)."""
    rng = np.random.default_rng(seed)
    return Batch(
        obs=rng.normal(size=lead + (B, OBS_DIM)).astype(np.float32),
        action=rng.uniform(-1, 1, lead + (B, ACT_DIM)).astype(np.float32),
        reward=rng.normal(size=lead + (B,)).astype(np.float32),
        next_obs=rng.normal(size=lead + (B, OBS_DIM)).astype(np.float32),
        terminal=(rng.uniform(size=lead + (B,)) < 0.2).astype(np.float32),
    )


@functools.lru_cache(maxsize=None)
def vmapped_run(alg):
    """init + multi_update vmapped over SEEDS seeds in one jit; returns (initial, trained, inputs)."""

    def init_and_train(init_key, batches, update_key):
        state = alg.init(init_key, OBS_DIM, ACT_DIM, HP)
        return state, alg.multi_update(state, batches, update_key)

    init_keys = jax.random.split(jax.random.key(0), SEEDS)
    update_keys = jax.random.split(jax.random.key(2), SEEDS)
    batches = random_batches(1, (SEEDS, M))
    initial, (trained, metrics) = fast_jit(jax.vmap(init_and_train))(init_keys, batches, update_keys)
    return initial, trained, metrics, batches, update_keys


def take(tree, i: int):
    return jax.tree.map(lambda x: x[i], tree)


@ALGS
def test_vmap_over_seeds_gives_distinct_learners(alg):
    initial, trained, metrics, batches, _ = vmapped_run(alg)
    assert metrics["critic_loss"].shape == (SEEDS, M)
    np.testing.assert_array_equal(trained.step, [M] * SEEDS)
    for tree in (initial.actor_params, trained.actor_params, trained.critic_params):
        for leaf in jax.tree.leaves(tree):
            if not np.any(leaf):  # initial hidden biases are zeros for every seed, by design
                continue
            for i in range(SEEDS):
                for j in range(i + 1, SEEDS):
                    assert not np.allclose(leaf[i], leaf[j])
    actions = jax.vmap(policy_apply)(trained.actor_params, batches.obs[:, 0])
    assert actions.shape == (SEEDS, B, ACT_DIM) and np.all(np.abs(actions) <= 1.0)


@ALGS
def test_seed_under_vmap_equals_single_run_and_no_retrace(alg):
    initial, trained, _, batches, update_keys = vmapped_run(alg)
    name = alg.__name__.rsplit(".", 1)[-1]
    single, _ = JIT_MULTI[alg](take(initial, 1), take(batches, 1), update_keys[1])
    # No cross-seed mixing: seed 1 of the vmapped run is the same learner run alone.
    jax.tree.map(lambda v, s: np.testing.assert_allclose(v[1], s, rtol=1e-5, atol=1e-6),
                 (trained.actor_params, trained.critic_params, trained.critic_target_params),
                 (single.actor_params, single.critic_params, single.critic_target_params))
    traces_before = len(TRACES[name])
    for seed in range(2):  # new data, same shapes: must reuse the compiled program
        single, _ = JIT_MULTI[alg](single, random_batches(10 + seed, (M,)), jax.random.key(seed))
    assert traces_before >= 1 and len(TRACES[name]) == traces_before
    assert int(single.step) == 3 * M


@ALGS
def test_multi_update_equals_sequential_updates(alg):
    initial, *_ = vmapped_run(alg)
    state = take(initial, 0)
    batches = random_batches(4, (M,))
    key = jax.random.key(5)
    scanned, metrics = JIT_MULTI[alg](state, batches, key)
    update = fast_jit(alg.update)
    for i, k in enumerate(jax.random.split(key, M)):
        state, m = update(state, take(batches, i), k)
        np.testing.assert_allclose(metrics["critic_loss"][i], m["critic_loss"], rtol=1e-5)
        np.testing.assert_allclose(metrics["actor_updated"][i], m["actor_updated"])
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6),
                 (scanned.actor_params, scanned.critic_target_params), (state.actor_params, state.critic_target_params))


@ALGS
def test_no_key_reuse_in_update(alg):
    initial, *_ = vmapped_run(alg)
    state = take(initial, 0)
    batches = random_batches(8, (M,))
    with jax.debug_key_reuse(True):
        # The checker runs on the traced program, so tracing suffices (no compile needed).
        jax.make_jaxpr(alg.update)(state, take(batches, 0), jax.random.key(9))
        jax.make_jaxpr(alg.multi_update)(state, batches, jax.random.key(9))

        def reuses_key(key):
            return jax.random.normal(key) + jax.random.normal(key)

        with pytest.raises(Exception, match="(?i)reuse"):  # the checker is live in this mode
            jax.make_jaxpr(reuses_key)(jax.random.key(0))
