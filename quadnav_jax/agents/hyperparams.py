"""The agent's configuration split into what the compiled program is specialised on and what it
reads at run time (rejax's pattern).

`LearnerStructure` holds the structural choices (network sizes, number of critics, policy delay,
layer norm, gradient clipping, exploration kind): static, part of the treedef, a change
recompiles. `Hyperparams` holds every other scalar of `AgentConfig` as a float32 array: a pytree
carried in the learner state, so a new tau reuses the compiled program and
`jax.vmap` over a batch of `Hyperparams` trains a sweep in one program, like a sweep over seeds.
Both are read from the `AgentConfig` the command line built; neither holds defaults of its own.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from quadnav_jax.config import AgentConfig


@struct.dataclass
class Hyperparams:
    """The traced scalars of `AgentConfig` (same names), each a float32 array (scalar or batched)."""

    actor_lr: jax.Array
    critic_lr: jax.Array
    actor_lr_final_fraction: jax.Array
    tau: jax.Array
    gamma: jax.Array
    policy_noise: jax.Array
    noise_clip: jax.Array
    ou_theta: jax.Array
    ou_sigma: jax.Array
    ou_mu: jax.Array
    gaussian_std: jax.Array
    epsilon_start: jax.Array
    epsilon_decay: jax.Array
    epsilon_min: jax.Array
    preactivation_penalty: jax.Array

    @classmethod
    def from_config(cls, agent: AgentConfig) -> Hyperparams:
        """The values of `agent`, as float32 arrays."""
        return cls(**{name: jnp.asarray(getattr(agent, name), jnp.float32) for name in cls.names()})

    @classmethod
    def sweep(cls, agent: AgentConfig, name: str, values) -> Hyperparams:
        """A batch of len(values) hyperparameter sets: `agent`'s values, with field `name` set to
        each of `values` in turn (the leading axis that `jax.vmap` over `make_train` maps)."""
        base = cls.from_config(agent)
        batch = jax.tree.map(lambda leaf: jnp.broadcast_to(leaf, (len(values),)), base)
        return batch.replace(**{name: jnp.asarray(values, jnp.float32)})

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The `AgentConfig` fields that are traced."""
        return tuple(field.name for field in dataclasses.fields(cls))


@dataclasses.dataclass(frozen=True)
class LearnerStructure:
    """The static part of `AgentConfig` the learner is compiled for (hashable)."""

    actor_hidden_sizes: tuple[int, ...]
    critic_hidden_sizes: tuple[int, ...]
    num_critics: int
    policy_delay: int
    critic_layer_norm: bool
    max_grad_norm: float | None  # None: no gradient clipping

    @classmethod
    def from_config(cls, agent: AgentConfig) -> LearnerStructure:
        """The structural fields of `agent` (max_grad_norm 0 means no clipping)."""
        return cls(
            actor_hidden_sizes=tuple(agent.actor_hidden_sizes),
            critic_hidden_sizes=tuple(agent.critic_hidden_sizes),
            num_critics=int(agent.num_critics),
            policy_delay=int(agent.policy_delay),
            critic_layer_norm=bool(agent.critic_layer_norm),
            max_grad_norm=float(agent.max_grad_norm) or None,
        )
