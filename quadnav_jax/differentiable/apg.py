"""Analytic policy gradients (beyond the paper): the TD3 actor trained by backpropagating the cost
through the simulator, a third learner beside DDPG and TD3.

The actor is the same flax `Actor` as the run config's TD3 actor (layer sizes
`agent.actor_hidden_sizes`, observation divided by the env's `observation_scale`, tanh output), so
a run directory written here is loaded by `load_policy` and flown as controller `agent`.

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

Gradients go through `flight_env` (rigid backend by default: contact-free in the air and cheap on
CPU; `apg.gradient_physics=mjx` uses the contact-free MJX model). Periodic and final evaluations
fly the real env of the run config (MJX with contacts by default, terminations and all). Every
setting is a key `apg.*` of the run config; `out` (required) is the run directory:

    python -m quadnav_jax.differentiable.apg experiment=goalA out=/tmp/apg_goalA apg.iterations=400

Prints the time to solve (process start to the first evaluation with at least `solved_success`
success on `apg.eval_episodes` held-out real-env episodes), success and battery, then compares the
best actor (`agent`) and the actor at the end of training (`agent_final`, the last evaluation's)
with pid1, pid2 and straight_line on identical episodes (final_eval.json in the run dir).
"""

from __future__ import annotations

import time

PROCESS_START = time.perf_counter()  # before the heavy imports: time-to-solve counts them

import dataclasses  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, NamedTuple

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

from quadnav_jax.agents.networks import Actor  # noqa: E402
from quadnav_jax.agents.policy import make_policy_controller  # noqa: E402
from quadnav_jax.cli import check_output_paths, parse_command_line, run_main  # noqa: E402
from quadnav_jax.config import APGConfig, ConfigError, EnvConfig, RunConfig, replace, to_dict  # noqa: E402
from quadnav_jax.control.base import Controller  # noqa: E402
from quadnav_jax.controller_registry import AGENT_FINAL  # noqa: E402
from quadnav_jax.differentiable.flight import batched_reset, flight_env  # noqa: E402
from quadnav_jax.differentiable.rollout import RolloutCostConfig, batched_rollout  # noqa: E402
from quadnav_jax.envs.quadnav_env import QuadNavEnv  # noqa: E402
from quadnav_jax.evaluation.rollout import evaluate_controllers  # noqa: E402
from quadnav_jax.physics.model import check_env_model
from quadnav_jax.runtime import configure_xla  # noqa: E402

# training: the run directory must be the one load_policy reads (config.json, checkpoints/best
# and checkpoints/final), and its writers live in training.checkpoint.
from quadnav_jax.training.checkpoint import save_best, save_final, save_run_config  # noqa: E402

PROG = "quadnav_jax.differentiable.apg"
KEYS = ("apg", "out", "seed", "eval_seed", "solved_success")
"""The config keys this tool reads (besides the experiment's env and agent.actor_hidden_sizes)."""
FINAL_CONTROLLERS = ("pid1", "pid2", "straight_line", "agent", AGENT_FINAL)
"""Controllers of the final evaluation, on identical episodes (`agent`: the best actor,
`agent_final`: the actor at the end of training)."""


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


def evaluate_actor(
    env: QuadNavEnv, agent_config: EnvConfig, actor_params: Any, key: jax.Array, num_episodes: int
) -> dict[str, float]:
    """Success rate and battery of the deterministic actor on `num_episodes` episodes of `env`
    (the real env: contacts and every termination)."""
    controller = make_policy_controller(actor_params, agent_config, env)
    episodes = jax.device_get(
        evaluate_controllers(env, {"agent": controller}, key, num_episodes)["agent"]
    )
    success = np.asarray(episodes.success)
    battery = np.asarray(episodes.battery_used)
    return {
        "success_rate": float(success.mean()),
        "battery_used_mean": float(battery.mean()),
        "battery_used_successful_mean": float(battery[success].mean()) if success.any() else None,
        "episode_return_mean": float(np.asarray(episodes.episode_return).mean()),
    }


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


