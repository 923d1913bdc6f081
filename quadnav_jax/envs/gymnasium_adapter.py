"""The env for gymnasium users (Stable-Baselines3 and the like); needs the optional extra `[gym]`.

`QuadNavGymEnv` is one `gymnasium.Env`; `QuadNavVectorEnv` is a `gymnasium.vector.VectorEnv` over
the vmapped, jitted env with the project's re-drawing auto-reset in the same step
(`AutoresetMode.SAME_STEP`: where an episode ended, `obs` is the next episode's first and
`info["final_obs"]` holds the observation it ended in, flagged by `info["_final_obs"]`).
Both take and return numpy arrays. Actions are velocity commands in m/s, within
`EnvConfig.velocity_limit` (eq. 2's scaling is undone here); `terminated` is an episode end for
any reason but the time limit, which is `truncated`. `register_envs()` adds every task of the
registry to gymnasium's, as `gymnasium.make("quadnav_jax/goalA-v0", physics="rigid")` (keywords
are EnvConfig fields, except `max_episode_steps`, which `gymnasium.make` keeps for its own
TimeLimit wrapper: pass the env's own limit through `QuadNavGymEnv(name, max_episode_steps=N)`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.wrappers.training import VmapWrapper
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from quadnav_jax.config import EnvConfig
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.envs.registry import ALL_ENVS, load
from quadnav_jax.envs.terminations import RUNNING, SUCCESS, TIME_LIMIT
from quadnav_jax.envs.wrappers import AutoResetWrapper

OBSERVATION_MARGIN = 5.0
"""Metres the observation box extends beyond the arena: the step that leaves it ends outside it."""
GYMNASIUM_NAMESPACE = "quadnav_jax"
"""Namespace of the ids `register_envs` adds: quadnav_jax/<name>-v0."""
INFO_KEYS = ("termination", "battery", "battery_used", "distance")
"""Entries of the env's `State.info` passed on in each step's info dict (as numpy)."""


def observation_space(config: EnvConfig) -> spaces.Box:
    """Eq. 1's box: position and goal within the arena (plus OBSERVATION_MARGIN), battery level;
    under observation=relative also goal - position, the difference of two such boxes, and
    under observation=direction the unit vector toward the goal, within [-1, 1]."""
    w, m = config.arena_half_width, OBSERVATION_MARGIN
    corner_low, corner_high = [-w - m, -w - m, -m], [w + m, w + m, config.arena_z_max + m]
    low, high = corner_low * 2, corner_high * 2
    if config.observe_battery:
        # A terminal empty battery stops the fall one step below zero; otherwise it falls on.
        low.append(-config.battery_capacity if config.battery_terminal else -np.inf)
        high.append(config.battery_capacity)
    if config.observation == "relative":
        low += [lo - hi for lo, hi in zip(corner_low, corner_high)]
        high += [hi - lo for lo, hi in zip(corner_low, corner_high)]
    elif config.observation == "direction":
        low, high = low + [-1.0] * 3, high + [1.0] * 3
    return spaces.Box(np.asarray(low, np.float32), np.asarray(high, np.float32), dtype=np.float32)


def action_space(config: EnvConfig) -> spaces.Box:
    """Commanded [Vx, Vy, Vz] in m/s, each within its velocity limit (eq. 2)."""
    limit = np.asarray(config.velocity_limit, np.float32)
    return spaces.Box(-limit, limit, dtype=np.float32)


def _build(env: QuadNavEnv | str, overrides: dict[str, Any]) -> QuadNavEnv:
    """An env object as given, or the registry's env of that name."""
    if isinstance(env, str):
        return load(env, **overrides)
    if overrides:
        raise ValueError("overrides apply to an env name, not to a built env")
    return env


