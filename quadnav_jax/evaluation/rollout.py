"""The one rollout: a batch of episodes of one controller, run until every episode has ended.

`rollout` is what the evaluator (`evaluation.evaluator.evaluate_controllers`), the periodic
evaluation of training (`run_episodes_until_done`) and the video recorder all call; the
evaluator flies all its controllers in one rollout, each row with its own. It is a
`lax.while_loop` over control steps that stops once the last episode of the batch has ended (a
40-step goal-A flight does not pay for the 150-step time limit); finished episodes are frozen
while the others fly on. Per-step fields are recorded only where the caller asks for them
(`record=`), into fixed-length buffers of `max_steps` rows; rows after the loop stopped repeat
the frozen state (events such as the reward read 0 there, as they do after an episode's own
end).

`episode_keys` is the one derivation of the reset and action keys of episode i from an
evaluation key: an evaluation, a training evaluation and a video of the same key and episode
count fly the very same episodes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from quadnav_jax.control.base import Controller
from quadnav_jax.envs.base import State
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.envs.terminations import SUCCESS


class EpisodeKeys(NamedTuple):
    """Per-episode keys of an evaluation ([N] keys each)."""

    reset: jax.Array  # env.reset's key of each episode
    act: jax.Array  # the controller's key of each episode (split once per control step)


def episode_keys(key: jax.Array, num_episodes: int) -> EpisodeKeys:
    """The reset and action keys of `num_episodes` episodes drawn from one evaluation `key`."""
    reset_key, act_key = jax.random.split(key)
    return EpisodeKeys(
        reset=jax.random.split(reset_key, num_episodes), act=jax.random.split(act_key, num_episodes)
    )


def _kinematics(env: QuadNavEnv, state: State):
    return env.physics.kinematics(state.pipeline_state.physics)


# Fields `rollout` can record. STATE fields are read from the (frozen) state after each control
# step and get a first row for the start: [N, T + 1, ...]. STEP fields describe the control step
# itself, [N, T, ...], and read 0 in steps that no longer belong to the episode.
STATE_FIELDS: Mapping[str, Callable[[QuadNavEnv, State], jnp.ndarray]] = {
    "position": lambda env, s: s.info["position"],
    "quat": lambda env, s: _kinematics(env, s).quat,
    "battery": lambda env, s: s.info["battery"],
    "distance": lambda env, s: s.pipeline_state.distance,
}
STEP_FIELDS: Mapping[str, Callable[[QuadNavEnv, State], jnp.ndarray]] = {
    "commanded_velocity": lambda env, s: s.info["commanded_velocity"],
    "end_of_step_velocity": lambda env, s: s.info["velocity"],
    # The substep mean of |v|: what eq. 3 charges with the default battery_velocity="measured".
    "mean_abs_velocity": lambda env, s: s.info["mean_abs_velocity"],
    "battery_drain": lambda env, s: s.metrics["battery_drain"],  # eq. 3
    # J drawn in the step under env.energy_model=rotor_power; eq. 3 has no power: NaN there.
    "electrical_energy": lambda env, s: s.info.get(
        "electrical_energy", jnp.full_like(s.reward, jnp.nan)
    ),
    "reward": lambda env, s: s.reward,  # eq. 4
    "alive": lambda env, s: jnp.ones_like(s.reward),
}
RECORDABLE = tuple(STATE_FIELDS) + tuple(STEP_FIELDS)


@struct.dataclass
class Rollout:
    """Outcomes ([N] each) and the requested per-step records of a batch of episodes."""

    success: jnp.ndarray  # bool
    termination: jnp.ndarray  # int reason (TERMINATION_NAMES)
    battery_used: jnp.ndarray  # sum of eq. 3 drains
    episode_return: jnp.ndarray  # sum of eq. 4 rewards
    length: jnp.ndarray  # control steps until the episode ended
    final_distance: jnp.ndarray  # to the goal at the end
    goal: jnp.ndarray  # [N, 3]
    steps_run: jnp.ndarray  # [] control steps the loop ran: the longest episode's length
    records: dict  # {field: [N, T + 1, ...] (STATE_FIELDS) or [N, T, ...] (STEP_FIELDS)}


def _freeze(done: jnp.ndarray, new, old):
    """`new` where the episode is still running, `old` where it had already ended (batched)."""
    return jax.tree_util.tree_map(
        lambda n, o: jnp.where(done.reshape(done.shape + (1,) * (n.ndim - 1)), o, n), new, old
    )


def rollout(
    env: QuadNavEnv,
    controller: Controller,
    params,
    states: State,
    act_keys: jax.Array,
    max_steps: int,
    record: Sequence[str] = (),
    controller_state=None,
) -> Rollout:
    """Fly the batch of episodes `states` ([N]) with `controller`, at most `max_steps` control
    steps, stopping once all have ended; `act_keys` ([N]) are split into one key per step.
    `controller_state` ([N]) replaces the controller's own `init_state` of each episode."""
    unknown = sorted(set(record) - set(RECORDABLE))
    if unknown:
        raise ValueError(f"cannot record {unknown}; recordable fields: {list(RECORDABLE)}")
    num_episodes = states.obs.shape[0]
    step_keys = jax.vmap(lambda k: jax.random.split(k, max_steps))(act_keys)  # [N, T]
    act = jax.vmap(controller.act, in_axes=(None, 0, 0, 0))
    step = jax.vmap(env.step)
    state_fields = [f for f in record if f in STATE_FIELDS]
    step_fields = [f for f in record if f in STEP_FIELDS]

    def read(fields, table, state):
        return {f: jax.vmap(lambda s, f=f: table[f](env, s))(state) for f in fields}

    def body(carry):
        t, env_state, controller_state, done, episode_return, length, buffers = carry
        action, next_controller_state = act(
            params, env_state.obs, controller_state, step_keys[:, t]
        )
        stepped = step(env_state, action)
        env_state = _freeze(done, stepped, env_state)
        controller_state = _freeze(done, next_controller_state, controller_state)
        alive = ~done
        rows = read(state_fields, STATE_FIELDS, env_state)
        rows.update(
            {
                f: _zero_where_ended(v, alive)
                for f, v in read(step_fields, STEP_FIELDS, stepped).items()
            }
        )
        buffers = {f: buffers[f].at[:, t].set(rows[f]) for f in buffers}
        episode_return = episode_return + jnp.where(alive, stepped.reward, 0.0)
        length = length + alive.astype(jnp.int32)
        return (
            t + 1,
            env_state,
            controller_state,
            done | (stepped.done > 0),
            episode_return,
            length,
            buffers,
        )

    def running(carry):
        t, done = carry[0], carry[3]
        return (t < max_steps) & ~jnp.all(done)

    first = read(state_fields, STATE_FIELDS, states)
    probe = read(step_fields, STEP_FIELDS, states)
    buffers = {
        f: jnp.zeros((num_episodes, max_steps) + v.shape[1:], v.dtype)
        for f, v in {**first, **probe}.items()
    }
    init = (
        jnp.zeros((), jnp.int32),
        states,
        jax.vmap(controller.init_state)(states.obs)
        if controller_state is None
        else controller_state,
        jnp.zeros(num_episodes, bool),
        jnp.zeros(num_episodes),
        jnp.zeros(num_episodes, jnp.int32),
        buffers,
    )
    steps_run, final, _, _, episode_return, length, buffers = jax.lax.while_loop(
        running, body, init
    )

    records = {}
    rows_run = jnp.arange(max_steps) < steps_run
    for f, buffer in buffers.items():
        if f in STATE_FIELDS:  # rows the loop did not reach: the last (frozen) state
            last = jnp.take(buffer, jnp.maximum(steps_run - 1, 0), axis=1)
            filled = jnp.where(_along_time(rows_run, buffer), buffer, last[:, None])
            records[f] = jnp.concatenate([first[f][:, None], filled], axis=1)
        else:  # zeros there already
            records[f] = buffer
    info = final.info
    return Rollout(
        success=info["termination"] == SUCCESS,
        termination=info["termination"],
        battery_used=info["battery_used"],
        episode_return=episode_return,
        length=length,
        final_distance=info["distance"],
        goal=final.pipeline_state.goal,
        steps_run=steps_run,
        records=records,
    )


