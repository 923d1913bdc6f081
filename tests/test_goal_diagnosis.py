"""benchmarks/goal_diagnosis.py: its failure flags from the stored termination reasons, and its
noise-free flight of the current actor."""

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


def test_flight_summary_stops_at_the_first_ended_step():
    """Steps after the episode ended are not the flight; closest approach, battery and command
    statistics come from the flown steps alone (against numpy on those rows)."""
    distance = np.array([5.0, 3.0, 1.0, 2.0, 0.1, 0.1])  # 0.1 after the end: not flown
    action = np.array([[1, 0, 0], [1, 0.5, 0], [0.5, 0.5, 0], [0, 1, 0], [9, 9, 9], [9, 9, 9]])
    done = np.array([0, 0, 0, 1, 1, 1])
    termination = np.array([t.RUNNING] * 3 + [t.OUT_OF_BOUNDS] * 3)
    battery_used = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    summary = flight_summary(
        dict(
            distance=distance,
            action=action,
            done=done,
            termination=termination,
            battery_used=battery_used,
        )
    )
    assert summary["flight_end"] == t.TERMINATION_NAMES[t.OUT_OF_BOUNDS]
    assert summary["flight_steps"] == 4 and summary["flight_closest_step"] == 3
    assert summary["flight_min_distance"] == 1.0 and summary["flight_battery_used"] == 4.0
    np.testing.assert_allclose(summary["flight_action_mean"], action[:4].mean(0), atol=1e-3)
    np.testing.assert_allclose(summary["flight_action_std"], action[:4].std(0), atol=1e-3)
    running = flight_summary(
        dict(
            distance=distance,
            action=action,
            done=0 * done,
            termination=0 * termination,
            battery_used=battery_used,
        )
    )
    assert running["flight_end"] == "running" and running["flight_steps"] == 6


def test_the_nominal_flight_is_the_env_stepped_by_hand():
    """The scanned flight of an untrained actor matches env.step called in a Python loop on the
    same noise-free env, step for step."""
    config = compose_run_config(["env.physics=rigid", "env.max_episode_steps=12"])
    env_config = replace(config.env.without_noise(), goals=(config.env.goals[0],))
    fns = make_train_fns(replace(config, env=env_config))
    env = fns.env
    scale = np.asarray(config.env.observation_scale())
    params = fns.init(jax.random.key(1)).learner.actor_params
    records = jax.device_get(make_nominal_flight(env, scale, 12)(params))
    state = env.reset(jax.random.key(0))
    for step in range(12):
        action = actor_critic.policy_apply(params, state.obs / scale)
        state = env.step(state, action)
        np.testing.assert_allclose(records["action"][step], action, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(
            records["distance"][step], state.pipeline_state.distance, rtol=1e-5, atol=1e-5
        )
        assert records["done"][step] == state.done
