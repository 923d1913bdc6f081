"""The jitted training blocks and `make_train(config) -> train(key, hparams)`.

One iteration = `env_steps_per_iteration` control steps of `num_envs` envs (exploration noise
from a per-env Ornstein-Uhlenbeck state carried in the scan) + `updates_per_iteration` gradient
updates on replay minibatches. `run_iterations(carry, n)` runs n of them in one compiled program
(n is traced), and `evaluate` flies the frozen actor on the periodic-evaluation episodes. Both
drivers run exactly these two programs: `train(key)` in-graph (a scan over evaluation blocks, so
`jax.vmap(train)` trains several seeds, or several hyperparameter values, at once) and the Python
loop of `training/driver.py`, which adds checkpoints, logs and early stopping around them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from quadnav_jax import agents
from quadnav_jax.agents import Batch, Hyperparams, LearnerState, actor_critic
from quadnav_jax.agents.policy import make_policy_controller
from quadnav_jax.config import EnvConfig, RunConfig
from quadnav_jax.envs import AutoResetWrapper, QuadNavEnv
from quadnav_jax.envs.terminations import SUCCESS
from quadnav_jax.evaluation.rollout import run_episodes_until_done
from quadnav_jax.training.replay import (
    StoredTransition,
    as_batch,
    her_minibatch,
    make_replay_buffer,
)
from quadnav_jax.training.selection import NO_EVALUATION, improves

# HER samples, for every minibatch row, this many consecutive steps of one env: step 0 is the
# transition learned from, its "future" goal comes from the steps after it (up to 8 s ahead at the
# 0.25 s control period; a goal-A flight is ~40 steps). One row per segment keeps the minibatch
# as decorrelated as plain sampling: with all rows of a few segments, HER hurt (BENCHMARKS.md).
# The cap keeps relabelled goals within 8 s of the row: a window to the episode's end (up to 150
# steps) solved goalA_sparse with 2 of 5 seeds against this one's 5 of 5 (BENCHMARKS.md, "Findings").
HER_SEGMENT_LENGTH = 32


@struct.dataclass
class TrainCarry:
    """Everything one training iteration reads and writes (donated between iterations)."""

    learner: LearnerState  # with the traced hyperparameters the exploration reads too
    env_state: Any  # brax State, batched over envs
    noise: jnp.ndarray  # [num_envs, 3] OU state
    episode_return: jnp.ndarray  # [num_envs] running return of the current episodes
    buffer: Any  # flashbax buffer state
    key: jnp.ndarray
    vector_steps: jnp.ndarray  # control steps taken by each env so far (epsilon's clock reads it)
    episodes: jnp.ndarray  # finished training episodes
    successes: jnp.ndarray  # of which reached the goal


class TrainFns(NamedTuple):
    """The pieces of a run, to be jitted by the drivers; built once by `make_train_fns`."""

    env: QuadNavEnv
    init: Callable[[jax.Array, Hyperparams | None], TrainCarry]  # (key, hparams or None)
    iteration: Callable[[TrainCarry], tuple[TrainCarry, dict]]
    run_iterations: Callable[
        [TrainCarry, Any], tuple[TrainCarry, dict]
    ]  # (carry, n) -> summed metrics
    evaluate: Callable[[Any, jax.Array], dict]  # (actor_params, key) -> eval summary
    evaluate_episodes: Callable[[Any, jax.Array], dict]  # the same episodes, one row each
    sample_batch: Callable[[Any, jax.Array], Batch]  # (buffer state, key) -> a learner minibatch
    transitions_per_iteration: int


def make_train_fns(config: RunConfig) -> TrainFns:
    """Build env, buffer, learner and the jitted-to-be iteration for `config`."""
    env = QuadNavEnv(config.env)
    train_env = AutoResetWrapper(env)
    agent_cfg = config.agent
    obs_scale = env.observation_scale()
    num_envs, steps = config.num_envs, config.env_steps_per_iteration
    her = config.her_relabel_prob > 0
    segment = HER_SEGMENT_LENGTH if her else 1
    buffer = make_replay_buffer(
        num_envs,
        config.buffer_size,
        config.batch_size,
        segment,
        max(config.learning_starts, config.batch_size),
    )
    agent_controller = make_policy_controller(None, config.env, env)
    dummy = StoredTransition(
        obs=jnp.zeros(env.observation_size),
        action=jnp.zeros(3),
        reward=jnp.zeros(()),
        next_obs=jnp.zeros(env.observation_size),
        terminal=jnp.zeros(()),
        episode_end=jnp.zeros(()),
        termination=jnp.zeros((), jnp.int32),
    )
    step_env = jax.vmap(train_env.step)

    def init(key: jax.Array, hparams: Hyperparams | None = None) -> TrainCarry:
        """The first carry; `hparams` (default: the config's values) may be traced."""
        learner_key, env_key, key = jax.random.split(key, 3)
        env_state = jax.vmap(train_env.reset)(jax.random.split(env_key, num_envs))
        carry = TrainCarry(
            learner=actor_critic.init(learner_key, env.observation_size, 3, agent_cfg, hparams),
            env_state=env_state,
            noise=agents.ou_init((num_envs, 3)),
            episode_return=jnp.zeros(num_envs),
            buffer=buffer.init(dummy),
            key=key,
            vector_steps=jnp.zeros((), jnp.int32),
            episodes=jnp.zeros((), jnp.int32),
            successes=jnp.zeros((), jnp.int32),
        )
        # Distinct buffers for every leaf (obs and final_obs start equal): donation needs them.
        return jax.tree_util.tree_map(jnp.copy, carry)

    def explore(carry: TrainCarry, key: jax.Array):
        """Noisy action a = mu(s) + epsilon * N (Algorithm 1), N from OU or Gaussian noise."""
        hp = carry.learner.hparams
        ticks = agents.epsilon_ticks(carry.vector_steps, num_envs, agent_cfg.epsilon_clock)
        epsilon = agents.linear_epsilon(ticks, hp.epsilon_start, hp.epsilon_decay, hp.epsilon_min)
        if agent_cfg.exploration == "ou":  # static: the kind of noise is structure
            noise = agents.ou_step(carry.noise, key, hp.ou_theta, hp.ou_sigma, hp.ou_mu)
            perturbation = noise
        else:
            noise = carry.noise
            perturbation = agents.gaussian_noise(key, carry.noise.shape, hp.gaussian_std)
        mean_action = agents.policy_apply(
            carry.learner.actor_params, carry.env_state.obs / obs_scale
        )
        return jnp.clip(mean_action + epsilon * perturbation, -1.0, 1.0), noise

    def env_step(carry: TrainCarry, _):
        key, noise_key = jax.random.split(carry.key)
        action, noise = explore(carry, noise_key)
        next_state = step_env(carry.env_state, action)
        done = next_state.done
        truncation = next_state.info["truncation"]
        termination = next_state.info["termination"]
        stored = StoredTransition(
            obs=carry.env_state.obs,
            action=action,
            reward=next_state.reward,
            next_obs=next_state.info["final_obs"],  # the true end of the step, not the reset obs
            terminal=done * (1.0 - truncation),  # time limits bootstrap
            episode_end=done,
            termination=termination,
        )
        episode_return = carry.episode_return + next_state.reward
        finished = done > 0
        stats = dict(
            episodes=jnp.sum(finished),
            successes=jnp.sum(finished & (termination == SUCCESS)),
            return_sum=jnp.sum(jnp.where(finished, episode_return, 0.0)),
            battery_sum=jnp.sum(jnp.where(finished, next_state.info["battery_used"], 0.0)),
        )
        carry = carry.replace(
            env_state=next_state,
            noise=agents.ou_reset_where(noise, finished),
            episode_return=jnp.where(finished, 0.0, episode_return),
            key=key,
            vector_steps=carry.vector_steps + 1,
            episodes=carry.episodes + stats["episodes"],
            successes=carry.successes + stats["successes"],
        )
        return carry, (stored, stats)

    def sample_batch(buffer_state, key: jax.Array) -> Batch:
        """A replay minibatch (HER-relabelled if enabled), observations scaled as when acting."""
        sample_key, her_key = jax.random.split(key)
        segments: StoredTransition = buffer.sample(buffer_state, sample_key).experience
        if her:
            batch = her_minibatch(
                segments,
                her_key,
                config.her_relabel_prob,
                env.goal_conditioned_reward,
                env.with_goal,
            )
        else:
            batch = as_batch(segments)
        # The buffer holds raw eq. 1 observations; the networks see them divided by the scale.
        return batch._replace(obs=batch.obs / obs_scale, next_obs=batch.next_obs / obs_scale)

    def updates(learner: LearnerState, buffer_state, key: jax.Array):
        def one(learner, update_key):
            batch_key, learn_key = jax.random.split(update_key)
            return actor_critic.update(learner, sample_batch(buffer_state, batch_key), learn_key)

        return jax.lax.scan(one, learner, jax.random.split(key, config.updates_per_iteration))

    def skipped_updates(learner: LearnerState):
        """The learner unchanged and zero metrics shaped like `updates`'s, before learning starts."""
        shapes = jax.eval_shape(updates, learner, buffer.init(dummy), jax.random.PRNGKey(0))[1]
        return learner, jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)

    def budget_spent(carry: TrainCarry) -> jax.Array:
        """The fraction of the training budget (transitions, else episodes) spent, in [0, 1]."""
        if config.total_env_steps:
            spent = carry.vector_steps.astype(jnp.float32) * num_envs / config.total_env_steps
        else:
            spent = carry.episodes.astype(jnp.float32) / config.total_episodes
        return jnp.clip(spent, 0.0, 1.0)

    def with_scheduled_actor_lr(learner: LearnerState, spent: jax.Array) -> LearnerState:
        """The learner whose actor_lr is the config's times the linear schedule at `spent` (from
        1 to agent.actor_lr_final_fraction; exactly 1 throughout for the default fraction 1)."""
        hp = learner.hparams
        scale = 1.0 - (1.0 - hp.actor_lr_final_fraction) * spent
        return learner.replace(hparams=hp.replace(actor_lr=hp.actor_lr * scale))

    def iteration(carry: TrainCarry) -> tuple[TrainCarry, dict]:
        carry, (stored, stats) = jax.lax.scan(env_step, carry, None, length=steps)
        # stored is [steps, num_envs, ...]; flashbax wants [num_envs, steps, ...].
        stored = jax.tree_util.tree_map(lambda x: jnp.swapaxes(x, 0, 1), stored)
        buffer_state = buffer.add(carry.buffer, stored)
        key, update_key = jax.random.split(carry.key)
        ready = buffer.can_sample(buffer_state) & (
            carry.vector_steps * num_envs >= config.learning_starts
        )
        if config.updates_per_iteration > 0:
            scheduled = with_scheduled_actor_lr(carry.learner, budget_spent(carry))
            learner, update_metrics = jax.lax.cond(
                ready,
                lambda: updates(scheduled, buffer_state, update_key),
                lambda: skipped_updates(scheduled),
            )
            # The carry keeps the config's hyperparameters; the schedule is applied each time.
            learner = learner.replace(hparams=carry.learner.hparams)
            update_metrics = jax.tree_util.tree_map(jnp.mean, update_metrics)
        else:
            learner, update_metrics = carry.learner, {}
        carry = carry.replace(learner=learner, buffer=buffer_state, key=key)
        metrics = {name: jnp.sum(value) for name, value in stats.items()}
        metrics.update(update_metrics, updating=ready.astype(jnp.float32))
        return carry, metrics

    def run_iterations(carry: TrainCarry, num_iterations) -> tuple[TrainCarry, dict]:
        """`num_iterations` (traced: one program for any count) iterations; their metrics summed
        (an update metric's sum / the `updating` sum is its mean over the updating iterations)."""
        shapes = jax.eval_shape(iteration, carry)[1]
        totals = jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, jnp.float32), shapes)

        def body(_, state):
            carry, totals = state
            carry, metrics = iteration(carry)
            return carry, jax.tree_util.tree_map(
                lambda t, m: t + m.astype(jnp.float32), totals, metrics
            )

        return jax.lax.fori_loop(0, num_iterations, body, (carry, totals))

    def evaluate_episodes(actor_params, key: jax.Array) -> dict:
        """Frozen policy, no noise, `eval_episodes` fresh episodes (section 3.4): per episode its
        success, return, battery used and goal ([N], [N, 3] for the goal)."""
        reset_key, act_key = jax.random.split(key)
        states = jax.vmap(env.reset)(jax.random.split(reset_key, config.eval_grid.episodes))
        # The evaluation layer's until-done rollout: the one call of it in training.
        episodes = run_episodes_until_done(
            env, agent_controller, actor_params, states, act_key, config.env.max_episode_steps
        )
        return dict(
            success=episodes.success.astype(jnp.float32),
            episode_return=episodes.episode_return,
            battery_used=episodes.battery_used,
            goal=states.pipeline_state.goal,
        )

    def evaluate(actor_params, key: jax.Array) -> dict:
        """The means of `evaluate_episodes` (battery: over the episodes that reached the goal)."""
        episodes = evaluate_episodes(actor_params, key)
        success = episodes["success"]
        return dict(
            eval_return=jnp.mean(episodes["episode_return"]),
            eval_success=jnp.mean(success),
            eval_battery=jnp.sum(episodes["battery_used"] * success)
            / jnp.maximum(jnp.sum(success), 1.0),
        )

    return TrainFns(
        env=env,
        init=init,
        iteration=iteration,
        run_iterations=run_iterations,
        evaluate=evaluate,
        evaluate_episodes=evaluate_episodes,
        sample_batch=sample_batch,
        transitions_per_iteration=num_envs * steps,
    )


