"""The paper's tasks by name: `load("goalA", physics="rigid")`, built from the CLI's experiment configs.

A name is a file of `experiments/experiment/` (what `python -m quadnav_jax.train experiment=<name>`
selects); the env is composed exactly as the CLI composes it (`quadnav_jax.cli.compose_run_config`),
then keyword overrides replace `EnvConfig` fields and are validated like any config.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from quadnav_jax.cli import compose_run_config, config_groups
from quadnav_jax.config import ConfigError, EnvConfig
from quadnav_jax.envs.quadnav_env import QuadNavEnv

ALL_ENVS: tuple[str, ...] = tuple(config_groups()["experiment"])
"""Names `load` accepts: the experiments of the paper's section 4 (and the project's extra ones)."""


def load_config(name: str, **overrides: Any) -> EnvConfig:
    """The EnvConfig of experiment `name` with `overrides` (EnvConfig field names) applied."""
    if name not in ALL_ENVS:
        raise ConfigError(f"unknown env {name!r}; valid names: {list(ALL_ENVS)}")
    config = compose_run_config([f"experiment={name}"]).env
    fields = {field.name for field in dataclasses.fields(EnvConfig)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise ConfigError(f"unknown env field(s) {unknown}; valid fields: {sorted(fields)}")
    return dataclasses.replace(config, **overrides)


def load(name: str, **overrides: Any) -> QuadNavEnv:
    """The env of experiment `name` (one of ALL_ENVS), with EnvConfig `overrides` applied."""
    return QuadNavEnv(load_config(name, **overrides))
