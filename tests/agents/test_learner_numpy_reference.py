"""DDPG / TD3 updates checked against float64 numpy re-computations of Algorithm 1 and TD3."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents_test_utils import actor_np, critic_np, fast_jit, randomize_like
from quadnav_jax.agents import Batch, LearnerHParams, ddpg, td3

# Same sizes as test_learner_transforms.py so jax's jit cache shares the compiled updates.
OBS_DIM, ACT_DIM, B = 7, 3, 32
HP = LearnerHParams(hidden_sizes=(16, 16), critic_hidden_sizes=(16, 12))
RTOL, ATOL = 2e-5, 2e-5  # float32 forward passes vs float64 reference

ddpg_update = fast_jit(ddpg.update)
td3_update = fast_jit(td3.update)


def fixed_batch(seed: int = 0, mask: np.ndarray | None = None) -> Batch:
    rng = np.random.default_rng(seed)
    return Batch(
        obs=rng.uniform(-2, 2, (B, OBS_DIM)).astype(np.float32),
        action=rng.uniform(-1, 1, (B, ACT_DIM)).astype(np.float32),
        reward=rng.normal(0, 1, B).astype(np.float32),
        next_obs=rng.uniform(-2, 2, (B, OBS_DIM)).astype(np.float32),
        terminal=(rng.uniform(size=B) < 0.3).astype(np.float32),
        mask=mask,
    )


def randomized_state(alg, seed: int = 1, hparams: LearnerHParams = HP):
    """A fresh learner state whose online and target nets hold different, O(1) random weights.

    At init the targets equal the online nets and the small final layers make Q ~ 0, so a swapped
    network or a missing term would go unnoticed; random O(1) weights make every term visible.
    The structure comes from eval_shape (no init compile); a fresh Adam state and step are zeros.
    """
    shapes = jax.eval_shape(functools.partial(alg.init, obs_dim=OBS_DIM, action_dim=ACT_DIM, hparams=hparams),
                            jax.random.key(0))
    state = jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)
    rng = np.random.default_rng(seed)
    as_jnp = lambda t: jax.tree.map(jnp.asarray, t)  # noqa: E731
    return state.replace(
        actor_params=as_jnp(randomize_like(state.actor_params, rng, 0.7)),
        actor_target_params=as_jnp(randomize_like(state.actor_target_params, rng, 0.7)),
        critic_params=as_jnp(randomize_like(state.critic_params, rng, 0.5)),
        critic_target_params=as_jnp(randomize_like(state.critic_target_params, rng, 0.5)),
    )


def np_tree(t):
    return jax.tree.map(lambda x: np.asarray(x, np.float64), t)


def assert_soft_update(new_online, old_target, new_target, tau):
    expected = jax.tree.map(lambda o, t: tau * o + (1.0 - tau) * t, np_tree(new_online), np_tree(old_target))
    jax.tree.map(lambda e, g: np.testing.assert_allclose(g, e, rtol=1e-5, atol=1e-6), expected, np_tree(new_target))


def test_ddpg_update_matches_numpy_algorithm_1():
    state, batch = randomized_state(ddpg), fixed_batch()
    new_state, metrics = ddpg_update(state, batch, jax.random.key(0))
    b = np_tree(batch._replace(mask=None))
    c, ct = state.critic_params["params"], state.critic_target_params["params"]

    next_q = critic_np(ct, b.next_obs, actor_np(state.actor_target_params, b.next_obs))
    y = b.reward + HP.gamma * (1.0 - b.terminal) * next_q
    q = critic_np(c, b.obs, b.action)
    loss = np.mean((q - y) ** 2)
    np.testing.assert_allclose(metrics["target_mean"], y.mean(), rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(metrics["q_mean"], q.mean(), rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(metrics["critic_loss"], loss, rtol=RTOL, atol=ATOL)

    # Actor loss is taken under the freshly updated critic (Algorithm 1 order).
    c_new = new_state.critic_params["params"]
    actor_loss = -np.mean(critic_np(c_new, b.obs, actor_np(state.actor_params, b.obs)))
    np.testing.assert_allclose(metrics["actor_loss"], actor_loss, rtol=RTOL, atol=ATOL)

    # Descent on the critic loss, ascent on Q for the actor (small Adam steps).
    new_loss = np.mean((critic_np(c_new, b.obs, b.action) - y) ** 2)
    assert new_loss < loss
    new_q_pi = np.mean(critic_np(c_new, b.obs, actor_np(new_state.actor_params, b.obs)))
    assert new_q_pi > -actor_loss

    # First Adam step moves each weight by lr * |g| / (|g| + eps) ~ lr: each net used its own lr.
    for old, new, lr in ((state.critic_params, new_state.critic_params, HP.critic_lr),
                         (state.actor_params, new_state.actor_params, HP.actor_lr)):
        step = np.concatenate([np.abs(np.ravel(n) - np.ravel(o)) for o, n in
                               zip(jax.tree.leaves(np_tree(old)), jax.tree.leaves(np_tree(new)))])
        np.testing.assert_allclose(step.max(), lr, rtol=1e-3)
        assert np.median(step) > 0.5 * lr

    # Polyak update every step, towards the new online nets.
    assert_soft_update(new_state.actor_params, state.actor_target_params, new_state.actor_target_params, HP.tau)
    assert_soft_update(new_state.critic_params, state.critic_target_params, new_state.critic_target_params, HP.tau)
    assert int(new_state.step) == 1


def test_td3_update_matches_numpy_clipped_double_q():
    state, batch = randomized_state(td3), fixed_batch()
    key = jax.random.key(7)
    new_state, metrics = td3_update(state, batch, key)
    b = np_tree(batch._replace(mask=None))
    c, ct = state.critic_params["params"], state.critic_target_params["params"]

    # Documented contract: the update's key is used whole for the smoothing noise.
    eps = np.asarray(jax.random.normal(key, (B, ACT_DIM)), np.float64)
    noise = np.clip(HP.policy_noise * eps, -HP.noise_clip, HP.noise_clip)
    next_a = np.clip(actor_np(state.actor_target_params, b.next_obs) + noise, -1.0, 1.0)
    assert np.any(np.abs(next_a) == 1.0)  # the action clip is exercised by this batch
    next_q = np.minimum(
        critic_np(ct["critic_0"], b.next_obs, next_a), critic_np(ct["critic_1"], b.next_obs, next_a)
    )
    y = b.reward + HP.gamma * (1.0 - b.terminal) * next_q
    q1 = critic_np(c["critic_0"], b.obs, b.action)
    q2 = critic_np(c["critic_1"], b.obs, b.action)
    loss = np.mean((q1 - y) ** 2) + np.mean((q2 - y) ** 2)
    np.testing.assert_allclose(metrics["target_mean"], y.mean(), rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(metrics["q_mean"], q1.mean(), rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(metrics["critic_loss"], loss, rtol=RTOL, atol=ATOL)

    c_new = new_state.critic_params["params"]
    actor_loss = -np.mean(critic_np(c_new["critic_0"], b.obs, actor_np(state.actor_params, b.obs)))
    np.testing.assert_allclose(metrics["actor_loss"], actor_loss, rtol=RTOL, atol=ATOL)


def _changed(a, b) -> bool:
    return any(not np.array_equal(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


@pytest.mark.parametrize("policy_delay", [2, 3])
def test_td3_delayed_actor_and_targets(policy_delay):
    hp = HP._replace(policy_delay=policy_delay)
    state = randomized_state(td3, hparams=hp)
    update = fast_jit(td3.update)
    for k in range(2 * policy_delay):
        new_state, metrics = update(state, fixed_batch(seed=k), jax.random.key(k))
        delayed_step = (k + 1) % policy_delay == 0
        assert float(metrics["actor_updated"]) == float(delayed_step)
        assert _changed(new_state.critic_params, state.critic_params)  # critic learns every step
        assert _changed(new_state.actor_params, state.actor_params) == delayed_step
        assert _changed(new_state.actor_opt_state, state.actor_opt_state) == delayed_step
        assert _changed(new_state.actor_target_params, state.actor_target_params) == delayed_step
        assert _changed(new_state.critic_target_params, state.critic_target_params) == delayed_step
        if delayed_step:
            assert_soft_update(new_state.critic_params, state.critic_target_params,
                               new_state.critic_target_params, hp.tau)
            assert_soft_update(new_state.actor_params, state.actor_target_params,
                               new_state.actor_target_params, hp.tau)
        state = new_state


def test_mask_drops_rows_exactly():
    """Masked rows (e.g. HER padding) with garbage values change nothing."""
    keep = np.arange(B) < B // 2
    full = fixed_batch(seed=3, mask=keep.astype(np.float32))
    garbage = full._replace(reward=np.where(keep, full.reward, 1e6).astype(np.float32))
    half = Batch(*(np.asarray(x)[keep] for x in fixed_batch(seed=3)[:5]))
    # TD3 (twin heads, the longer path) without smoothing noise, so the update is deterministic.
    alg = td3
    state = randomized_state(alg, hparams=HP._replace(policy_noise=0.0))
    key = jax.random.key(3)
    s_mask, m_mask = fast_jit(alg.update)(state, garbage, key)
    s_half, m_half = fast_jit(alg.update)(state, half, key)
    np.testing.assert_allclose(m_mask["critic_loss"], m_half["critic_loss"], rtol=1e-5)
    np.testing.assert_allclose(m_mask["actor_loss"], m_half["actor_loss"], rtol=1e-5)
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6),
                 (s_mask.critic_params, s_mask.actor_params), (s_half.critic_params, s_half.actor_params))