def budget_iterations(config: RunConfig, transitions_per_iteration: int) -> int:
    """Iterations implied by the transition budget (0 when the budget is in episodes)."""
    if config.total_env_steps == 0:
        return 0
    return max(1, math.ceil(config.total_env_steps / transitions_per_iteration))


def expected_episode_steps(env: EnvConfig) -> int:
    """Control steps of a typical episode of `env`: the straight-line flight from the start to the
    farthest goal (for uniform goals, the farthest corner of their region) at the velocity limit
    (each axis at most its limit), capped by the time limit. Goal A: 10 s, 40 steps."""
    if env.goal_sampling == "uniform":
        low, high = env.goal_region_low, env.goal_region_high
        goals = [
            (x, y, z)
            for x in (low[0], high[0])
            for y in (low[1], high[1])
            for z in (low[2], high[2])
        ]
    else:
        goals = list(env.goals)
    flight_s = max(
        max(abs(g - s) / v for g, s, v in zip(goal, env.start, env.velocity_limit))
        for goal in goals
    )
    return max(1, min(env.max_episode_steps, math.ceil(flight_s / env.control_period)))


def eval_interval_iterations(config: RunConfig, transitions_per_iteration: int) -> int:
    """Iterations between periodic evaluations: `eval_every_episodes` episodes of
    `expected_episode_steps` control steps each (one grid for both drivers)."""
    episode_transitions = config.eval_grid.every_episodes * expected_episode_steps(config.env)
    return max(1, round(episode_transitions / transitions_per_iteration))


