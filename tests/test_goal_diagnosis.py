"""benchmarks/goal_diagnosis.py: its failure flags from the stored termination reasons, and its
noise-free flight of the current actor."""

from typing import NamedTuple

import jax
import numpy as np

from benchmarks.goal_diagnosis import _Block, flight_summary, make_nominal_flight
from quadnav_jax.agents import actor_critic
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import replace
from quadnav_jax.envs import terminations as t
from quadnav_jax.training.loop import make_train_fns
from quadnav_jax.training.replay import StoredTransition


def test_block_flags_follow_the_termination_reasons():
    """Failed = an episode end whose reason is a crash, instability, empty battery or leaving the
    arena; left_arena = only the last; success, time limit and running steps are neither."""
    codes = np.array(
        [t.RUNNING, t.SUCCESS, t.CRASH, t.UNSTABLE, t.BATTERY_EMPTY, t.OUT_OF_BOUNDS, t.TIME_LIMIT]
    )
    ended = (codes != t.RUNNING).astype(np.float32)
    n = len(codes)
    stored = StoredTransition(
        obs=np.zeros((n, 6), np.float32),
        action=np.zeros((n, 3), np.float32),
        reward=np.zeros(n, np.float32),
        next_obs=np.zeros((n, 6), np.float32),
        terminal=ended * (codes != t.TIME_LIMIT),
        episode_end=ended,
        termination=codes,
    )
    block = _Block(stored)
    np.testing.assert_array_equal(block.failed, [False, False, True, True, True, True, False])
    np.testing.assert_array_equal(
        block.left_arena, [False, False, False, False, False, True, False]
    )


class _Flight(NamedTuple):
    """The fields of one episode's rollout that flight_summary reads."""

    length: np.ndarray
    termination: np.ndarray
    battery_used: np.ndarray
    records: dict


def test_flight_summary_stops_at_the_episode_end():
    """Steps after the episode ended are not the flight; closest approach and command statistics
    come from the flown steps alone (against numpy on those rows), commands per unit of limit."""
    limit = np.array([2.0, 2.0, 1.0])
    # Row 0 is the start; 0.1 after the end (row 5 on) is not flown.
    distance = np.array([6.0, 5.0, 3.0, 1.0, 2.0, 0.1, 0.1])
    action = np.array([[1, 0, 0], [1, 0.5, 0], [0.5, 0.5, 0], [0, 1, 0], [9, 9, 9], [9, 9, 9]])

    def flight(length, termination):
        return _Flight(
            length=np.array([length]),
            termination=np.array([termination]),
            battery_used=np.array([4.0]),
            records=dict(distance=distance[None], commanded_velocity=(action * limit)[None]),
        )

    summary = flight_summary(flight(4, t.OUT_OF_BOUNDS), limit)
    assert summary["flight_end"] == t.TERMINATION_NAMES[t.OUT_OF_BOUNDS]
    assert summary["flight_steps"] == 4 and summary["flight_closest_step"] == 3
    assert summary["flight_min_distance"] == 1.0 and summary["flight_battery_used"] == 4.0
    np.testing.assert_allclose(summary["flight_action_mean"], action[:4].mean(0), atol=1e-3)
    np.testing.assert_allclose(summary["flight_action_std"], action[:4].std(0), atol=1e-3)
    running = flight_summary(flight(6, t.RUNNING), limit)
    assert running["flight_end"] == "running" and running["flight_steps"] == 6


def test_the_nominal_flight_is_the_env_stepped_by_hand():
    """The rollout of an untrained actor matches env.step called in a Python loop on the same
    noise-free env, step for step, to the episode's end."""
    config = compose_run_config(["env.physics=rigid", "env.max_episode_steps=12"])
    env_config = replace(config.env.without_noise(), goals=(config.env.goals[0],))
    fns = make_train_fns(replace(config, env=env_config))
    env = fns.env
    scale = np.asarray(config.env.observation_scale())
    params = fns.init(jax.random.key(1)).learner.actor_params
    flight = jax.device_get(make_nominal_flight(env, config.env, 12)(params))
    limit = np.asarray(config.env.velocity_limit)
    state = env.reset(jax.random.key(0))
    for step in range(int(flight.length[0])):
        action = actor_critic.policy_apply(params, state.obs / scale)
        state = env.step(state, action)
        np.testing.assert_allclose(
            flight.records["commanded_velocity"][0, step] / limit, action, rtol=1e-5, atol=1e-6
        )
        np.testing.assert_allclose(
            flight.records["distance"][0, step + 1],
            state.pipeline_state.distance,
            rtol=1e-5,
            atol=1e-5,
        )
        if step < int(flight.length[0]) - 1:
            assert not bool(state.done)  # the flight ends at the episode's first ended step
    assert bool(state.done) or int(flight.length[0]) == 12
    assert int(flight.termination[0]) == int(state.info["termination"])
