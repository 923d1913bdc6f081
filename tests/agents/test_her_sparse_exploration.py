"""The sparse experiments' exploration: how far the OU noise alone carries the vehicle in an
episode, which bounds the goals HER can relabel with, checked against the AR(1) closed form."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from quadnav_jax.agents import ou_init, ou_step
from quadnav_jax.cli import compose_run_config

SPARSE = ["goalA_sparse", "anygoal_sparse"]
STEPS = 40  # goal A's straight flight at the velocity limit (training.loop.expected_episode_steps)


def closed_form_drift_std(theta: float, sigma: float, steps: int) -> float:
    """Std of sum_{t=1..n} x_t for x_t = (1 - theta) x_{t-1} + sigma N(0, 1), x_0 = 0 (the OU
    state at an episode's start): the sum of Cov(x_s, x_t) = sigma^2 a^|t-s| (1 - a^2min) / (1 - a^2)."""
    a = 1.0 - theta
    s, t = np.meshgrid(np.arange(1, steps + 1), np.arange(1, steps + 1))
    cov = sigma**2 * a ** np.abs(t - s) * (1 - a ** (2 * np.minimum(s, t))) / (1 - a**2)
    return float(np.sqrt(cov.sum()))


def simulated_drift(theta: float, sigma: float, steps: int, envs: int = 8192) -> np.ndarray:
    """[envs, 3] sum over `steps` of the package's OU noise from its episode-start state."""

    def body(state, key):
        noise = ou_step(state, key, theta, sigma, 0.0)
        return noise, noise

    keys = jax.random.split(jax.random.PRNGKey(0), steps)
    _, noise = jax.lax.scan(body, ou_init((envs, 3)), keys)
    return np.asarray(noise.sum(axis=0), np.float64)


@pytest.mark.parametrize("experiment", SPARSE)
def test_ou_drift_matches_the_closed_form_and_reaches_metres(experiment):
    """Under the experiment's noise the commanded-velocity drift of a 40-step episode has the
    closed-form std (5%), and at the velocity limit it moves the vehicle over 4 m per axis, where
    the paper's OU noise moves it under 1 m: the radius of the goals a relabelled flight reaches."""
    config = compose_run_config([f"experiment={experiment}"])
    agent, env = config.agent, config.env
    want = closed_form_drift_std(agent.ou_theta, agent.ou_sigma, STEPS)
    got = simulated_drift(agent.ou_theta, agent.ou_sigma, STEPS).std(axis=0)
    np.testing.assert_allclose(got, want, rtol=0.05)
    metres = np.asarray(env.velocity_limit) * env.control_period * want
    assert np.all(metres > 4.0)
    paper = compose_run_config([f"experiment={experiment}", "preset=paper"]).agent
    paper_metres = env.velocity_limit[0] * env.control_period
    assert paper_metres * closed_form_drift_std(paper.ou_theta, paper.ou_sigma, STEPS) < 1.0


@pytest.mark.parametrize("experiment", SPARSE)
def test_sparse_experiments_are_goal_relative_with_her_and_paper_undoes_both(experiment):
    """HER on, goal - position observed and the longer-lived, larger noise; preset=paper gives
    eq. 1 and the paper's OU noise back, keeping the sparse reward and HER (what the experiment is)."""
    mine = compose_run_config([f"experiment={experiment}"])
    paper = compose_run_config([f"experiment={experiment}", "preset=paper"])
    assert mine.env.reward == paper.env.reward == "sparse"
    assert mine.her_relabel_prob > 0 and paper.her_relabel_prob == mine.her_relabel_prob
    assert mine.env.observation == "relative" and paper.env.observation == "eq1"
    default = compose_run_config([])
    assert mine.agent.ou_theta < default.agent.ou_theta == paper.agent.ou_theta
    assert mine.agent.ou_sigma > default.agent.ou_sigma == paper.agent.ou_sigma
