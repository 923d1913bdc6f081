"""Epsilon's clock in the training loop against the closed form max(min, start - decay * ticks).

The OU noise is made deterministic (theta 1, sigma 0, mu 0.5: every step's noise is exactly 0.5)
and the actor is never updated, so each stored action minus the actor's mean action is exactly
0.5 * epsilon of the step it was taken at: the schedule the loop really used, read back from the
replay buffer, for K envs over N iterations of S steps.
"""

import functools

import jax
import numpy as np
import pytest

from quadnav_jax.agents import policy_apply
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import AgentConfig, ConfigError
from quadnav_jax.training.loop import make_train_fns

NUM_ENVS, STEPS, ITERATIONS = 4, 3, 4
DECAY, FLOOR, OU_LEVEL = 0.02, 0.2, 0.5

DETERMINISTIC_NOISE = [
    "env.physics=rigid",
    f"num_envs={NUM_ENVS}",
    f"env_steps_per_iteration={STEPS}",
    "updates_per_iteration=0",  # the actor stays the initial one
    "batch_size=8",
    "buffer_size=256",
    "learning_starts=8",
    "env.max_episode_steps=5",  # episodes end (and the OU state resets) inside the run
    "eval_episodes=2",
    "total_env_steps=48",
    "agent.exploration=ou",
    "agent.ou_theta=1.0",
    "agent.ou_sigma=0.0",
    f"agent.ou_mu={OU_LEVEL}",
    f"agent.epsilon_decay={DECAY}",
    f"agent.epsilon_min={FLOOR}",
]


@functools.cache
def used_epsilon(clock: str) -> np.ndarray:
    """[env, step] epsilon of every action the loop took, recovered from its replay buffer."""
    config = compose_run_config(DETERMINISTIC_NOISE + [f"agent.epsilon_clock={clock}"])
    fns = make_train_fns(config)
    carry = jax.jit(fns.init)(jax.random.PRNGKey(0))
    step = jax.jit(fns.iteration)
    for _ in range(ITERATIONS):
        carry, _ = step(carry)
    experience = jax.device_get(carry.buffer.experience)
    filled = int(carry.buffer.current_index)
    assert filled == ITERATIONS * STEPS
    obs, action = experience.obs[:, :filled], experience.action[:, :filled]
    assert np.abs(action).max() < 1.0  # no clipping: the difference below is the whole noise
    mean_action = np.asarray(
        policy_apply(carry.learner.actor_params, obs / np.asarray(fns.env.observation_scale()))
    )
    perturbation = (action - mean_action) / OU_LEVEL
    np.testing.assert_allclose(perturbation, perturbation[..., :1].repeat(3, -1), atol=1e-5)
    return perturbation[..., 0]


@pytest.mark.parametrize("clock, ticks_per_step", [("transitions", NUM_ENVS), ("env_steps", 1)])
def test_epsilon_follows_its_clock(clock, ticks_per_step):
    """Step t of K lockstep envs: epsilon = max(min, 1 - decay * t * K) on the transition clock,
    max(min, 1 - decay * t) on the per-env clock; the same for every env."""
    t = np.arange(ITERATIONS * STEPS)
    expected = np.maximum(FLOOR, 1.0 - DECAY * t * ticks_per_step)
    np.testing.assert_allclose(used_epsilon(clock), np.tile(expected, (NUM_ENVS, 1)), atol=1e-5)


def test_transition_clock_reaches_the_floor_and_env_clock_does_not():
    """After N iterations of S steps of K envs: 1 - 0.02 * 11 * 4 < 0.2 (the floor), while one
    env's clock has only fallen to 1 - 0.02 * 11 = 0.78."""
    assert used_epsilon("transitions")[:, -1] == pytest.approx(FLOOR, abs=1e-5)
    assert used_epsilon("env_steps")[:, -1] == pytest.approx(0.78, abs=1e-5)


def test_paper_preset_is_one_env_so_both_clocks_agree():
    """preset=paper keeps Table 1's 1e-5 per step with one env, whatever the clock."""
    for clock in ("transitions", "env_steps"):
        config = compose_run_config(["preset=paper", f"agent.epsilon_clock={clock}"])
        assert config.num_envs == 1
        assert config.agent.epsilon_decay == 1e-5 and config.agent.epsilon_start == 1.0


def test_unknown_clock_is_refused_with_the_choices():
    with pytest.raises(ConfigError, match=r"agent.epsilon_clock='episodes'.*transitions"):
        AgentConfig(epsilon_clock="episodes")
