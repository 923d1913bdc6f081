"""The evaluator records each control step's electrical energy (rotor_power), checked against the
env stepped by hand; under eq. 3 the field is NaN, since that battery law has no power."""

from __future__ import annotations

import jax
import numpy as np

from quadnav_jax.config import EnvConfig
from quadnav_jax.control.baselines import make_straight_line_controller
from quadnav_jax.envs import QuadNavEnv
from quadnav_jax.evaluation.evaluator import evaluate_controllers
from quadnav_jax.evaluation.rollout import episode_keys

STEPS = 4


def _short_env(**overrides) -> QuadNavEnv:
    return QuadNavEnv(EnvConfig(physics="rigid", max_episode_steps=STEPS, **overrides))


def test_rotor_power_steps_recorded_as_the_env_reports_them():
    env = _short_env(energy_model="rotor_power", body_drag=True)
    controller = make_straight_line_controller(env.velocity_limit)
    key = jax.random.PRNGKey(3)
    batch = evaluate_controllers(env, {"straight_line": controller}, key, num_episodes=2)
    recorded = np.asarray(batch["straight_line"].electrical_energy)
    assert recorded.shape == (2, STEPS)
    # By hand: the same reset and action keys as the evaluator's (episode_keys), one step at a time.
    keys = episode_keys(key, 2)
    for episode in range(2):
        state = env.reset(keys.reset[episode])
        controller_state = controller.init_state(state.obs)
        step_keys = jax.random.split(keys.act[episode], STEPS)
        by_hand = []
        for t in range(STEPS):
            action, controller_state = controller.act(
                controller.params, state.obs, controller_state, step_keys[t]
            )
            state = env.step(state, action)
            by_hand.append(float(state.info["electrical_energy"]))
        np.testing.assert_allclose(recorded[episode], by_hand, rtol=1e-4)
    # A quarter-second step at about hover power (183.5 W, docs/energy.md) draws about 46 J.
    assert np.all((recorded > 20.0) & (recorded < 400.0))


def test_eq3_records_nan():
    env = _short_env()
    controller = make_straight_line_controller(env.velocity_limit)
    batch = evaluate_controllers(env, {"s": controller}, jax.random.PRNGKey(0), num_episodes=1)
    assert np.all(np.isnan(np.asarray(batch["s"].electrical_energy)))