def _endings(termination: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(terminated, truncated) from the termination reason."""
    ended = termination != RUNNING
    truncated = termination == TIME_LIMIT
    return ended & ~truncated, truncated


class QuadNavGymEnv(gymnasium.Env):
    """One navigation episode at a time, through gymnasium's API."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, env: QuadNavEnv | str = "goalA", **overrides: Any):
        self.env = _build(env, overrides)
        self.observation_space = observation_space(self.env.config)
        self.action_space = action_space(self.env.config)
        self._limit = np.asarray(self.env.config.velocity_limit, np.float32)
        self._reset = jax.jit(self.env.reset)
        self._step = jax.jit(self.env.step)
        self._state = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A fresh episode drawn from a key of this env's seeded generator."""
        super().reset(seed=seed)
        key = jax.random.PRNGKey(int(self.np_random.integers(2**31)))
        self._state = self._reset(key)
        obs, info = jax.device_get((self._state.obs, {k: self._state.info[k] for k in INFO_KEYS}))
        return np.asarray(obs, np.float32), {k: np.asarray(v) for k, v in info.items()}

    def step(self, action: np.ndarray):
        """One control step; the action in m/s."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        normalised = np.asarray(action, np.float32) / self._limit
        self._state = self._step(self._state, jnp.asarray(normalised))
        obs, reward, info = jax.device_get(
            (self._state.obs, self._state.reward, {k: self._state.info[k] for k in INFO_KEYS})
        )
        terminated, truncated = _endings(np.asarray(info["termination"]))
        info = {k: np.asarray(v) for k, v in info.items()}
        info["is_success"] = bool(info["termination"] == SUCCESS)
        return np.asarray(obs, np.float32), float(reward), bool(terminated), bool(truncated), info


class QuadNavVectorEnv(VectorEnv):
    """`num_envs` episodes stepped at once by one jitted, vmapped call; numpy in and out."""

    def __init__(self, env: QuadNavEnv | str = "goalA", num_envs: int = 8, **overrides: Any):
        self.env = _build(env, overrides)
        self.num_envs = int(num_envs)
        self.single_observation_space = observation_space(self.env.config)
        self.single_action_space = action_space(self.env.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}
        self._limit = np.asarray(self.env.config.velocity_limit, np.float32)
        batched = AutoResetWrapper(VmapWrapper(self.env))
        self._reset = jax.jit(batched.reset)
        self._step = jax.jit(batched.step)
        self._state = None

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Fresh episodes in every env; an int seed seeds them all, a list one each."""
        if isinstance(seed, (list, tuple)):
            keys = jnp.stack([jax.random.PRNGKey(s) for s in seed])
            super().reset(seed=seed[0])
        else:
            super().reset(seed=seed)
            keys = jax.random.split(
                jax.random.PRNGKey(int(self.np_random.integers(2**31))), self.num_envs
            )
        self._state = self._reset(keys)
        obs, info = jax.device_get((self._state.obs, {k: self._state.info[k] for k in INFO_KEYS}))
        return np.asarray(obs, np.float32), {k: np.asarray(v) for k, v in info.items()}

    def step(self, actions: np.ndarray):
        """One control step of every env (actions [num_envs, 3] in m/s); ended ones restart."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        normalised = np.asarray(actions, np.float32).reshape(self.num_envs, 3) / self._limit
        self._state = self._step(self._state, jnp.asarray(normalised))
        state = self._state
        obs, reward, info, final_obs = jax.device_get(
            (
                state.obs,
                state.reward,
                {k: state.info[k] for k in INFO_KEYS},
                state.info["final_obs"],
            )
        )
        info = {k: np.asarray(v) for k, v in info.items()}
        terminated, truncated = _endings(info["termination"])
        ended = terminated | truncated
        info.update(
            final_obs=np.asarray(final_obs, np.float32),
            _final_obs=ended,
            is_success=info["termination"] == SUCCESS,
        )
        return (
            np.asarray(obs, np.float32),
            np.asarray(reward, np.float32),
            terminated,
            truncated,
            info,
        )


def register_envs() -> list[str]:
    """Register every task of ALL_ENVS with gymnasium (QuadNavGymEnv); returns the ids."""
    ids = []
    for name in ALL_ENVS:
        env_id = f"{GYMNASIUM_NAMESPACE}/{name}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point=QuadNavGymEnv, kwargs={"env": name}, disable_env_checker=True
            )
        ids.append(env_id)
    return ids
