"""The analytic-policy-gradient learner of `differentiable.apg`: the TD3 actor trained by
backpropagating a cost through the differentiable flight model.

Objective: minus a return-like quantity of eq. 4, per control step
    c_t = alive_t * (drain_t + progress_cost * (d_t - d_{t-1})),
the battery drain of eq. 3 plus a charge per metre of distance to the goal gained (negative when
approaching), where `alive_t` is the smooth not-yet-arrived weight of `rollout.py` (arriving stops
all cost, so arriving early is cheap). Summed over an episode this is battery used
+ progress_cost * (distance left - distance at the start): `rollout.py`'s cost up to a constant.
The per-step form keeps every term local in time, which is what truncation needs.

Gradient truncation: `num_envs` noisy episodes are flown in segments of `horizon` control steps.
Each iteration backpropagates through one segment only and continues from the states the current
policy reached (the segment's start state is data, not a function of the parameters; inside a
segment the gradient is cut every `truncation` steps with `stop_gradient`); an episode that ended
(goal, crash, time limit, ...) or has softly arrived is reset at the segment boundary. Gradients
are clipped by global norm (`optax.clip_by_global_norm`) before Adam. The gradient-health table
(`gradient_health.py`) shows finite gradients whose norm grows with the horizon (~60 at 60-80 steps
for PID gains), so short segments (16 steps = 4 s) with clipping are the default.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from quadnav_jax.agents.networks import Actor
from quadnav_jax.agents.policy import make_policy_controller
from quadnav_jax.config import APGConfig, EnvConfig, RunConfig, replace
from quadnav_jax.control.base import Controller
from quadnav_jax.differentiable.flight import batched_reset, flight_env
from quadnav_jax.differentiable.rollout import RolloutCostConfig, batched_rollout
from quadnav_jax.envs.quadnav_env import QuadNavEnv


class APGState(NamedTuple):
    """The training carry: actor, Adam state and the episodes in flight."""

    actor_params: Any
    opt_state: Any
    env_state: Any  # brax State, batched over num_envs
    alive: jnp.ndarray  # [num_envs] smooth not-yet-arrived weight carried across segments
    key: jax.Array


def init_actor(key: jax.Array, run_config: RunConfig) -> Any:
    """Random actor params of the run config's TD3 actor architecture (what `load_policy` reads)."""
    actor = Actor(hidden_sizes=run_config.agent.actor_hidden_sizes, action_dim=3)
    return actor.init(key, jnp.zeros((1, run_config.env.observation_size), jnp.float32))


def make_optimiser(apg: APGConfig) -> optax.GradientTransformation:
    """Global-norm clipping then Adam."""
    return optax.chain(optax.clip_by_global_norm(apg.max_grad_norm), optax.adam(apg.lr))


def segment_cost(
    env: QuadNavEnv,
    controller: Controller,
    apg: APGConfig,
    params: Any,
    env_state: Any,
    alive: jnp.ndarray,
    key: jax.Array,
):
    """Cost of one episode's next `horizon` steps from `env_state` (a constant: truncation), and
    the state, alive weight and whether the env ended the episode within the segment."""
    radius = env.config.goal_radius
    truncation = apg.truncation or apg.horizon

    def body(carry, inputs):
        state, alive, ended = carry
        t, step_key = inputs
        # Every `truncation` steps the state becomes a constant: older actions get no gradient.
        cut = t % truncation == 0
        state = jax.tree_util.tree_map(
            lambda x: (
                jnp.where(cut, jax.lax.stop_gradient(x), x)
                if jnp.issubdtype(x.dtype, jnp.floating)
                else x
            ),
            state,
        )
        action, _ = controller.act(params, state.obs, (), step_key)
        previous_distance = state.pipeline_state.distance
        state = env.step(state, action)
        distance = state.info["distance"]
        cost = alive * (
            state.metrics["battery_drain"] + apg.progress_cost * (distance - previous_distance)
        )
        alive = alive * (1.0 - jax.nn.sigmoid((radius - distance) / apg.reach_temperature))
        return (state, alive, ended | (state.done > 0)), cost

    init = (jax.lax.stop_gradient(env_state), jax.lax.stop_gradient(alive), jnp.zeros((), bool))
    steps = jnp.arange(apg.horizon)
    (state, alive, ended), costs = jax.lax.scan(
        body, init, (steps, jax.random.split(key, apg.horizon))
    )
    return jnp.sum(costs), (state, alive, ended)


