"""Controller registry: every controller the evaluator can compare, built by name.

`pid1`, `pid2` (section 4.3) and `straight_line` (the battery reference, docs/task.md
"Baselines") are always available; `pid_tuned` reads gains written by the differentiable tuner;
`lower_bound` replays the battery lower bound's optimised plan; `agent`, `agent_final` and
`nobattery` load trained policies from run directories (`agent_run=`, `nobattery_run=`): `agent`
and `nobattery` a run's best actor, `agent_final` its actor at the end of training.

Why this module sits at the entry-point level, not in `evaluation/`: building `agent` loads a
checkpoint (`training.checkpoint`) and building `lower_bound` needs the open-loop plan controller
of `differentiable.rollout`, so the registry depends on the two highest library layers; the entry
points that build controllers by name (evaluate, video, report) sit beside it. `evaluation/`
itself takes ready `Controller`s and imports neither.

A learned policy sees observations as its own training env produced them: per-controller
observation adapters pick the agent's features out of the evaluation env's observation (the
no-battery agent of section 4.2 observes 6 numbers, the evaluation env may give 7) and divide by
the agent's observation scale; its normalised action is re-expressed for the evaluation env's
velocity limit.
"""

from __future__ import annotations

import json
import math
import weakref
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp

from quadnav_jax.agents.policy import make_observation_adapter, make_policy_controller
from quadnav_jax.config import ConfigError, EnvConfig, RunConfig, replace, run_config_from_dict
from quadnav_jax.control.base import Controller
from quadnav_jax.control.baselines import (
    PID1,
    PID2,
    PIDGains,
    make_pid_controller,
    make_straight_line_controller,
    pid_gains,
)
from quadnav_jax.differentiable import lower_bound, tune_pid
from quadnav_jax.differentiable.rollout import OpenLoopPlan, make_open_loop_controller
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.training.checkpoint import load_policy

__all__ = [
    "AGENT_FINAL",
    "CONTROLLER_NAMES",
    "LEARNED_CONTROLLERS",
    "build_controller",
    "build_controllers",
    "check_controller_names",
    "load_pid_gains",
    "make_observation_adapter",
    "make_policy_controller",
    "pid_tuned_path",
    "policy_controller",
]

AGENT_FINAL = "agent_final"
"""The actor of `agent_run` at the end of training (`agent` is its best one)."""

LEARNED_CONTROLLERS = {
    "agent": ("agent_run", "best"),
    AGENT_FINAL: ("agent_run", "final"),
    "nobattery": ("nobattery_run", "best"),
}
"""Controllers read from a training run folder: {name: (the RunConfig key naming the folder,
the saved actor flown: 'best' or 'final', `training.checkpoint.ACTOR_FILES`)}."""

CONTROLLER_NAMES = (
    "pid1",
    "pid2",
    "straight_line",
    "pid_tuned",
    "lower_bound",
    *LEARNED_CONTROLLERS,
)
"""Every name `build_controllers` accepts."""


def pid_tuned_path(run_config: RunConfig) -> Path:
    """Default location of the tuned PID gains: results/pid_tuned_<experiment name>.json."""
    return tune_pid.gains_path(replace(run_config, out=""))


def load_pid_gains(path: str | Path, run_config: RunConfig | None = None) -> PIDGains:
    """PIDGains from a JSON file with keys kp, ki, kd, each a list of 3 numbers (x, y, z)."""
    path = Path(path)
    if not path.is_file():
        command = tune_pid.tune_command(run_config or RunConfig(), path)
        raise FileNotFoundError(
            f"controller 'pid_tuned' needs tuned gains at {path}, which does not exist; "
            f"create it with:\n  {command}"
        )
    try:
        data = json.loads(path.read_text())
        gains = {k: [float(v) for v in data[k]] for k in ("kp", "ki", "kd")}
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise ConfigError(
            f"{path}: tuned PID gains must be JSON with keys kp, ki, kd, each 3 numbers ({err!r})"
        ) from None
    for key, values in gains.items():
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise ConfigError(f"{path}: {key}={values} must be 3 finite numbers (x, y, z)")
    return PIDGains(**{k: jnp.asarray(v, jnp.float32) for k, v in gains.items()})


def load_lower_bound_plan(
    path: str | Path, env: QuadNavEnv, run_config: RunConfig | None = None
) -> Controller:
    """The battery lower bound's optimised open-loop plan (quadnav_jax.differentiable.lower_bound),
    replayed step by step whatever the observation: optimal for the nominal start only, so on
    noisy episodes it shows what the plan costs open-loop."""
    path = Path(path)
    if not path.is_file():
        command = lower_bound.lower_bound_command(run_config or RunConfig(), path)
        raise FileNotFoundError(
            f"controller 'lower_bound' needs {path}; create it with:\n  {command}"
        )
    commands = jnp.asarray(
        json.loads(path.read_text())["commands"], jnp.float32
    )  # normalised actions
    raw = jnp.arctanh(jnp.clip(commands, -1 + 1e-6, 1 - 1e-6))
    plan = make_open_loop_controller()._replace(params=OpenLoopPlan(raw_commands=raw))
    return _reuse_functions(env, ("open_loop", raw.shape), plan)


