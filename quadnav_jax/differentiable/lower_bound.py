"""Battery lower bound (beyond the paper): the least battery an open-loop plan needs to a goal.

From the nominal start (no noise) an open-loop sequence of velocity commands, `tanh(raw[t])`
(eq. 2), is optimised by Adam with gradients through the rollout (`rollout.py`): soft battery used
until arrival (eq. 3) plus a reach penalty on the distance left at the horizon. Arrival is asked
within `goal_radius - margin`, and the width of the smooth arrival is annealed, so that the plan
also arrives by the hard 0.5 m rule. The plan starts as the straight line at the velocity limit,
the analytic reference of docs/task.md, "Baselines" (139.5 for goal A, 122.8 for goal B at 0.25 s
and 1 m/s).
The best plan is replayed in the real env (contacts, terminations) next to the straight_line
controller; its battery there is the number reported. The experiment must have one fixed goal;
the JSON goes to `out`, by default results/lower_bound_<experiment>.json (controller `lower_bound`):

    python -m quadnav_jax.differentiable.lower_bound experiment=goalA lower_bound.iterations=300
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from quadnav_jax.cli import check_output_paths, parse_command_line, run_main
from quadnav_jax.config import ConfigError, EnvConfig, LowerBoundConfig, RunConfig, to_dict
from quadnav_jax.control.baselines import make_straight_line_controller
from quadnav_jax.differentiable.flight import batched_reset, flight_env, nominal_config, single_goal
from quadnav_jax.differentiable.rollout import (
    OpenLoopPlan,
    RolloutCostConfig,
    jitted_update,
    make_objective,
    make_open_loop_controller,
)
from quadnav_jax.envs.battery import battery_drain
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.envs.terminations import RUNNING, SUCCESS, TERMINATION_NAMES
from quadnav_jax.evaluation.evaluator import evaluate_controllers
from quadnav_jax.evaluation.io import save_json
from quadnav_jax.physics.model import check_env_model
from quadnav_jax.runtime import configure_xla

PROG = "quadnav_jax.differentiable.lower_bound"
KEYS = ("lower_bound", "out")
"""The config keys this tool reads (besides the experiment's env)."""


def plan_path(run_config: RunConfig) -> Path:
    """Where the plan goes and controller `lower_bound` reads it: `out`, or else
    results/lower_bound_<experiment name>.json."""
    return (
        Path(run_config.out)
        if run_config.out
        else Path("results") / f"lower_bound_{run_config.name}.json"
    )


def lower_bound_command(run_config: RunConfig, path: Path | str) -> str:
    """The command line that writes the plan of `run_config`'s experiment to `path`."""
    return f"python -m {PROG} experiment={run_config.name} out={path}"


def straight_line_reference(env_config: EnvConfig, goal: Any) -> float:
    """The analytic bound (docs/task.md, "Baselines"): fly start -> goal at constant velocity with the slowest-to-finish
    axis at its limit, drain eq. 3 per control step (fractional last step), no take-off or braking."""
    delta = np.abs(np.asarray(goal, float) - np.asarray(env_config.start, float))
    limit = np.asarray(env_config.velocity_limit, float)
    duration = float(np.max(delta / limit))
    steps = duration / env_config.control_period
    velocity = delta / duration
    drain = float(battery_drain(jnp.asarray(velocity), env_config.battery_exponent))
    return steps * drain


def straight_line_plan(
    env_config: EnvConfig, goal: Any, num_steps: int, scale: float = 0.95
) -> OpenLoopPlan:
    """Raw commands of the constant straight-line command (fastest axis at `scale` x its limit)."""
    direction = (np.asarray(goal, float) - np.asarray(env_config.start, float)) / np.asarray(
        env_config.velocity_limit
    )
    action = scale * direction / np.max(np.abs(direction))
    raw = np.arctanh(action)
    return OpenLoopPlan(raw_commands=jnp.asarray(np.tile(raw, (num_steps, 1)), jnp.float32))


@functools.lru_cache(maxsize=8)
def open_loop_objective(env: QuadNavEnv, num_steps: int) -> Callable[..., Any]:
    """Jitted `(plan, states, keys, horizon, cost_config) -> ((mean cost, RolloutResult), grad)`."""
    objective = make_objective(env, make_open_loop_controller(), num_steps)
    return jax.jit(jax.value_and_grad(objective, has_aux=True))


@dataclasses.dataclass(frozen=True)
class LowerBoundResult:
    """The best plan found and what it costs."""

    battery_used: float  # flight model, until arrival within goal_radius - margin
    plan: OpenLoopPlan
    position: np.ndarray  # [T + 1, 3] flight-model trajectory of the plan
    steps_to_goal: int  # until arrival within goal_radius - margin
    env_steps: int  # until the env's own ending (success within goal_radius): the replay's length
    history: list


def first_ending(terminations: np.ndarray) -> tuple[int, int]:
    """(code, control steps) of the first step whose termination code is not RUNNING in a [T]
    sequence of the flight model's codes; (RUNNING, T) if the plan never ends."""
    ended = np.flatnonzero(np.asarray(terminations) != RUNNING)
    if ended.size == 0:
        return RUNNING, len(terminations)
    return int(terminations[ended[0]]), int(ended[0]) + 1


def optimise_plan(
    env_config: EnvConfig, settings: LowerBoundConfig, log_every: int = 0
) -> LowerBoundResult:
    """The least-battery open-loop plan from the nominal start of `env_config` to its one goal,
    starting from the straight line (flight model, see `optimise_open_loop`)."""
    config = nominal_config(env_config)
    goal = single_goal(config, PROG)
    num_steps = settings.steps
    if not num_steps:  # the straight line's duration plus room for take-off and braking
        num_steps = (
            int(
                math.ceil(
                    max(
                        abs(g - s) / v for g, s, v in zip(goal, config.start, config.velocity_limit)
                    )
                    / config.control_period
                )
            )
            + 8
        )
    env = flight_env(config)
    states = batched_reset(env)(jax.random.split(jax.random.PRNGKey(0), 1))
    plan = straight_line_plan(config, goal, num_steps)
    return optimise_open_loop(env, states, plan, settings, log_every)


def optimise_open_loop(
    env: QuadNavEnv, states: Any, plan: OpenLoopPlan, settings: LowerBoundConfig, log_every: int = 0
) -> LowerBoundResult:
    """Adam on `plan` from `states` (a batch of one) against soft battery + reach penalty, arrival
    asked within `env.config.goal_radius - settings.margin`, the arrival width annealed
    geometrically from `temperature_start` to `temperature_end`. Keeps the plan with the least
    battery among those that arrive (hard) within that radius."""
    iterations, margin, miss_penalty = settings.iterations, settings.margin, settings.miss_penalty
    temperature = (settings.temperature_start, settings.temperature_end)
    if margin >= env.config.goal_radius:
        raise ConfigError(
            f"lower_bound.margin={margin} must be below env.goal_radius={env.config.goal_radius}"
        )
    num_steps = int(plan.raw_commands.shape[0])
    keys = jax.random.split(jax.random.PRNGKey(1), 1)  # unused by the open-loop controller
    objective = open_loop_objective(env, num_steps)
    optimiser = optax.apply_if_finite(optax.adam(settings.lr), max_consecutive_errors=5)
    opt_state = optimiser.init(plan)
    apply_update = jitted_update(optimiser)
    radius = env.config.goal_radius - margin
    best, history = None, []
    for iteration in range(iterations + 1):
        fraction = iteration / max(iterations, 1)
        tau = temperature[0] * (temperature[1] / temperature[0]) ** fraction
        cost_config = RolloutCostConfig(
            miss_penalty=miss_penalty, reach_temperature=tau, goal_radius=radius
        )
        (cost, result), grad = objective(plan, states, keys, num_steps, cost_config)
        battery, reached = float(result.battery_used[0]), bool(result.reached[0])
        steps_to_goal = int(result.steps_to_goal[0])
        ending, env_steps = first_ending(np.asarray(result.termination[0]))
        if ending == RUNNING:  # an env that reports no endings: the arrival is the end
            env_steps = steps_to_goal
        clean = ending in (RUNNING, SUCCESS)
        if reached and clean and (best is None or battery < best.battery_used):
            best = LowerBoundResult(
                battery_used=battery,
                plan=plan,
                position=np.asarray(result.position[0]),
                steps_to_goal=steps_to_goal,
                env_steps=env_steps,
                history=[],
            )
        row = {
            "iteration": iteration,
            "cost": float(cost),
            "battery_used": battery,
            "reached": reached,
            "steps_to_goal": steps_to_goal,
            "first_ending": TERMINATION_NAMES[ending],
            "min_distance": float(result.min_distance[0]),
            "grad_norm": float(optax.tree.norm(grad)),
            "temperature": tau,
        }
        history.append(row)
        if log_every and iteration % log_every == 0:
            print(
                "  ".join(
                    f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()
                ),
                flush=True,
            )
        if iteration < iterations:
            plan, opt_state = apply_update(grad, opt_state, plan)
    if best is None:
        raise RuntimeError(
            f"no plan of {num_steps} steps reached the goal, before any other ending of the env "
            f"(crash, unstable, out of bounds), in {iterations} iterations; "
            "raise lower_bound.miss_penalty, lower_bound.iterations or lower_bound.steps"
        )
    return dataclasses.replace(best, history=history)


def replay_in_real_env(env_config: EnvConfig, plan: OpenLoopPlan) -> dict[str, dict[str, Any]]:
    """The plan and the straight_line controller in the real env (contacts) from the nominal start."""
    config = nominal_config(env_config)
    env = QuadNavEnv(config)
    open_loop = make_open_loop_controller()._replace(params=plan)
    controllers = {
        "straight_line": make_straight_line_controller(env.velocity_limit),
        "lower_bound": open_loop,
    }
    results = evaluate_controllers(
        env,
        controllers,
        jax.random.PRNGKey(0),
        num_episodes=1,
        num_steps=int(plan.raw_commands.shape[0]),
    )
    table = {}
    for name, episode in results.items():
        length = int(episode.length[0])
        table[name] = {
            "success": bool(episode.success[0]),
            "battery_used": float(episode.battery_used[0]),
            "steps": length,
            "final_distance": float(episode.final_distance[0]),
            "termination": int(episode.termination[0]),
            "position": np.asarray(episode.position[0, : length + 1]).round(4).tolist(),
            "commanded_velocity": np.asarray(episode.commanded_velocity[0, :length])
            .round(4)
            .tolist(),
        }
    return table


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Command-line entry: optimise the plan, replay it in the real env, write JSON."""
    config = parse_command_line(argv, PROG, __doc__, KEYS)
    check_output_paths(config, files={"out": plan_path(config)})
    check_env_model(config.env)  # the MJCF and the control period, before anything compiles
    configure_xla()  # before the backend starts: XLA reads its flags then
    settings, env_config = config.lower_bound, config.env
    goal = single_goal(env_config, PROG)
    out = plan_path(config)
    start = time.perf_counter()
    best = optimise_plan(env_config, settings, log_every=max(1, settings.iterations // 10))
    seconds = time.perf_counter() - start
    real = replay_in_real_env(env_config, best.plan)
    reference = straight_line_reference(env_config, goal)
    print(
        f"optimised in {seconds:.1f} s; flight model: {best.battery_used:.2f} in {best.steps_to_goal} steps"
    )
    print(f"{'':<28}{'battery':>9}{'steps':>7}{'success':>9}")
    print(f"{'analytic straight line':<28}{reference:>9.2f}")
    for name, row in real.items():
        print(
            f"{name + ' (real env)':<28}{row['battery_used']:>9.2f}{row['steps']:>7d}{str(row['success']):>9}"
        )
    record = {
        "experiment": config.name,
        "goal": list(goal),
        "lower_bound": real["lower_bound"]["battery_used"]
        if real["lower_bound"]["success"]
        else None,
        "flight_model_battery": best.battery_used,
        "analytic_straight_line": reference,
        "straight_line_controller": real["straight_line"]["battery_used"],
        "real_env": real,
        "commands": np.tanh(np.asarray(best.plan.raw_commands)).round(5).tolist(),
        "flight_model_position": best.position.round(4).tolist(),
        "settings": to_dict(settings),
        "seconds": seconds,
        "history": best.history,
    }
    save_json(out, record)
    print(f"wrote {out}")
    return record


if __name__ == "__main__":
    run_main(main)