def apg_run_config(run_config: RunConfig, out: Path) -> RunConfig:
    """The RunConfig written beside the actor: the composed one, run_dir set. Its agent section
    (TD3 actor sizes) is what `load_policy` rebuilds the actor from; the env is the real one."""
    return dataclasses.replace(run_config, run_dir=str(out), agent_run=str(out))


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command line: train, evaluate periodically in the real env, save, final comparison."""
    argv = list(sys.argv[1:] if argv is None else argv)
    run_config = parse_command_line(argv, PROG, __doc__, KEYS)
    configure_xla()  # before the backend starts: XLA reads its flags then
    # Entry-point layer: the final comparison is evaluate's own (its table and final_eval.json).
    from quadnav_jax.evaluate import evaluate_run_config, format_table

    if not run_config.out:
        raise ConfigError(
            f"{PROG} needs out=DIR: the run directory (config.json, checkpoints/best and "
            "checkpoints/final, apg.json)"
        )
    out = Path(run_config.out)
    check_output_paths(run_config, folders={"out": out})
    check_env_model(run_config.env)
    apg = run_config.apg
    run_config = apg_run_config(run_config, out)
    save_run_config(out, run_config)
    real_env = QuadNavEnv(run_config.env)
    # Held-out episodes: never the training resets, and not the final evaluation's either.
    held_out = jax.random.PRNGKey(run_config.eval_seed + 1)
    evaluations: list[dict[str, Any]] = []
    best: dict[str, Any] = {}
    solved: dict[str, Any] = {}

    def on_evaluation(iteration: int, actor_params: Any, row: dict) -> bool:
        summary = evaluate_actor(
            real_env, run_config.env, actor_params, held_out, apg.eval_episodes
        )
        wall = time.perf_counter() - PROCESS_START
        record = {
            "iteration": iteration,
            "transitions": row["transitions"],
            "wall_seconds": wall,
            **summary,
        }
        evaluations.append(record)
        battery = summary["battery_used_successful_mean"]
        print(
            f"eval @ iter {iteration:4d} ({row['transitions']} transitions, {wall:6.1f} s): "
            f"success {summary['success_rate']:.2f}, battery (successes) "
            f"{battery if battery is not None else float('nan'):.1f}, cost {row['cost']:.2f}",
            flush=True,
        )
        score = (summary["success_rate"], -(battery if battery is not None else np.inf))
        if not best or score > best["score"]:
            best.update(score=score, record=record)
            save_best(out, iteration, actor_params, {**record, "learner": "apg"})
        if not solved and summary["success_rate"] >= run_config.solved_success:
            solved.update(record)
            print(
                f"SOLVED: time-to-solve {wall:.1f} s (process start to first eval with >= "
                f"{run_config.solved_success:.0%} success), {row['transitions']} transitions",
                flush=True,
            )
            return apg.stop_on_solve
        over_time = apg.max_seconds and time.perf_counter() - PROCESS_START > apg.max_seconds
        return bool(over_time)

    final_params, history = train_apg(
        run_config,
        jax.random.PRNGKey(run_config.seed),
        on_evaluation,
        log_every=max(1, apg.eval_every // 5),
    )
    # Training stops right after an evaluation (the last iteration's, or one that asked to
    # stop), so the final actor is the one the last evaluation flew: its numbers go beside it.
    last = evaluations[-1]
    save_final(out, last["iteration"], final_params, {**last, "learner": "apg"})
    report = evaluate_run_config(
        run_config,
        controllers=list(FINAL_CONTROLLERS),
        out_dir=out,
        json_name="final_eval.json",
        env=real_env,
    )
    print(format_table(report))
    record = {
        "learner": "apg",
        "command": " ".join([f"python -m {PROG}", *argv]),
        "settings": to_dict(apg),
        "time_to_solve_seconds": solved.get("wall_seconds"),
        "transitions_to_solve": solved.get("transitions"),
        "best": best.get("record"),
        "final": last,
        "evaluations": evaluations,
        "history": history,
        "total_seconds": time.perf_counter() - PROCESS_START,
    }
    (out / "apg.json").write_text(json.dumps(record, indent=1))
    if solved:
        print(f"time-to-solve {solved['wall_seconds']:.1f} s, {solved['transitions']} transitions")
    else:
        print("not solved within the budget")
    print(
        f"wrote {out}/config.json, checkpoints/best, checkpoints/final, apg.json, final_eval.json"
    )
    return record


if __name__ == "__main__":
    run_main(main)