def _load_policy(run_dir: str, which: str) -> tuple[Any, RunConfig]:
    """The saved actor `which` ('best' or 'final') and its RunConfig from `run_dir`."""
    actor_params, run_config = load_policy(run_dir, which)
    if isinstance(run_config, Mapping):
        run_config = run_config_from_dict(dict(run_config))
    return actor_params, run_config


# {env: {function key: first controller built}}; weak keys: a discarded env frees its entries.
_FUNCTIONS: weakref.WeakKeyDictionary[QuadNavEnv, dict[Any, Controller]] = (
    weakref.WeakKeyDictionary()
)


def _reuse_functions(env: QuadNavEnv, key: Any, controller: Controller) -> Controller:
    """The first controller built for `env` under `key` lends its functions to later ones.

    The evaluator compiles per set of controller functions (parameters are traced), so giving
    every PID, or every agent of one architecture, the same functions lets evaluations of many
    seeds or gain sets reuse one compiled rollout instead of compiling again for each."""
    cached = _FUNCTIONS.setdefault(env, {}).setdefault(key, controller)
    return cached._replace(params=controller.params)


def _learned(name: str, run_config: RunConfig, env: QuadNavEnv) -> Controller:
    """The learned controller `name` (a key of LEARNED_CONTROLLERS) for flying `env`."""
    key, which = LEARNED_CONTROLLERS[name]
    run_dir = getattr(run_config, key)
    if not run_dir:
        raise ConfigError(f"controller '{name}' needs {key}=RUN_DIR (a training run directory)")
    if not Path(run_dir).exists():
        raise FileNotFoundError(f"controller '{name}': run directory {run_dir} does not exist")
    actor_params, agent_run_config = _load_policy(run_dir, which)
    return policy_controller(actor_params, agent_run_config.env, env)


def policy_controller(actor_params: Any, agent_config: EnvConfig, env: QuadNavEnv) -> Controller:
    """The deterministic actor `actor_params` (arrays, or `jax.ShapeDtypeStruct`s for a compile
    ahead of training's end) trained on `agent_config`, flying `env`: every actor of one
    architecture and training env gets the same functions, so one compiled evaluation serves all."""
    architecture = (
        jax.tree_util.tree_structure(actor_params),
        tuple(leaf.shape for leaf in jax.tree_util.tree_leaves(actor_params)),
    )
    controller = make_policy_controller(actor_params, agent_config, env)
    return _reuse_functions(env, ("policy", agent_config, architecture), controller)


def build_controller(
    name: str, run_config: RunConfig, env: QuadNavEnv, pid_tuned_file: str | Path | None = None
) -> Controller:
    """The controller called `name` (one of CONTROLLER_NAMES) for flying `env`."""
    cfg = env.config

    def pid(gains: PIDGains) -> Controller:
        return _reuse_functions(
            env, "pid", make_pid_controller(gains, env.velocity_limit, cfg.control_period)
        )

    if name == "pid1":
        return pid(pid_gains(**PID1))
    if name == "pid2":
        return pid(pid_gains(**PID2))
    if name == "straight_line":
        return _reuse_functions(
            env, "straight_line", make_straight_line_controller(env.velocity_limit)
        )
    if name == "pid_tuned":
        return pid(
            load_pid_gains(
                pid_tuned_file or run_config.pid_tuned_path or pid_tuned_path(run_config),
                run_config,
            )
        )
    if name == "lower_bound":
        return load_lower_bound_plan(
            lower_bound.plan_path(replace(run_config, out="")), env, run_config
        )
    if name in LEARNED_CONTROLLERS:
        return _learned(name, run_config, env)
    raise ConfigError(f"unknown controller {name!r}; valid choices: {list(CONTROLLER_NAMES)}")


def check_controller_names(names: Sequence[str]) -> list[str]:
    """`names` as a list; ConfigError on an unknown, repeated or empty choice (before any build)."""
    names = [names] if isinstance(names, str) else list(names)
    unknown = [n for n in names if n not in CONTROLLER_NAMES]
    if unknown:
        raise ConfigError(
            f"unknown controller(s) {unknown}; valid choices: {list(CONTROLLER_NAMES)}"
        )
    if not names:
        raise ConfigError(f"no controllers given; valid choices: {list(CONTROLLER_NAMES)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigError(f"controller(s) {repeated} given more than once")
    return names


def build_controllers(
    names: Sequence[str],
    run_config: RunConfig,
    env: QuadNavEnv,
    pid_tuned_file: str | Path | None = None,
) -> dict[str, Controller]:
    """{name: Controller} for `names`, in order; unknown or repeated names raise ConfigError."""
    names = check_controller_names(names)
    return {name: build_controller(name, run_config, env, pid_tuned_file) for name in names}
