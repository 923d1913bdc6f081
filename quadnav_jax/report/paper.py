"""What the report compares: the paper's numbers, the experiments, and the controllers' roles.

The paper's numbers are data (`paper_results.yaml` beside this module); the experiments are the
experiment configs the training CLI composes (`experiments/experiment/*.yaml`, package data), so
a new experiment config is reported without a change here.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import yaml

from quadnav_jax.cli.compose import merged_config
from quadnav_jax.config import EnvConfig
from quadnav_jax.controller_registry import AGENT_FINAL  # noqa: F401 - the report's name for it

AGENT = "agent"  # the best-checkpoint actor; AGENT_FINAL is the actor at the end of training
NOBATTERY = "nobattery"
REFERENCE = "straight_line"
PIDS = ("pid1", "pid2")


def _load_yaml(text: str) -> dict[str, Any]:
    data = yaml.safe_load(text)
    return data if isinstance(data, dict) else {}


def paper_results() -> dict[str, Any]:
    """The paper's numbers: {'experiments': {name: ...}, 'pid_vs_agent_battery_ratio', 'straight_line_bound'}."""
    return _load_yaml((resources.files("quadnav_jax.report") / "paper_results.yaml").read_text())


def experiment_configs() -> dict[str, dict[str, Any]]:
    """{experiment name: its config file's contents, on top of the experiment files its
    `defaults` list names (goalA_nobattery is goalA's file and its own)}: the paper's in its order
    of sections, then the others by name."""
    folder = resources.files("quadnav_jax") / "experiments" / "experiment"
    files = {
        entry.name[: -len(".yaml")]: _load_yaml(entry.read_text())
        for entry in folder.iterdir()
        if entry.name.endswith(".yaml")
    }

    def resolved(stem: str) -> dict[str, Any]:
        data = files[stem]
        merged: dict[str, Any] = {}
        for parent in data.get("defaults") or ():
            if isinstance(parent, str) and parent in files:
                merged = merged_config(merged, resolved(parent))
        return merged_config(merged, {k: v for k, v in data.items() if k != "defaults"})

    configs = {}
    for stem in files:
        data = resolved(stem)
        configs[str(data.get("name") or stem)] = data
    in_paper = [name for name in PAPER["experiments"] if name in configs]
    return {name: configs[name] for name in in_paper + sorted(set(configs) - set(in_paper))}


def is_multi_goal(config: dict[str, Any]) -> bool:
    """True for an experiment config with more than one goal, or goals drawn in a region."""
    env = config.get("env") or {}
    sampling = env.get("goal_sampling", EnvConfig().goal_sampling)
    return sampling != "fixed" or len(env.get("goals") or EnvConfig().goals) > 1


PAPER = paper_results()
"""The contents of paper_results.yaml."""
EXPERIMENTS = tuple(experiment_configs())
"""Every experiment config's name, the paper's first, in the order of its sections."""
MULTI_GOAL_EXPERIMENTS = tuple(
    name for name, config in experiment_configs().items() if is_multi_goal(config)
)
"""Experiments whose test curve is the paper's Fig. 7 rather than Fig. 2."""
