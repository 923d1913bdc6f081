"""Actor and critic networks of the actor-critic learner (paper section 3.4); the learner stacks
several critics into a vmapped ensemble (agents/actor_critic.py).

The paper's Figure 1 (layer sizes) is not in the text; section 4.2 uses 3 hidden layers of 64 and
section 4.4 uses 128 units per layer, so the sizes are arguments, not constants here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp

# DDPG paper (Lillicrap et al. 2016, section 7): final-layer weights and biases ~ U(-3e-3, 3e-3).
FINAL_LAYER_INIT_SCALE = 3e-3


def symmetric_uniform(scale: float) -> Callable[..., jax.Array]:
    """Initializer drawing from U(-scale, scale) (flax's `uniform` is one-sided [0, scale))."""

    def init(key: jax.Array, shape: Sequence[int], dtype: Any = jnp.float32) -> jax.Array:
        return jax.random.uniform(key, shape, dtype, minval=-scale, maxval=scale)

    return init


def _relu_mlp_trunk(
    x: jax.Array, hidden_sizes: Sequence[int], layer_norm: bool = False
) -> jax.Array:
    """Hidden Dense(+LayerNorm)+relu layers named hidden_0, hidden_1, ... (names relied on by tests)."""
    for i, size in enumerate(hidden_sizes):
        x = nn.Dense(size, name=f"hidden_{i}")(x)
        if layer_norm:
            x = nn.LayerNorm(name=f"norm_{i}")(x)
        x = nn.relu(x)
    return x


class Actor(nn.Module):
    """Deterministic policy mu(s): relu MLP with tanh output in [-1, 1] (paper section 3.4)."""

    hidden_sizes: Sequence[int]
    action_dim: int

    @nn.compact
    def __call__(self, obs: jax.Array, preactivation: bool = False) -> jax.Array:
        """mu(s), or with `preactivation` the output layer's value before the tanh."""
        x = _relu_mlp_trunk(obs, self.hidden_sizes)
        # Small final layer keeps the pre-tanh output near 0 at init: the first actions are
        # near the centre of the range (tanh unsaturated, so its gradient is not vanishing) and
        # the early dQ/da gradients are not swamped by a large random policy.
        x = nn.Dense(
            self.action_dim,
            kernel_init=symmetric_uniform(FINAL_LAYER_INIT_SCALE),
            bias_init=symmetric_uniform(FINAL_LAYER_INIT_SCALE),
            name="output",
        )(x)
        return x if preactivation else jnp.tanh(x)


class Critic(nn.Module):
    """Action-value Q(s, a): relu MLP on concat(obs, action), returns shape [...] (no last axis)."""

    hidden_sizes: Sequence[int]
    layer_norm: bool = False  # LayerNorm after every hidden Dense: bounds Q's growth off-data

    @nn.compact
    def __call__(self, obs: jax.Array, action: jax.Array) -> jax.Array:
        # Action enters at the input (TD3 habit); the DDPG paper's "insert at layer 2" variant
        # matters little for 3-d actions.
        x = _relu_mlp_trunk(
            jnp.concatenate([obs, action], axis=-1), self.hidden_sizes, self.layer_norm
        )
        # Small final layer: initial Q ~ 0, so early bootstrapped targets y are ~ r, not noise.
        q = nn.Dense(
            1,
            kernel_init=symmetric_uniform(FINAL_LAYER_INIT_SCALE),
            bias_init=symmetric_uniform(FINAL_LAYER_INIT_SCALE),
            name="output",
        )(x)
        return jnp.squeeze(q, axis=-1)


def actor_from_params(actor_params: Any) -> Actor:
    """Rebuild the Actor module whose layer sizes match `actor_params` (shapes are static)."""
    layers = actor_params["params"]
    num_hidden = sum(1 for name in layers if name.startswith("hidden_"))
    hidden_sizes = tuple(int(layers[f"hidden_{i}"]["kernel"].shape[-1]) for i in range(num_hidden))
    action_dim = int(layers["output"]["kernel"].shape[-1])
    return Actor(hidden_sizes=hidden_sizes, action_dim=action_dim)
