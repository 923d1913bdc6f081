"""The registry builds each task from the CLI's own experiment configs."""

from __future__ import annotations

import pytest

from quadnav_jax.cli import EXPERIMENTS_DIR, compose_run_config
from quadnav_jax.config import ConfigError, EnvConfig
from quadnav_jax.envs import ALL_ENVS, load, load_config


def test_all_envs_are_the_experiment_files():
    files = sorted(
        p.name[: -len(".yaml")]
        for p in (EXPERIMENTS_DIR / "experiment").iterdir()
        if p.name.endswith(".yaml")
    )
    assert list(ALL_ENVS) == files and "goalA" in ALL_ENVS and "goalB" in ALL_ENVS


@pytest.mark.parametrize("name", ALL_ENVS)
def test_config_equals_the_cli_composition(name):
    assert load_config(name) == compose_run_config([f"experiment={name}"]).env


def test_overrides_replace_fields_and_are_validated():
    config = load_config("goalB", physics="rigid", battery_capacity=150.0)
    cli = compose_run_config(
        ["experiment=goalB", "env.physics=rigid", "env.battery_capacity=150"]
    ).env
    assert config == cli and config.goals == ((5.0, -10.0, 2.0),)
    with pytest.raises(ConfigError, match="unknown env field"):
        load_config("goalA", battery=1.0)
    with pytest.raises(ConfigError, match="physics"):
        load_config("goalA", physics="bullet")
    with pytest.raises(ConfigError, match="valid names"):
        load_config("goalC")


def test_load_builds_the_env_of_that_config():
    env = load("goalA_nobattery", physics="rigid")
    # eq. 1 without the battery (6), then the unit vector toward the goal (goal A's observation)
    assert isinstance(env.config, EnvConfig) and env.observation_size == 9
    assert env.config == load_config("goalA_nobattery", physics="rigid")