def in_graph_schedule(config: RunConfig, transitions_per_iteration: int) -> tuple[int, int]:
    """(iterations between evaluations, number of evaluations) of `make_train`: it runs
    interval * num_evals iterations, the transition budget rounded down to whole blocks."""
    total = budget_iterations(config, transitions_per_iteration)
    interval = eval_interval_iterations(config, transitions_per_iteration)
    return interval, max(1, total // interval)


def split_seed_key(key: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(init key, periodic-eval key) of a seed's key: one derivation for the Python loop of
    `train` and for `make_train`, so seed s is the same learner whether trained alone or vmapped."""
    init_key, eval_key = jax.random.split(key)
    return init_key, eval_key


def make_train(
    config: RunConfig, progress: Callable[[Any, Any], None] | None = None
) -> Callable[..., dict]:
    """`train(key, hparams=None)`: the whole run in-graph (periodic evaluation keeps the best
    actor), for `jax.jit(jax.vmap(make_train(config)))(keys)` over seeds (purejaxrl's pattern) or
    `jax.jit(jax.vmap(train))(keys, hparams_batch)` over traced hyperparameters (`Hyperparams`,
    one value per seed; None: the config's values).

    `progress(transitions, eval_success)`, if given, is called from the device after every
    periodic evaluation (jax.debug.callback: under vmap once per seed or once with all seeds'
    values); it may only observe (a progress bar), never feed anything back."""
    fns = make_train_fns(config)
    if config.total_env_steps == 0:
        raise ValueError("make_train needs a transition budget (total_env_steps > 0)")
    interval, num_evals = in_graph_schedule(config, fns.transitions_per_iteration)

    def train(key: jax.Array, hparams: Hyperparams | None = None) -> dict:
        init_key, eval_key = split_seed_key(key)
        carry = fns.init(init_key, hparams)
        best_summary = {name: jnp.asarray(value) for name, value in NO_EVALUATION.items()}
        best = (carry.learner.actor_params, best_summary)

        def block(state, _):
            carry, (best_params, best_summary) = state
            carry, _ = fns.run_iterations(carry, interval)
            summary = fns.evaluate(carry.learner.actor_params, eval_key)
            better = improves(config.best_actor_by, summary, best_summary)
            best_params, best_summary = jax.tree_util.tree_map(
                lambda new, old: jnp.where(better, new, old),
                (carry.learner.actor_params, {name: summary[name] for name in best_summary}),
                (best_params, best_summary),
            )
            curve = dict(
                summary, episodes=carry.episodes, transitions=carry.vector_steps * config.num_envs
            )
            if progress is not None:
                jax.debug.callback(progress, curve["transitions"], summary["eval_success"])
            return (carry, (best_params, best_summary)), curve

        (carry, (best_params, best_summary)), curve = jax.lax.scan(
            block, (carry, best), None, length=num_evals
        )
        return dict(
            best_actor_params=best_params,
            best_eval_return=best_summary["eval_return"],
            best_eval_success=best_summary["eval_success"],
            best_eval_battery=best_summary["eval_battery"],
            final_actor_params=carry.learner.actor_params,
            final_critic_params=carry.learner.critic_params,
            curve=curve,
            episodes=carry.episodes,
            successes=carry.successes,
        )

    return train
