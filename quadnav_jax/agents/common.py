"""Shared actor-critic learner core for DDPG (paper Algorithm 1) and TD3.

Both algorithms are one update rule with three switches:
  * number of critic heads (1 for DDPG, 2 for TD3's clipped double Q),
  * target policy smoothing noise on mu'(s') (0 for DDPG),
  * policy delay: actor and target networks move every `policy_delay` critic updates (1 for DDPG).
`ddpg.py` and `td3.py` pick the switches; everything else lives here once.

Everything is pure and branch-free on traced values, so `jax.jit`, `jax.vmap` over a leading
seed axis and `jax.lax.scan` over updates all compose.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, NamedTuple, Optional, Tuple

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax import struct

from quadnav_jax.agents.networks import Actor, actor_from_params
from quadnav_jax.config import AgentConfig
from quadnav_jax.agents.noise import clipped_gaussian_noise

Params = Any
Metrics = Dict[str, jax.Array]
# Critic heads as a tuple: (q,) for DDPG, (q1, q2) for TD3; each [B].
QHeadsFn = Callable[[Params, jax.Array, jax.Array], Tuple[jax.Array, ...]]


class LearnerHParams(NamedTuple):
    """Learner hyperparameters; defaults are the paper's Table 1 and TD3's published values."""

    # Table 1 values, read from their one home, AgentConfig (quadnav_jax/config.py).
    actor_lr: float = AgentConfig.actor_lr
    critic_lr: float = AgentConfig.critic_lr
    tau: float = AgentConfig.tau  # Polyak rate of the target networks
    gamma: float = AgentConfig.gamma  # discount
    hidden_sizes: Tuple[int, ...] = (64, 64, 64)  # actor; section 4.2 (3 x 64)
    critic_hidden_sizes: Tuple[int, ...] = (64, 64, 64)  # not in the text: same as actor
    policy_noise: float = AgentConfig.policy_noise  # TD3 only: target smoothing std (normalized)
    noise_clip: float = AgentConfig.noise_clip  # TD3 only: clip of that noise
    policy_delay: int = AgentConfig.policy_delay  # TD3 only: critic updates per actor update
    max_grad_norm: Optional[float] = None  # global-norm gradient clipping; None = off
    critic_layer_norm: bool = AgentConfig.critic_layer_norm  # LayerNorm in the critic's hidden layers


class Batch(NamedTuple):
    """Replay transitions; `terminal` is 1.0 only for true terminals (not time-limit truncation)."""

    obs: jax.Array  # [B, obs_dim]
    action: jax.Array  # [B, action_dim], normalized to [-1, 1]
    reward: jax.Array  # [B]
    next_obs: jax.Array  # [B, obs_dim], the true final obs at episode ends (not the reset obs)
    terminal: jax.Array  # [B], crash / battery empty / goal / out of bounds
    mask: Optional[jax.Array] = None  # [B] weights (HER padding); None = all rows count


@struct.dataclass
class LearnerState:
    """Online and target networks with their Adam states; a pytree (hparams are static)."""

    actor_params: Params
    actor_target_params: Params
    critic_params: Params
    critic_target_params: Params
    actor_opt_state: optax.OptState
    critic_opt_state: optax.OptState
    step: jax.Array  # int32, number of critic updates done so far
    # Static (part of the treedef): changing them recompiles, vmapping over seeds shares them.
    hparams: LearnerHParams = struct.field(pytree_node=False)


def normalize_hparams(hparams: LearnerHParams) -> LearnerHParams:
    """Coerce sequence fields to tuples so the static hparams are hashable for jit."""
    return hparams._replace(
        hidden_sizes=tuple(int(h) for h in hparams.hidden_sizes),
        critic_hidden_sizes=tuple(int(h) for h in hparams.critic_hidden_sizes),
        policy_delay=int(hparams.policy_delay),
    )


def make_optimizer(learning_rate: float, max_grad_norm: Optional[float]) -> optax.GradientTransformation:
    """Adam (Table 1 learning rates), optionally after global-norm gradient clipping."""
    adam = optax.adam(learning_rate)
    if max_grad_norm is None:
        return adam
    return optax.chain(optax.clip_by_global_norm(max_grad_norm), adam)


def make_actor(hparams: LearnerHParams, action_dim: int) -> Actor:
    """Actor module for these hyperparameters."""
    return Actor(hidden_sizes=hparams.hidden_sizes, action_dim=action_dim)


def init_learner(
    key: jax.Array,
    obs_dim: int,
    action_dim: int,
    hparams: LearnerHParams,
    critic: nn.Module,
) -> LearnerState:
    """Random online networks, targets equal to them (Algorithm 1: theta' <- theta), fresh Adam."""
    hparams = normalize_hparams(hparams)
    actor_key, critic_key = jax.random.split(key)
    dummy_obs = jnp.zeros((1, obs_dim), jnp.float32)
    dummy_action = jnp.zeros((1, action_dim), jnp.float32)
    actor_params = make_actor(hparams, action_dim).init(actor_key, dummy_obs)
    critic_params = critic.init(critic_key, dummy_obs, dummy_action)
    actor_opt = make_optimizer(hparams.actor_lr, hparams.max_grad_norm)
    critic_opt = make_optimizer(hparams.critic_lr, hparams.max_grad_norm)
    return LearnerState(
        actor_params=actor_params,
        # Copies, not aliases: donation of the state must not see one buffer twice.
        actor_target_params=jax.tree.map(jnp.copy, actor_params),
        critic_params=critic_params,
        critic_target_params=jax.tree.map(jnp.copy, critic_params),
        actor_opt_state=actor_opt.init(actor_params),
        critic_opt_state=critic_opt.init(critic_params),
        step=jnp.zeros((), jnp.int32),
        hparams=hparams,
    )


def policy_apply(actor_params: Params, obs: jax.Array) -> jax.Array:
    """Deterministic action mu(s) in [-1, 1] (no exploration noise; evaluation and acting)."""
    return actor_from_params(actor_params).apply(actor_params, obs)


def masked_mean(x: jax.Array, mask: Optional[jax.Array]) -> jax.Array:
    """Mean of x over the batch, counting only rows with mask > 0 (plain mean if mask is None)."""
    if mask is None:
        return jnp.mean(x)
    mask = mask.astype(x.dtype)
    return jnp.sum(x * mask) / jnp.maximum(jnp.sum(mask), 1.0)


def td_target(reward: jax.Array, terminal: jax.Array, next_q: jax.Array, gamma: float) -> jax.Array:
    """Algorithm 1: y = r + gamma (1 - terminal) Q'(s', mu'(s'))."""
    return reward + gamma * (1.0 - terminal) * next_q


def soft_update(online: Params, target: Params, tau: float) -> Params:
    """Polyak averaging theta' <- tau theta + (1 - tau) theta' (Algorithm 1)."""
    return optax.incremental_update(new_tensors=online, old_tensors=target, step_size=tau)


def select_tree(pred: jax.Array, on_true: Any, on_false: Any) -> Any:
    """Leafwise jnp.where(pred, a, b): a branch-free lax.cond that stays cheap under vmap."""
    return jax.tree.map(lambda a, b: jnp.where(pred, a, b), on_true, on_false)


def actor_critic_update(
    state: LearnerState,
    batch: Batch,
    key: jax.Array,
    q_heads: QHeadsFn,
    policy_noise: float,
    noise_clip: float,
    policy_delay: int,
) -> Tuple[LearnerState, Metrics]:
    """One learner step: critic regression, (delayed) actor ascent, (delayed) soft target update."""
    hp = state.hparams
    actor = make_actor(hp, batch.action.shape[-1])
    actor_opt = make_optimizer(hp.actor_lr, hp.max_grad_norm)
    critic_opt = make_optimizer(hp.critic_lr, hp.max_grad_norm)

    # --- Critic target (Algorithm 1 line "set y_i"; TD3: smoothing + min over twin targets).
    next_action = actor.apply(state.actor_target_params, batch.next_obs)
    if policy_noise > 0.0:  # static: DDPG skips the noise and never touches the key
        noise = clipped_gaussian_noise(key, next_action.shape, policy_noise, noise_clip)
        next_action = jnp.clip(next_action + noise, -1.0, 1.0)
    next_qs = q_heads(state.critic_target_params, batch.next_obs, next_action)
    next_q = jnp.min(jnp.stack(next_qs), axis=0)  # one head: identity (DDPG)
    target = jax.lax.stop_gradient(td_target(batch.reward, batch.terminal, next_q, hp.gamma))

    # --- Critic: minimise MSE to y for every head (TD3 sums the two heads' losses).
    def critic_loss_fn(critic_params: Params) -> Tuple[jax.Array, jax.Array]:
        qs = q_heads(critic_params, batch.obs, batch.action)
        loss = sum(masked_mean(jnp.square(q - target), batch.mask) for q in qs)
        return loss, qs[0]

    (critic_loss, q), critic_grads = jax.value_and_grad(critic_loss_fn, has_aux=True)(
        state.critic_params
    )
    critic_updates, critic_opt_state = critic_opt.update(
        critic_grads, state.critic_opt_state, state.critic_params
    )
    critic_params = optax.apply_updates(state.critic_params, critic_updates)

    # --- Actor: maximise Q(s, mu(s)) under the freshly updated critic (Algorithm 1 order;
    # TD3 uses the first head only).
    def actor_loss_fn(actor_params: Params) -> jax.Array:
        q_pi = q_heads(critic_params, batch.obs, actor.apply(actor_params, batch.obs))[0]
        return -masked_mean(q_pi, batch.mask)

    actor_loss, actor_grads = jax.value_and_grad(actor_loss_fn)(state.actor_params)
    actor_updates, actor_opt_state = actor_opt.update(
        actor_grads, state.actor_opt_state, state.actor_params
    )
    actor_params = optax.apply_updates(state.actor_params, actor_updates)

    # --- Targets: Polyak towards the (new) online networks.
    actor_target_params = soft_update(actor_params, state.actor_target_params, hp.tau)
    critic_target_params = soft_update(critic_params, state.critic_target_params, hp.tau)

    # --- Delay (TD3): keep the proposed actor/target step only on every policy_delay-th critic
    # update (the 2nd, 4th, ... for delay 2). Selecting also the Adam state keeps its step count
    # and moments exactly as if the skipped actor updates never ran.
    if policy_delay > 1:  # static
        delayed = (state.step + 1) % policy_delay == 0
        actor_params = select_tree(delayed, actor_params, state.actor_params)
        actor_opt_state = select_tree(delayed, actor_opt_state, state.actor_opt_state)
        actor_target_params = select_tree(delayed, actor_target_params, state.actor_target_params)
        critic_target_params = select_tree(
            delayed, critic_target_params, state.critic_target_params
        )
    else:
        delayed = jnp.ones((), bool)

    new_state = state.replace(
        actor_params=actor_params,
        actor_target_params=actor_target_params,
        critic_params=critic_params,
        critic_target_params=critic_target_params,
        actor_opt_state=actor_opt_state,
        critic_opt_state=critic_opt_state,
        step=state.step + 1,
    )
    metrics = {
        "critic_loss": critic_loss,  # at the pre-update critic, the value whose gradient was used
        "actor_loss": actor_loss,  # -mean Q_new(s, mu_old(s)), reported even when not applied
        "q_mean": masked_mean(q, batch.mask),
        "target_mean": masked_mean(target, batch.mask),
        "actor_updated": delayed.astype(jnp.float32),
    }
    return new_state, metrics


def scan_updates(
    update_fn: Callable[[LearnerState, Batch, jax.Array], Tuple[LearnerState, Metrics]],
    state: LearnerState,
    batches: Batch,
    key: jax.Array,
) -> Tuple[LearnerState, Metrics]:
    """Run M updates with lax.scan over batches [M, B, ...]; metrics come back stacked [M]."""
    num_updates = jax.tree.leaves(batches)[0].shape[0]
    keys = jax.random.split(key, num_updates)

    def body(carry: LearnerState, xs: Tuple[Batch, jax.Array]) -> Tuple[LearnerState, Metrics]:
        batch, step_key = xs
        return update_fn(carry, batch, step_key)

    return jax.lax.scan(body, state, (batches, keys))

