"""An agent of env.observation=relative or direction among eq. 1 envs: the policy adapter rebuilds
its observation, and preset=paper gives eq. 1 back whatever the experiment sets."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from quadnav_jax.agents.policy import make_observation_adapter
from quadnav_jax.cli import compose_run_config, config_groups
from quadnav_jax.config import AgentConfig, ConfigError, EnvConfig, RunConfig
from quadnav_jax.envs import QuadNavEnv
from quadnav_jax.report.paper import experiment_configs

EQ1 = EnvConfig(physics="rigid", goals=((-10.0, 10.0, 3.0), (5.0, -10.0, 2.0)))
RELATIVE = dataclasses.replace(EQ1, observation="relative")
DIRECTION = dataclasses.replace(EQ1, observation="direction")
NOBATTERY = dataclasses.replace(
    EQ1, observe_battery=False, battery_terminal=False, battery_in_reward=False
)


@pytest.mark.parametrize("eval_config", [EQ1, RELATIVE, DIRECTION], ids=["eq1", "rel", "dir"])
@pytest.mark.parametrize(
    "agent_config", [RELATIVE, DIRECTION, EQ1, NOBATTERY], ids=["rel", "dir", "eq1", "nobat"]
)
def test_adapter_gives_what_the_agents_own_env_observes(agent_config, eval_config):
    """Same episodes (same keys, same task): the adapted evaluation observation equals the one the
    agent's own env produces, for every agent/evaluation layout pair."""
    keys = jax.random.split(jax.random.PRNGKey(0), 6)
    agent_obs = jax.vmap(QuadNavEnv(agent_config).reset)(keys).obs
    eval_obs = jax.vmap(QuadNavEnv(eval_config).reset)(keys).obs
    adapt = make_observation_adapter(agent_config, eval_config)
    np.testing.assert_allclose(np.asarray(adapt(eval_obs)), np.asarray(agent_obs), atol=1e-6)


def test_adapter_refuses_a_battery_agent_in_an_env_without_it():
    with pytest.raises(ConfigError, match="battery"):
        make_observation_adapter(RELATIVE, NOBATTERY)


@pytest.mark.parametrize("experiment", ["goalB", "multigoal4"])
def test_preset_paper_is_table_1_whatever_the_experiment_sets(experiment):
    """The experiments' changes beyond the paper (observation, critic layer norm, budget) are
    undone by preset=paper: the experiment is composed before the preset."""
    mine = compose_run_config([f"experiment={experiment}"])
    paper = compose_run_config([f"experiment={experiment}", "preset=paper"])
    assert mine.env.observation == "direction"
    assert paper.env.observation == "eq1" and paper.env.goals == mine.env.goals
    table1 = AgentConfig()  # the dataclass defaults are Table 1 (tau, gamma, learning rates)
    assert not paper.agent.critic_layer_norm and paper.agent.algo == "ddpg"
    for name in ("tau", "gamma", "actor_lr", "critic_lr"):
        assert getattr(paper.agent, name) == getattr(table1, name)
    assert (paper.total_env_steps, paper.total_episodes, paper.batch_size) == (0, 2500, 32)
    assert paper.buffer_size == 5000 and paper.num_envs == 1
    assert RunConfig().env.observation == "eq1"


def test_preset_paper_gives_every_experiment_the_same_learner():
    """Whatever an experiment sets of the learner (goal A's 2 x 64 networks and pre-tanh penalty,
    the sparse tasks' noise), preset=paper replaces it: every experiment gets Table 1's learner,
    3 x 64 networks and Algorithm 1's actor loss."""
    paper = compose_run_config(["preset=paper"]).agent
    assert paper.actor_hidden_sizes == paper.critic_hidden_sizes == (64, 64, 64)
    assert paper.preactivation_penalty == 0.0
    assert paper.actor_lr_final_fraction == 1.0  # Table 1's constant learning rate
    for experiment in config_groups()["experiment"]:
        assert compose_run_config([f"experiment={experiment}", "preset=paper"]).agent == paper
    goal_a = compose_run_config(["experiment=goalA"]).agent
    assert goal_a.actor_hidden_sizes == (64, 64) and goal_a.preactivation_penalty > 0


def test_goal_a_without_the_battery_is_goal_a_but_for_the_battery():
    """Section 4.2's comparison changes one thing: goalA_nobattery composes goalA's file (goal,
    networks, pre-tanh penalty, the unit vector toward the goal) and differs from it only in the
    battery's three roles and its layer-normed critic and, of the run, in its name, in how its
    best actor is chosen (by return, never by the battery it does not know) and in stopping early
    on success alone; the report's reading of the experiment files sees goalA's goal there too."""
    goal_a = compose_run_config(["experiment=goalA"])
    nobattery = compose_run_config(["experiment=goalA_nobattery"])
    changed = {"observe_battery", "battery_terminal", "battery_in_reward"}
    env_a, env_n = dataclasses.asdict(goal_a.env), dataclasses.asdict(nobattery.env)
    assert {k for k in env_a if env_a[k] != env_n[k]} == changed
    assert dataclasses.replace(nobattery.agent, critic_layer_norm=False) == goal_a.agent
    assert nobattery.agent.critic_layer_norm
    run_a, run_n = dataclasses.asdict(goal_a), dataclasses.asdict(nobattery)
    top_level = {k for k in run_a if k not in ("env", "agent") and run_a[k] != run_n[k]}
    assert top_level == {"name", "best_actor_by", "target_battery"}
    assert nobattery.best_actor_by == "return" and nobattery.target_battery == 0.0
    reported = experiment_configs()["goalA_nobattery"]
    assert reported["env"]["goals"] == experiment_configs()["goalA"]["env"]["goals"]
    assert reported["agent"]["actor_hidden_sizes"] == list(goal_a.agent.actor_hidden_sizes)
