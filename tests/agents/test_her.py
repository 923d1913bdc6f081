"""HER "future" relabelling checked row by row against the segments it came from."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents_test_utils import fast_jit
from quadnav_jax.agents import her_relabel_future, same_episode_mask

T = 10
N = 512  # segments per call; one size everywhere so each obs_dim compiles once
ORIGINAL_GOAL = np.array([100.0, 100.0, 100.0], np.float32)  # never an achieved position
SUCCESS_RADIUS = 0.5


def distance_reward(obs, action, next_obs, goal):
    """Simple stand-in for eq. 4 (one transition): -distance to goal, terminal within 0.5 m."""
    dist = jnp.linalg.norm(next_obs[0:3] - goal)
    return -dist, (dist < SUCCESS_RADIUS).astype(jnp.float32)


def make_segments(num_segments: int, obs_dim: int, seed: int = 0):
    """Segments whose achieved positions encode (b, t): next_obs[b, t, 0] = b T + t + 0.25."""
    rng = np.random.default_rng(seed)
    b_idx, t_idx = np.meshgrid(np.arange(num_segments), np.arange(T), indexing="ij")
    next_pos = np.stack([b_idx * T + t_idx + 0.25, -b_idx - 1.0, t_idx + 0.5], axis=-1).astype(np.float32)
    pos = np.concatenate([np.zeros_like(next_pos[:, :1]), next_pos[:, :-1]], axis=1)
    goal = np.broadcast_to(ORIGINAL_GOAL, pos.shape)
    battery = rng.uniform(0, 200, (num_segments, T, 1)).astype(np.float32)
    obs = np.concatenate([pos, goal, battery], axis=-1)[..., :obs_dim]
    next_obs = np.concatenate([next_pos, goal, battery - 1.8], axis=-1)[..., :obs_dim]
    action = rng.uniform(-1, 1, (num_segments, T, 3)).astype(np.float32)
    reward = rng.normal(size=(num_segments, T)).astype(np.float32)
    terminal = (rng.uniform(size=(num_segments, T)) < 0.1).astype(np.float32)
    episode_end = rng.uniform(size=(num_segments, T)) < 0.15
    return obs, next_obs, action, reward, terminal, episode_end


@fast_jit
def relabel(obs, next_obs, action, reward, terminal, valid, key, relabel_prob):
    return her_relabel_future(obs, next_obs, action, reward, terminal, valid, key, relabel_prob, distance_reward)


def reference_mask(episode_end: np.ndarray) -> np.ndarray:
    mask = np.zeros(episode_end.shape, np.float32)
    for b in range(episode_end.shape[0]):
        for t in range(T):
            mask[b, t] = 1.0
            if episode_end[b, t]:
                break
    return mask


def test_same_episode_mask_matches_loop():
    *_, episode_end = make_segments(N, 7)
    np.testing.assert_array_equal(same_episode_mask(jnp.asarray(episode_end)), reference_mask(episode_end))


@pytest.mark.parametrize("obs_dim", [7, 6])
def test_relabelled_goals_are_future_achieved_positions_in_episode(obs_dim):
    num_segments, prob = N, 0.7
    obs, next_obs, action, reward, terminal, episode_end = make_segments(num_segments, obs_dim)
    valid = reference_mask(episode_end)
    out = relabel(obs, next_obs, action, reward, terminal, valid, jax.random.key(0), prob)
    out = jax.tree.map(np.asarray, out)
    assert out.obs.shape == (num_segments * T, obs_dim) and out.mask.shape == (num_segments * T,)
    np.testing.assert_array_equal(out.mask, valid.reshape(-1))
    np.testing.assert_array_equal(out.action, action.reshape(-1, 3))
    # Everything but the goal slice is untouched (position, battery).
    keep = [i for i in range(obs_dim) if i not in (3, 4, 5)]
    np.testing.assert_array_equal(out.obs[:, keep], obs.reshape(-1, obs_dim)[:, keep])
    np.testing.assert_array_equal(out.next_obs[:, keep], next_obs.reshape(-1, obs_dim)[:, keep])
    np.testing.assert_array_equal(out.obs[:, 3:6], out.next_obs[:, 3:6])

    last_valid = valid.sum(axis=1).astype(int) - 1
    relabelled, picked_offsets = 0, []
    for row in range(num_segments * T):
        b, t = divmod(row, T)
        goal = out.obs[row, 3:6]
        if np.array_equal(goal, ORIGINAL_GOAL):  # not relabelled: stored values kept exactly
            assert out.reward[row] == reward[b, t] and out.terminal[row] == terminal[b, t]
            continue
        assert valid[b, t] == 1.0, "only transitions of step 0's episode are relabelled"
        relabelled += 1
        t_future = int(round(goal[0] - b * T - 0.25))  # decode the achieved position
        np.testing.assert_array_equal(goal, next_obs[b, t_future, 0:3])
        assert t <= t_future <= last_valid[b], "future step in the same episode"
        dist = np.linalg.norm(next_obs[b, t, 0:3].astype(np.float64) - goal)
        np.testing.assert_allclose(out.reward[row], -dist, rtol=1e-6)
        assert out.terminal[row] == float(dist < SUCCESS_RADIUS)
        if t == 0 and last_valid[b] == T - 1:
            picked_offsets.append(t_future)
    # Relabel fraction: binomial, 5 standard errors.
    n_valid = valid.sum()
    assert abs(relabelled / n_valid - prob) < 5 * np.sqrt(prob * (1 - prob) / n_valid)
    # From t = 0 of a full-length episode every future index 0..T-1 gets drawn (t' = t included).
    assert set(picked_offsets) == set(range(T))


def test_relabel_prob_zero_is_identity_and_one_relabels_all_valid():
    obs, next_obs, action, reward, terminal, episode_end = make_segments(N, 7, seed=1)
    valid = reference_mask(episode_end)
    same = relabel(obs, next_obs, action, reward, terminal, valid, jax.random.key(1), 0.0)
    for got, want in zip(same[:5], (obs, action, reward, next_obs, terminal)):
        np.testing.assert_array_equal(got, want.reshape((-1,) + want.shape[2:]))
    every = relabel(obs, next_obs, action, reward, terminal, valid, jax.random.key(1), 1.0)
    changed = np.any(np.asarray(every.obs[:, 3:6]) != ORIGINAL_GOAL, axis=-1)
    np.testing.assert_array_equal(changed, valid.reshape(-1) == 1.0)


def test_valid_mask_is_treated_as_a_prefix():
    obs, next_obs, action, reward, terminal, _ = make_segments(N, 7, seed=2)
    holes = np.ones((N, T), np.float32)
    holes[:, 3] = 0.0  # a later "1" after a "0" must not count as the same episode
    out = relabel(obs, next_obs, action, reward, terminal, holes, jax.random.key(2), 1.0)
    expected = (np.arange(T) < 3).astype(np.float32)
    np.testing.assert_array_equal(np.asarray(out.mask).reshape(N, T), np.broadcast_to(expected, (N, T)))
    goal_x = np.asarray(out.obs[:, 3]).reshape(N, T)
    t_future = np.round(goal_x[:, :3] - np.arange(N)[:, None] * T - 0.25)
    assert np.all(t_future <= 2)
