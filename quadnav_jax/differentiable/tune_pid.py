"""Gradient-tuned PID (beyond the paper): the paper's position PID with gains fitted by Adam.

The objective is the differentiable rollout's cost (`rollout.py`): battery used until arrival
(eq. 3, with the smooth arrival weight) plus a penalty for not reaching the goal, averaged over a
fresh batch of noisy episodes (initial tilt, vehicle noise) every iteration. Gains stay positive by
optimising their logarithms; x and y share gains, as the paper writes them, and the integral gains
stay zero (the paper has none). Tuning runs in the contact-free flight model; the command-line
entry then evaluates the initial and the tuned gains in the real env (contacts, terminations) on
held-out episodes (those of `evaluate`: `eval_seed`, `tune_pid.eval_episodes`) and writes the gains
as the JSON the evaluator loads as controller `pid_tuned` (default results/pid_tuned_<experiment>.json):

    python -m quadnav_jax.differentiable.tune_pid experiment=goalA tune_pid.iterations=40
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from quadnav_jax.cli import check_output_paths, parse_command_line, run_main
from quadnav_jax.config import EnvConfig, RunConfig, TunePIDConfig, to_dict
from quadnav_jax.control.baselines import PID1, PID2, PIDGains, make_pid_controller, pid_gains
from quadnav_jax.differentiable.flight import batched_reset, flight_env
from quadnav_jax.differentiable.rollout import (
    RolloutCostConfig,
    RolloutResult,
    jitted_update,
    make_objective,
)
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.evaluation.evaluator import evaluate_controllers
from quadnav_jax.evaluation.io import save_json
from quadnav_jax.physics.model import check_env_model
from quadnav_jax.runtime import configure_xla

GAIN_NAMES = ("kp_xy", "kp_z", "kd_xy", "kd_z")
"""The tuned gains, in the paper's naming (section 4.3); ki stays 0."""
INITIAL_GAINS = {"pid1": PID1, "pid2": PID2}
"""The gains of `tune_pid.init` (config.PID_INIT_CHOICES)."""
PROG = "quadnav_jax.differentiable.tune_pid"
KEYS = ("tune_pid", "seed", "eval_seed", "out")
"""The config keys this tool reads (besides the experiment's env)."""


def gains_path(run_config: RunConfig) -> Path:
    """Where the tuned gains go and controller `pid_tuned` reads them: `out`, or else
    results/pid_tuned_<experiment name>.json."""
    return (
        Path(run_config.out)
        if run_config.out
        else Path("results") / f"pid_tuned_{run_config.name}.json"
    )


def tune_command(run_config: RunConfig, path: Path | str) -> str:
    """The command line that writes the tuned gains of `run_config`'s experiment to `path`."""
    return f"python -m {PROG} experiment={run_config.name} out={path}"


def gains_from_log(log_gains: jnp.ndarray) -> PIDGains:
    """PIDGains from log([kp_xy, kp_z, kd_xy, kd_z]) (always positive, zero integral gains)."""
    kp_xy, kp_z, kd_xy, kd_z = jnp.exp(log_gains)
    zero = jnp.zeros((), log_gains.dtype)
    return PIDGains(
        kp=jnp.stack([kp_xy, kp_xy, kp_z]),
        ki=jnp.stack([zero, zero, zero]),
        kd=jnp.stack([kd_xy, kd_xy, kd_z]),
    )


def log_gains(gains: Mapping[str, float]) -> jnp.ndarray:
    """log([kp_xy, kp_z, kd_xy, kd_z]) of paper-style gains (e.g. PID1); all must be positive."""
    values = [float(gains[name]) for name in GAIN_NAMES]
    if min(values) <= 0:
        raise ValueError(f"gains {dict(zip(GAIN_NAMES, values))} must all be positive")
    return jnp.log(jnp.asarray(values, jnp.float32))


def gains_dict(log_gains_: jnp.ndarray) -> dict[str, float]:
    """{kp_xy, kp_z, kd_xy, kd_z} as plain floats."""
    return {name: float(v) for name, v in zip(GAIN_NAMES, np.exp(np.asarray(log_gains_)))}


@functools.lru_cache(maxsize=8)
def pid_objective(env: QuadNavEnv, num_steps: int) -> Callable[..., Any]:
    """Jitted `(log_gains, states, keys, horizon, cost_config) -> ((mean cost, RolloutResult),
    d cost / d log_gains)`, compiled once per (env, num_steps, batch size)."""
    controller = make_pid_controller(
        gains_from_log(jnp.zeros(4)), env.velocity_limit, env.config.control_period
    )
    objective = make_objective(env, controller, num_steps, transform=gains_from_log)
    return jax.jit(jax.value_and_grad(objective, has_aux=True))


def episode_batch(env: QuadNavEnv, key: jax.Array, num_episodes: int) -> tuple[Any, jax.Array]:
    """`num_episodes` fresh initial states and per-episode keys."""
    reset_key, act_key = jax.random.split(key)
    states = batched_reset(env)(jax.random.split(reset_key, num_episodes))
    return states, jax.random.split(act_key, num_episodes)


def evaluate_log_gains(
    env: QuadNavEnv,
    log_gains_: jnp.ndarray,
    key: jax.Array,
    num_batches: int,
    batch_size: int,
    horizon: int,
    cost_config: RolloutCostConfig | None = None,
) -> dict[str, float]:
    """Mean cost and hard metrics of fixed gains over `num_batches` x `batch_size` flight-model
    episodes (the same compiled objective as the tuning, so no new compilation)."""
    objective = pid_objective(env, horizon)
    cost_config = cost_config or RolloutCostConfig(goal_radius=env.config.goal_radius)
    results = []
    for batch_key in jax.random.split(key, num_batches):
        states, keys = episode_batch(env, batch_key, batch_size)
        (_, result), _ = objective(log_gains_, states, keys, horizon, cost_config)
        results.append(result)
    result = jax.tree_util.tree_map(lambda *x: np.concatenate(x), *results)
    return summarise(result)