def make_apg_fns(env: QuadNavEnv, agent_config: EnvConfig, apg: APGConfig):
    """`(init(key, actor_params) -> APGState, step(APGState) -> (APGState, metrics))`, jitted
    (all of `apg` but the learning rate is static: a new value recompiles)."""
    controller = make_policy_controller(None, agent_config, env)
    optimiser = make_optimiser(apg)
    reset = jax.vmap(env.reset)

    def init(key: jax.Array, actor_params: Any) -> APGState:
        reset_key, key = jax.random.split(key)
        state = APGState(
            actor_params=actor_params,
            opt_state=optimiser.init(actor_params),
            env_state=reset(jax.random.split(reset_key, apg.num_envs)),
            alive=jnp.ones(apg.num_envs),
            key=key,
        )
        return jax.tree_util.tree_map(jnp.copy, state)  # distinct buffers: the step donates them

    def loss(params, env_state, alive, keys):
        costs, aux = jax.vmap(lambda s, a, k: segment_cost(env, controller, apg, params, s, a, k))(
            env_state, alive, keys
        )
        return jnp.mean(costs), aux

    def step(state: APGState) -> tuple[APGState, dict]:
        key, roll_key, reset_key = jax.random.split(state.key, 3)
        (cost, (env_state, alive, ended)), grad = jax.value_and_grad(loss, has_aux=True)(
            state.actor_params,
            state.env_state,
            state.alive,
            jax.random.split(roll_key, apg.num_envs),
        )
        grad_norm = optax.tree.norm(grad)
        finite = jnp.isfinite(grad_norm)
        updates, opt_state = optimiser.update(grad, state.opt_state, state.actor_params)
        params = optax.apply_updates(state.actor_params, updates)
        # A non-finite gradient (not expected in the flight model) skips the update.
        keep = lambda new, old: jnp.where(finite, new, old)  # noqa: E731
        params = jax.tree_util.tree_map(keep, params, state.actor_params)
        opt_state = jax.tree_util.tree_map(keep, opt_state, state.opt_state)
        # Continue from the reached states; restart episodes that ended or softly arrived.
        restart = ended | (alive < apg.reset_alive)
        fresh = reset(jax.random.split(reset_key, apg.num_envs))
        pick = lambda new, old: jnp.where(restart.reshape((-1,) + (1,) * (old.ndim - 1)), new, old)  # noqa: E731
        env_state = jax.tree_util.tree_map(pick, fresh, env_state)
        alive = jnp.where(restart, 1.0, alive)
        metrics = dict(
            cost=cost,
            grad_norm=grad_norm,
            finite=finite,
            restarts=jnp.sum(restart),
            mean_distance=jnp.mean(env_state.info["distance"]),
        )
        return APGState(params, opt_state, env_state, alive, key), metrics

    return jax.jit(init), jax.jit(step, donate_argnums=0)


def evaluate_cost(
    env: QuadNavEnv,
    agent_config: EnvConfig,
    actor_params: Any,
    key: jax.Array,
    num_episodes: int,
    num_steps: int,
    progress_cost: float,
) -> dict[str, float]:
    """Mean differentiable-rollout cost (battery until arrival + progress_cost x distance left,
    `rollout.py`) and hard metrics of the actor on `num_episodes` episodes of the flight env `env`."""
    reset_key, act_key = jax.random.split(key)
    states = batched_reset(env)(jax.random.split(reset_key, num_episodes))
    cost_config = RolloutCostConfig(miss_penalty=progress_cost, goal_radius=env.config.goal_radius)
    result = _rollout_fn(env, agent_config, num_steps)(
        actor_params, states, jax.random.split(act_key, num_episodes), cost_config
    )
    return {
        "cost": float(np.mean(result.cost)),
        "battery_used": float(np.mean(result.battery_used)),
        "success_rate": float(np.mean(result.reached)),
        "final_distance": float(np.mean(result.final_distance)),
    }


def _rollout_fn(env: QuadNavEnv, agent_config: EnvConfig, num_steps: int) -> Callable[..., Any]:
    """The jitted batched rollout of the actor, built once per (env, agent config, steps)."""
    key = (env, agent_config, num_steps)
    if key not in _ROLLOUT_CACHE:
        controller = make_policy_controller(None, agent_config, env)
        _ROLLOUT_CACHE[key] = jax.jit(
            lambda params, states, keys, cost_config: batched_rollout(
                env, controller, params, states, keys, num_steps, None, cost_config
            )
        )
    return _ROLLOUT_CACHE[key]


_ROLLOUT_CACHE: dict[Any, Callable[..., Any]] = {}


def train_apg(
    run_config: RunConfig,
    key: jax.Array | None = None,
    on_evaluation: Callable[[int, Any, dict], bool] | None = None,
    log_every: int = 0,
) -> tuple[Any, list[dict[str, Any]]]:
    """Train the run config's actor by APG (`run_config.apg`): `apg.iterations` segments of
    `apg.horizon` steps on `apg.num_envs` noisy episodes of the flight env (`apg.gradient_physics`).
    Every `apg.eval_every` iterations (and after the last) `on_evaluation(iteration, actor_params,
    history_row)` is called; it may return True to stop. `key` defaults to PRNGKey(seed).
    Returns the final actor params and one row per iteration."""
    apg, iterations = run_config.apg, run_config.apg.iterations
    key = jax.random.PRNGKey(run_config.seed) if key is None else key
    env = flight_env(replace(run_config.env, physics=apg.gradient_physics))
    init, step = make_apg_fns(env, run_config.env, apg)
    actor_key, train_key = jax.random.split(key)
    state = init(train_key, init_actor(actor_key, run_config))
    history: list[dict[str, Any]] = []
    start = time.perf_counter()
    for iteration in range(iterations):
        state, metrics = step(state)
        row = {
            "iteration": iteration,
            "transitions": (iteration + 1) * apg.horizon * apg.num_envs,
            **{k: float(v) for k, v in jax.device_get(metrics).items()},
            "seconds": time.perf_counter() - start,
        }
        history.append(row)
        if log_every and iteration % log_every == 0:
            print(
                f"iter {iteration:4d}  cost {row['cost']:8.2f}  |grad| {row['grad_norm']:8.3g}  "
                f"restarts {row['restarts']:3.0f}  mean distance {row['mean_distance']:6.2f}",
                flush=True,
            )
        last = iteration == iterations - 1
        if on_evaluation is not None and ((iteration + 1) % apg.eval_every == 0 or last):
            if on_evaluation(iteration, state.actor_params, row):
                break
    return state.actor_params, history
