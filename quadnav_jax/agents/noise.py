"""Exploration noise: Ornstein-Uhlenbeck (paper section 3.4), Gaussian (TD3), linear epsilon.

Paper reading (docs/task.md, "Learning (Algorithm 1 and Table 1)"): OU with mu = 0, sigma = 0.3,
theta = 0.6, one OU step per control step (dt = 1, as in the Keras DDPG reference), scaled by an
epsilon that falls linearly from 1 by 1e-5 per step (`agent.epsilon_clock`: per transition of
all envs, or per control step of each env; the same with the paper's one env). Intended use in
the training loop (per env, noise state in the carry):

    noise = ou_step(noise, key, ...)                      # before acting
    action = clip(mu(s) + linear_epsilon(epsilon_ticks(step, num_envs, clock)) * noise, -1, 1)
    noise = ou_reset_where(noise, done)                   # after the env step
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp

from quadnav_jax.config import EPSILON_CLOCK_CHOICES, AgentConfig

ArrayLike = jax.Array | float

# The paper's OU parameters (section 3.4), whose one home is AgentConfig in quadnav_jax/config/agent.py.
OU_MU = AgentConfig.ou_mu
OU_SIGMA = AgentConfig.ou_sigma
OU_THETA = AgentConfig.ou_theta
OU_DT = 1.0


def ou_init(shape: Sequence[int], dtype: jnp.dtype = jnp.float32) -> jax.Array:
    """OU state at the start of an episode: zeros of `shape` (e.g. [num_envs, action_dim])."""
    return jnp.zeros(shape, dtype)


def ou_step(
    noise_state: jax.Array,
    key: jax.Array,
    theta: ArrayLike = OU_THETA,
    sigma: ArrayLike = OU_SIGMA,
    mu: ArrayLike = OU_MU,
    dt: ArrayLike = OU_DT,
) -> jax.Array:
    """One Euler-Maruyama OU step x + theta (mu - x) dt + sigma sqrt(dt) N(0,1), elementwise."""
    gaussian = jax.random.normal(key, noise_state.shape, noise_state.dtype)
    return noise_state + theta * (mu - noise_state) * dt + sigma * jnp.sqrt(dt) * gaussian


def ou_reset_where(noise_state: jax.Array, done: jax.Array) -> jax.Array:
    """Zero the rows of `noise_state` [N, ...] where `done` [N] is true (new episode starts)."""
    # Broadcast done over the trailing (action) axes so any state rank works.
    done = jnp.reshape(done, done.shape + (1,) * (noise_state.ndim - done.ndim))
    return jnp.where(done, jnp.zeros_like(noise_state), noise_state)


def ou_sequence(
    key: jax.Array,
    num_steps: int,
    shape: Sequence[int],
    theta: ArrayLike = OU_THETA,
    sigma: ArrayLike = OU_SIGMA,
    mu: ArrayLike = OU_MU,
    dt: ArrayLike = OU_DT,
    x0: jax.Array | None = None,
) -> jax.Array:
    """States x_1..x_num_steps [num_steps, *shape] from x0 (default 0), step t using split(key)[t-1]."""
    x0 = ou_init(shape) if x0 is None else jnp.broadcast_to(jnp.asarray(x0, jnp.float32), shape)
    keys = jax.random.split(key, num_steps)

    def step(x: jax.Array, step_key: jax.Array) -> tuple[jax.Array, jax.Array]:
        x_next = ou_step(x, step_key, theta, sigma, mu, dt)
        return x_next, x_next

    _, xs = jax.lax.scan(step, x0, keys)
    return xs


def ou_closed_form_moments(
    t: ArrayLike,
    x0: ArrayLike = 0.0,
    theta: ArrayLike = OU_THETA,
    sigma: ArrayLike = OU_SIGMA,
    mu: ArrayLike = OU_MU,
    dt: ArrayLike = OU_DT,
) -> tuple[jax.Array, jax.Array]:
    """Exact mean and variance of the discrete OU state after t steps from x0."""
    # x_t = mu + a^t (x0 - mu) + sigma sqrt(dt) sum_k a^k eps_k with a = 1 - theta dt, so the
    # variance is a geometric sum sigma^2 dt (1 - a^(2t)) / (1 - a^2).
    t = jnp.asarray(t, jnp.float32)
    a = 1.0 - theta * dt
    mean = mu + (x0 - mu) * a**t
    one_minus_a2 = 1.0 - a**2
    # |a| = 1 (theta dt in {0, 2}) makes the sum t terms of 1: avoid 0/0.
    degenerate = jnp.abs(one_minus_a2) < 1e-12
    safe = jnp.where(degenerate, 1.0, one_minus_a2)
    var = sigma**2 * dt * jnp.where(degenerate, t, (1.0 - a ** (2.0 * t)) / safe)
    return mean, var


def gaussian_noise(key: jax.Array, shape: Sequence[int], sigma: ArrayLike) -> jax.Array:
    """Uncorrelated N(0, sigma^2) noise (TD3-style exploration)."""
    return sigma * jax.random.normal(key, shape)


def clipped_gaussian_noise(
    key: jax.Array, shape: Sequence[int], sigma: ArrayLike, clip: ArrayLike
) -> jax.Array:
    """N(0, sigma^2) clipped to [-clip, clip] (TD3 target policy smoothing)."""
    return jnp.clip(gaussian_noise(key, shape, sigma), -clip, clip)


def epsilon_ticks(env_steps: ArrayLike, num_envs: int, clock: str) -> jax.Array:
    """Ticks of epsilon's clock after `env_steps` control steps of `num_envs` envs in lockstep:
    every transition under clock 'transitions', every lockstep control step under 'env_steps'."""
    steps = jnp.asarray(env_steps, jnp.float32)  # float: steps * envs may pass int32's range
    if clock == "transitions":
        return steps * num_envs
    if clock == "env_steps":
        return steps
    raise ValueError(f"epsilon clock {clock!r} is not one of {EPSILON_CLOCK_CHOICES}")


def linear_epsilon(
    step: ArrayLike, start: float = 1.0, decay: float = 1e-5, minimum: float = 0.0
) -> jax.Array:
    """Exploration scale max(minimum, start - decay * step) (paper: from 1 by 1e-5 per step)."""
    return jnp.maximum(minimum, start - decay * jnp.asarray(step, jnp.float32))