def summarise(result: RolloutResult) -> dict[str, float]:
    """Batch means of a RolloutResult's scalar metrics."""
    return {
        "cost": float(np.mean(result.cost)),
        "battery_used": float(np.mean(result.battery_used)),
        "success_rate": float(np.mean(result.reached)),
        "steps_to_goal": float(np.mean(result.steps_to_goal)),
        "final_distance": float(np.mean(result.final_distance)),
    }


def tune_pid_gains(
    env_config: EnvConfig, settings: TunePIDConfig, key: jax.Array, log_every: int = 0
) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """Adam on log-gains, from the gains `settings.init`, against battery used + miss penalty over
    `settings.episodes` noisy episodes of `settings.horizon` control steps (new episodes every
    iteration). Returns the final gains ({kp_xy, kp_z, kd_xy, kd_z}) and one row per iteration."""
    env = flight_env(env_config)
    objective = pid_objective(env, settings.horizon)
    cost_config = RolloutCostConfig(
        miss_penalty=settings.miss_penalty, goal_radius=env_config.goal_radius
    )
    theta = log_gains(INITIAL_GAINS[settings.init])
    # A non-finite gradient (it should not happen in the flight model) skips the step.
    optimiser = optax.apply_if_finite(optax.adam(settings.lr), max_consecutive_errors=5)
    opt_state = optimiser.init(theta)
    apply_update = jitted_update(optimiser)
    history = []
    for iteration in range(settings.iterations):
        key, batch_key = jax.random.split(key)
        states, keys = episode_batch(env, batch_key, settings.episodes)
        (cost, result), grad = objective(theta, states, keys, settings.horizon, cost_config)
        row = {
            "iteration": iteration,
            **summarise(result),
            "grad_norm": float(optax.tree.norm(grad)),
            **gains_dict(theta),
        }
        history.append(row)
        if log_every and iteration % log_every == 0:
            print(
                "  ".join(
                    f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()
                ),
                flush=True,
            )
        theta, opt_state = apply_update(grad, opt_state, theta)
    return gains_dict(theta), history


def gains_json(gains: Mapping[str, float]) -> dict[str, list[float]]:
    """The evaluator's format: kp, ki, kd, each [x, y, z]."""
    pid = pid_gains(**gains)
    return {name: [float(v) for v in np.asarray(getattr(pid, name))] for name in ("kp", "ki", "kd")}


def _evaluate_real(
    env_config: EnvConfig,
    named_gains: Mapping[str, Mapping[str, float]],
    key: jax.Array,
    num_episodes: int,
) -> dict[str, dict[str, float]]:
    """Success rate and battery of each gain set in the real env (contacts, terminations)."""
    env = QuadNavEnv(env_config)
    controllers = {
        name: make_pid_controller(pid_gains(**gains), env.velocity_limit, env_config.control_period)
        for name, gains in named_gains.items()
    }
    results = evaluate_controllers(env, controllers, key, num_episodes=num_episodes)
    table = {}
    for name, episodes in results.items():
        success = np.asarray(episodes.success)
        battery = np.asarray(episodes.battery_used)
        table[name] = {
            "success_rate": float(success.mean()),
            "battery_used_mean": float(battery.mean()),
            "battery_used_successful_mean": float(battery[success].mean())
            if success.any()
            else None,
            "length_mean": float(np.asarray(episodes.length).mean()),
        }
    return table


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Command-line entry: tune, evaluate initial vs tuned gains in the real env, write JSON."""
    config = parse_command_line(argv, PROG, __doc__, KEYS)
    check_output_paths(config, files={"out": gains_path(config)})
    check_env_model(config.env)  # the MJCF and the control period, before anything compiles
    configure_xla()  # before the backend starts: XLA reads its flags then
    settings = config.tune_pid
    out = gains_path(config)
    init = INITIAL_GAINS[settings.init]
    tune_key = jax.random.split(jax.random.PRNGKey(config.seed))[0]
    start = time.perf_counter()
    gains, history = tune_pid_gains(
        config.env, settings, tune_key, log_every=max(1, settings.iterations // 10)
    )
    tuning_seconds = time.perf_counter() - start
    evaluation = _evaluate_real(
        config.env,
        {settings.init: init, "pid_tuned": gains},
        jax.random.PRNGKey(config.eval_seed),
        settings.eval_episodes,
    )
    print(
        f"tuned in {tuning_seconds:.1f} s: " + ", ".join(f"{k}={v:.4f}" for k, v in gains.items())
    )
    print(
        f"{'controller':<12}{'success':>9}{'battery (all)':>15}{'battery (succ.)':>17}{'steps':>8}"
    )
    for name, row in evaluation.items():
        successful = row["battery_used_successful_mean"]
        print(
            f"{name:<12}{row['success_rate']:>9.2f}{row['battery_used_mean']:>15.2f}"
            f"{(successful if successful is not None else float('nan')):>17.2f}{row['length_mean']:>8.1f}"
        )
    record = {
        **gains_json(gains),
        "gains": gains,
        "experiment": config.name,
        "goals": [list(goal) for goal in config.env.goals],
        "init": {"name": settings.init, **init},
        "settings": {**to_dict(settings), "seed": config.seed, "eval_seed": config.eval_seed},
        "tuning_seconds": tuning_seconds,
        "evaluation": evaluation,
        "history": history,
    }
    save_json(out, record)
    print(f"wrote {out}")
    return record


if __name__ == "__main__":
    run_main(main)
