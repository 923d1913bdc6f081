"""The actor-critic learner: DDPG (paper Algorithm 1, section 3.4) and TD3 as one update rule.

Three settings of `AgentConfig` pick the algorithm (their values: experiments/algo/*.yaml):
  * `num_critics`: an ensemble of critics with stacked parameters, applied with one `jax.vmap`
    (1 for DDPG; 2 for TD3, whose target takes the minimum: clipped double Q),
  * `policy_noise` / `noise_clip`: target policy smoothing a' = clip(mu'(s') + clip(N, +-c), -1, 1)
    (0 for DDPG, where a' = mu'(s') exactly),
  * `policy_delay`: actor and targets move on every policy_delay-th critic update (1 for DDPG).
Per update, in Algorithm 1's order:
  y = r + gamma (1 - terminal) min_k Q'_k(s', a')       (target networks)
  critics: minimise sum_k mean (y - Q_k(s, a))^2
  actor:   maximise mean Q_1(s, mu(s)) under the freshly updated critic
  targets: theta' <- tau theta + (1 - tau) theta'
The learning rates, tau, gamma and the smoothing noise are traced (`Hyperparams` in the state);
everything is branch-free on traced values, so jit, vmap over seeds or hyperparameters and scan
over updates compose.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax
from flax import struct

from quadnav_jax.agents.hyperparams import Hyperparams, LearnerStructure
from quadnav_jax.agents.networks import Actor, Critic, actor_from_params
from quadnav_jax.agents.noise import clipped_gaussian_noise
from quadnav_jax.config import AgentConfig

Params = Any
Metrics = dict[str, jax.Array]


class Batch(NamedTuple):
    """Replay transitions; `terminal` is 1.0 only for true terminals (not time-limit truncation)."""

    obs: jax.Array  # [B, obs_dim]
    action: jax.Array  # [B, action_dim], normalized to [-1, 1]
    reward: jax.Array  # [B]
    next_obs: jax.Array  # [B, obs_dim], the true final obs at episode ends (not the reset obs)
    terminal: jax.Array  # [B], crash / battery empty / goal / out of bounds


@struct.dataclass
class LearnerState:
    """Online and target networks, their Adam states, and the traced hyperparameters."""

    actor_params: Params
    actor_target_params: Params
    critic_params: Params  # every leaf stacked over the ensemble: [num_critics, ...]
    critic_target_params: Params
    actor_opt_state: optax.OptState
    critic_opt_state: optax.OptState
    step: jax.Array  # int32, number of critic updates done so far
    hparams: Hyperparams  # traced: a new value reuses the compiled update
    structure: LearnerStructure = struct.field(pytree_node=False)  # static: a change recompiles


def make_moments(max_grad_norm: float | None) -> optax.GradientTransformation:
    """Adam's moment scaling, optionally after global-norm clipping; the (traced) learning rate is
    applied by `descend`, so it is not a constant of the compiled program."""
    adam = optax.scale_by_adam()
    return (
        adam
        if max_grad_norm is None
        else optax.chain(optax.clip_by_global_norm(max_grad_norm), adam)
    )


def descend(
    optimizer: optax.GradientTransformation,
    grads: Params,
    opt_state: Any,
    params: Params,
    learning_rate: jax.Array,
) -> tuple[Params, Any]:
    """One Adam step params - learning_rate * adam(grads) (optax.adam with a traced rate)."""
    direction, opt_state = optimizer.update(grads, opt_state, params)
    return jax.tree.map(lambda p, d: p - learning_rate * d, params, direction), opt_state


def make_actor(structure: LearnerStructure, action_dim: int) -> Actor:
    """Actor module for this structure."""
    return Actor(hidden_sizes=structure.actor_hidden_sizes, action_dim=action_dim)


def make_critic(structure: LearnerStructure) -> Critic:
    """One critic of the ensemble."""
    return Critic(
        hidden_sizes=structure.critic_hidden_sizes, layer_norm=structure.critic_layer_norm
    )


def critic_values(
    structure: LearnerStructure, critic_params: Params, obs: jax.Array, action: jax.Array
) -> jax.Array:
    """Q_k(s, a) of every critic of the ensemble: [num_critics, ...batch]."""
    critic = make_critic(structure)
    return jax.vmap(critic.apply, in_axes=(0, None, None))(critic_params, obs, action)


def init(
    key: jax.Array,
    obs_dim: int,
    action_dim: int,
    agent: AgentConfig,
    hparams: Hyperparams | None = None,
) -> LearnerState:
    """Random online networks, targets equal to them (Algorithm 1: theta' <- theta), fresh Adam.

    `hparams` (default: the values of `agent`) may be traced, e.g. one of a vmapped sweep."""
    structure = LearnerStructure.from_config(agent)
    hparams = Hyperparams.from_config(agent) if hparams is None else hparams
    actor_key, critic_key = jax.random.split(key)
    dummy_obs = jnp.zeros((1, obs_dim), jnp.float32)
    dummy_action = jnp.zeros((1, action_dim), jnp.float32)
    actor_params = make_actor(structure, action_dim).init(actor_key, dummy_obs)
    critic_keys = jax.random.split(critic_key, structure.num_critics)
    critic_params = jax.vmap(make_critic(structure).init, in_axes=(0, None, None))(
        critic_keys, dummy_obs, dummy_action
    )
    optimizer = make_moments(structure.max_grad_norm)
    return LearnerState(
        actor_params=actor_params,
        # Copies, not aliases: donation of the state must not see one buffer twice.
        actor_target_params=jax.tree.map(jnp.copy, actor_params),
        critic_params=critic_params,
        critic_target_params=jax.tree.map(jnp.copy, critic_params),
        actor_opt_state=optimizer.init(actor_params),
        critic_opt_state=optimizer.init(critic_params),
        step=jnp.zeros((), jnp.int32),
        hparams=jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), hparams),
        structure=structure,
    )


def policy_apply(actor_params: Params, obs: jax.Array) -> jax.Array:
    """Deterministic action mu(s) in [-1, 1] (no exploration noise; evaluation and acting)."""
    return actor_from_params(actor_params).apply(actor_params, obs)


def td_target(
    reward: jax.Array, terminal: jax.Array, next_q: jax.Array, gamma: jax.Array
) -> jax.Array:
    """Algorithm 1: y = r + gamma (1 - terminal) Q'(s', mu'(s'))."""
    return reward + gamma * (1.0 - terminal) * next_q


def soft_update(online: Params, target: Params, tau: jax.Array) -> Params:
    """Polyak averaging theta' <- tau theta + (1 - tau) theta' (Algorithm 1)."""
    return jax.tree.map(lambda o, t: tau * o + (1.0 - tau) * t, online, target)


def select_tree(pred: jax.Array, on_true: Any, on_false: Any) -> Any:
    """Leafwise jnp.where(pred, a, b): a branch-free lax.cond that stays cheap under vmap."""
    return jax.tree.map(lambda a, b: jnp.where(pred, a, b), on_true, on_false)


def update(state: LearnerState, batch: Batch, key: jax.Array) -> tuple[LearnerState, Metrics]:
    """One learner step: critic regression, (delayed) actor ascent, (delayed) soft target update.
    `key` is used whole for the target smoothing noise (zero noise when policy_noise is 0)."""
    structure, hp = state.structure, state.hparams
    actor = make_actor(structure, batch.action.shape[-1])
    optimizer = make_moments(structure.max_grad_norm)

    # --- Critic target (Algorithm 1 "set y_i"): smoothed target action, minimum over the ensemble.
    next_action = actor.apply(state.actor_target_params, batch.next_obs)
    noise = clipped_gaussian_noise(key, next_action.shape, hp.policy_noise, hp.noise_clip)
    next_action = jnp.clip(next_action + noise, -1.0, 1.0)
    next_q = jnp.min(
        critic_values(structure, state.critic_target_params, batch.next_obs, next_action), axis=0
    )
    target = jax.lax.stop_gradient(td_target(batch.reward, batch.terminal, next_q, hp.gamma))

    # --- Critics: minimise the MSE to y, summed over the ensemble.
    def critic_loss_fn(critic_params: Params) -> tuple[jax.Array, jax.Array]:
        qs = critic_values(structure, critic_params, batch.obs, batch.action)
        return jnp.sum(jnp.mean(jnp.square(qs - target), axis=-1)), qs[0]

    (critic_loss, q), critic_grads = jax.value_and_grad(critic_loss_fn, has_aux=True)(
        state.critic_params
    )
    critic_params, critic_opt_state = descend(
        optimizer, critic_grads, state.critic_opt_state, state.critic_params, hp.critic_lr
    )

    # --- Actor: maximise Q_1(s, mu(s)) under the freshly updated critic (Algorithm 1's order),
    # less preactivation_penalty x the mean squared pre-tanh output (0 in the paper). Deep in
    # tanh's saturation dQ/da reaches the weights scaled by 1 - tanh^2 ~ 0, and an actor that has
    # pinned an action at -1 stays there; the penalty's gradient 2 x lambda x grows instead.
    def actor_loss_fn(actor_params: Params) -> tuple[jax.Array, jax.Array]:
        first_critic = jax.tree.map(lambda x: x[0], critic_params)
        preactivation = actor.apply(actor_params, batch.obs, preactivation=True)
        q_new = make_critic(structure).apply(first_critic, batch.obs, jnp.tanh(preactivation))
        penalty = jnp.mean(jnp.sum(jnp.square(preactivation), axis=-1))
        q_loss = -jnp.mean(q_new)  # the reported actor loss: Algorithm 1's, without the penalty
        return q_loss + hp.preactivation_penalty * penalty, q_loss

    (_, actor_loss), actor_grads = jax.value_and_grad(actor_loss_fn, has_aux=True)(
        state.actor_params
    )
    actor_params, actor_opt_state = descend(
        optimizer, actor_grads, state.actor_opt_state, state.actor_params, hp.actor_lr
    )

    # --- Targets: Polyak towards the (new) online networks.
    actor_target_params = soft_update(actor_params, state.actor_target_params, hp.tau)
    critic_target_params = soft_update(critic_params, state.critic_target_params, hp.tau)

    # --- Delay: keep the proposed actor and target step only on every policy_delay-th critic
    # update (the 2nd, 4th, ... for delay 2; every one for delay 1). Selecting the Adam state too
    # keeps its step count and moments as if the skipped actor updates never ran.
    delayed = (state.step + 1) % structure.policy_delay == 0
    new_state = state.replace(
        actor_params=select_tree(delayed, actor_params, state.actor_params),
        actor_target_params=select_tree(delayed, actor_target_params, state.actor_target_params),
        critic_params=critic_params,
        critic_target_params=select_tree(delayed, critic_target_params, state.critic_target_params),
        actor_opt_state=select_tree(delayed, actor_opt_state, state.actor_opt_state),
        critic_opt_state=critic_opt_state,
        step=state.step + 1,
    )
    metrics = {
        "critic_loss": critic_loss,  # at the pre-update critics, the value whose gradient was used
        "actor_loss": actor_loss,  # -mean Q_new(s, mu_old(s)), reported even when not applied
        "q_mean": jnp.mean(q),
        "target_mean": jnp.mean(target),
        "actor_updated": delayed.astype(jnp.float32),
    }
    return new_state, metrics
