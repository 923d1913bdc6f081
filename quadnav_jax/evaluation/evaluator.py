"""The evaluator: every controller on the same episodes, in one jitted program and one rollout
of all their episodes (`evaluate_controllers`), and that program compiled ahead of its call
(`compile_evaluation_ahead`: training compiles its final comparison while it trains).
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from quadnav_jax.control.base import Controller
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.evaluation.late_job import LateJob
from quadnav_jax.evaluation.rollout import Rollout, episode_keys, rollout

# What the evaluator records: its trajectories.npz holds these fields.
EVALUATION_RECORD = (
    "position",
    "battery",
    "commanded_velocity",
    "end_of_step_velocity",
    "mean_abs_velocity",
    "battery_drain",
    "electrical_energy",
    "reward",
    "alive",
)


@struct.dataclass
class EpisodeBatch:
    """Per-episode outcomes and per-step trajectories of one controller ([N] and [N, T, ...])."""

    success: jnp.ndarray  # [N] bool
    battery_used: jnp.ndarray  # [N] sum of eq. 3 drains
    length: jnp.ndarray  # [N] control steps until the episode ended
    episode_return: jnp.ndarray  # [N] sum of eq. 4 rewards
    termination: jnp.ndarray  # [N] int reason (TERMINATION_NAMES)
    final_distance: jnp.ndarray  # [N] distance to goal at the end
    goal: jnp.ndarray  # [N, 3]
    position: jnp.ndarray  # [N, T + 1, 3] start plus one row per control step
    commanded_velocity: jnp.ndarray  # [N, T, 3] the action (eq. 2) in m/s
    end_of_step_velocity: jnp.ndarray  # [N, T, 3] the vehicle's velocity at the end of each step
    mean_abs_velocity: jnp.ndarray  # [N, T, 3] substep mean of |v|: eq. 3's input when "measured"
    battery_drain: jnp.ndarray  # [N, T] eq. 3, 0 after the end
    electrical_energy: jnp.ndarray  # [N, T] J drawn (rotor_power; NaN under eq. 3), 0 after the end
    reward: jnp.ndarray  # [N, T] eq. 4, 0 after the end
    battery: jnp.ndarray  # [N, T + 1]
    alive: jnp.ndarray  # [N, T] 1 while the step belonged to the episode


def episode_batch(result: Rollout) -> EpisodeBatch:
    """What the evaluator keeps of a rollout recorded with EVALUATION_RECORD."""
    records = result.records
    return EpisodeBatch(
        success=result.success,
        battery_used=result.battery_used,
        length=result.length,
        episode_return=result.episode_return,
        termination=result.termination,
        final_distance=result.final_distance,
        goal=result.goal,
        **{f: records[f] for f in EVALUATION_RECORD},
    )


def one_controller_per_row(controllers: Sequence[Controller]) -> Controller:
    """One controller for a batch whose rows belong to different controllers: its state is (the
    row's controller index, every controller's state), and its params every controller's params.
    Every controller acts on every row and the row keeps the action and state of its own, which
    costs little beside the physics step and gives one env step to compile instead of one per
    controller. Its `init_state` is not defined (the caller knows each row's index)."""

    def init_state(obs):
        raise NotImplementedError("give rollout(controller_state=(index, states)) instead")

    def act(params, obs, state, key):
        index, states = state
        outputs = [c.act(p, obs, s, key) for c, p, s in zip(controllers, params, states)]
        action = jnp.stack([a for a, _ in outputs])[index]
        return action, (index, tuple(s for _, s in outputs))

    return Controller(params=None, init_state=init_state, act=act)


@functools.partial(jax.jit, static_argnames=("env", "controllers", "num_episodes", "num_steps"))
def evaluation_program(env, controllers, params, key, num_episodes, num_steps):
    """The jitted program behind `evaluate_controllers`: `controllers` are (name, Controller
    without params) pairs, static; `params` their parameters, traced."""
    keys = episode_keys(key, num_episodes)
    # The same reset keys for every controller: identical initial states, goals and model noise.
    states = jax.vmap(env.reset)(keys.reset)
    if len(controllers) == 1:
        [(name, controller)] = controllers
        flown = rollout(env, controller, params[0], states, keys.act, num_steps, EVALUATION_RECORD)
        return {name: episode_batch(flown)}
    # Every controller in one rollout of C x N rows (row c N + n: controller c, episode n): the
    # env step is traced and compiled once, not once per controller (MJX on a 2-core CPU: 12.5 s
    # of compile instead of 25.6 s for 5 controllers, benchmarks/evaluate_time.py). A row that
    # has ended is frozen, so each episode is the one it would fly alone: bit for bit with rigid
    # physics (tests/evaluation/test_one_rollout.py); MJX's kernels round differently at another
    # batch size, by float32 rounding (the benchmark prints the largest battery difference).
    count = len(controllers)
    rows = jax.tree.map(lambda x: jnp.concatenate([x] * count), states)
    index = jnp.repeat(jnp.arange(count), num_episodes)
    controller_states = tuple(jax.vmap(c.init_state)(rows.obs) for _, c in controllers)
    flown = rollout(
        env,
        one_controller_per_row([c for _, c in controllers]),
        tuple(params),
        rows,
        jnp.concatenate([keys.act] * count),
        num_steps,
        EVALUATION_RECORD,
        controller_state=(index, controller_states),
    )
    batch = episode_batch(flown)
    return {
        name: jax.tree.map(lambda x, c=c: x[c * num_episodes : (c + 1) * num_episodes], batch)
        for c, (name, _) in enumerate(controllers)
    }


def program_arguments(
    controllers: Mapping[str, Controller],
) -> tuple[tuple[tuple[str, Controller], ...], tuple[Any, ...]]:
    """`evaluation_program`'s static controllers and traced parameters: functions are static
    (hashed by identity), parameters traced, so new weights never retrace."""
    static = tuple((name, c._replace(params=None)) for name, c in controllers.items())
    return static, tuple(c.params for c in controllers.values())


def _signature(static, params, key, num_episodes: int, num_steps: int) -> tuple:
    """What an executable of `evaluation_program` is specific to: the static arguments and the
    structure, shapes and dtypes of the traced ones (not their values, nor where they live)."""
    leaves, structure = jax.tree.flatten((params, key))
    avals = tuple(
        (tuple(np.shape(x)), np.dtype(getattr(x, "dtype", None) or np.result_type(x)))
        for x in leaves
    )
    return static, structure, avals, num_episodes, num_steps


class AheadCompile(LateJob):
    """An evaluation's compile reserved by `compile_evaluation_ahead`, for a worker thread:
    `result()` is its executable; `served` counts the evaluations that executable ran."""

    def __init__(self, env: QuadNavEnv, static, params, key, num_episodes: int, num_steps: int):
        arguments = (env, static, params, key, num_episodes, num_steps)
        super().__init__(
            lambda: evaluation_program.lower(*arguments).compile(),
            "compiling the evaluation ahead",
        )
        self.served = 0


# Evaluations compiled ahead of their first call, by env and `_signature`. Weak keys: a
# discarded env frees them.
_AHEAD: weakref.WeakKeyDictionary[QuadNavEnv, dict[tuple, AheadCompile]] = (
    weakref.WeakKeyDictionary()
)


def compile_evaluation_ahead(
    env: QuadNavEnv,
    controllers: Mapping[str, Controller],
    key: jax.Array,
    num_episodes: int = 100,
    num_steps: int | None = None,
) -> AheadCompile:
    """Reserve the program of a later `evaluate_controllers(env, controllers', key,
    num_episodes, num_steps)` and return the job that compiles it, for a thread to run while
    other work goes on (training compiles its final comparison this way). `controllers`' params
    may be `jax.ShapeDtypeStruct`s: only their shapes and dtypes count, and `controllers'` must
    have the same functions (the registry gives every controller built for one env the same).

    The later call runs the job's executable, waits for it if the job is compiling, and
    compiles its own if the job has not started (it is then cancelled) or failed (with a
    warning). The executable is XLA's compile of the very program `jax.jit` would compile, so
    its results are a jitted call's; it is kept here rather than in jit's cache because jit
    also keys its cache on where arguments live (a restored checkpoint's arrays are committed
    to a device, a freshly built one's are not), and the AOT compile would not be found there."""
    num_steps = num_steps or env.config.max_episode_steps
    static, params = program_arguments(controllers)
    job = AheadCompile(env, static, params, key, num_episodes, num_steps)
    _AHEAD.setdefault(env, {})[_signature(static, params, key, num_episodes, num_steps)] = job
    return job


def evaluate_controllers(
    env: QuadNavEnv,
    controllers: Mapping[str, Controller],
    key: jax.Array,
    num_episodes: int = 100,
    num_steps: int | None = None,
) -> dict[str, EpisodeBatch]:
    """Run `num_episodes` episodes of every controller on the same episodes, in one jitted call
    and one rollout of all of them (compiled ahead where `compile_evaluation_ahead` reserved it)."""
    if num_episodes <= 0:
        raise ValueError(f"num_episodes={num_episodes} must be positive")
    num_steps = num_steps or env.config.max_episode_steps
    static, params = program_arguments(controllers)
    ahead = _AHEAD.get(env, {}).get(_signature(static, params, key, num_episodes, num_steps))
    executable = ahead.result() if ahead is not None else None
    if executable is not None:
        ahead.served += 1
        return executable(params, key)
    return evaluation_program(env, static, params, key, num_episodes, num_steps)