def _zero_where_ended(value: jnp.ndarray, alive: jnp.ndarray) -> jnp.ndarray:
    return jnp.where(
        alive.reshape(alive.shape + (1,) * (value.ndim - 1)), value, jnp.zeros_like(value)
    )


def _along_time(mask: jnp.ndarray, buffer: jnp.ndarray) -> jnp.ndarray:
    """The [T] mask shaped to broadcast over a [N, T, ...] buffer."""
    return mask.reshape((1, -1) + (1,) * (buffer.ndim - 2))


class EpisodeOutcome(NamedTuple):
    """What the periodic evaluation of training needs of a batch of episodes ([N] each)."""

    success: jnp.ndarray
    episode_return: jnp.ndarray
    battery_used: jnp.ndarray
    steps_run: jnp.ndarray  # [] control steps the loop ran: the longest episode's length


def run_episodes_until_done(
    env: QuadNavEnv, controller: Controller, params, states: State, key: jax.Array, max_steps: int
) -> EpisodeOutcome:
    """The outcomes of a batch of episodes (`states` batched over N; `key` split into one action
    key per episode, as `episode_keys` splits its second half), no per-step records."""
    act_keys = jax.random.split(key, states.obs.shape[0])
    result = rollout(env, controller, params, states, act_keys, max_steps)
    return EpisodeOutcome(
        success=result.success,
        episode_return=result.episode_return,
        battery_used=result.battery_used,
        steps_run=result.steps_run,
    )
