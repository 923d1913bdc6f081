"""Vectorised evaluation of learned and classical controllers on identical episodes."""

from quadnav_jax.evaluation.io import load_json, load_trajectories, save_json, save_trajectories
from quadnav_jax.evaluation.metrics import Interval, bootstrap_ci, summarize_episodes, wilson_interval
from quadnav_jax.evaluation.registry import (
    CONTROLLER_NAMES,
    build_controller,
    build_controllers,
    check_controller_names,
    load_pid_gains,
    make_observation_adapter,
    make_policy_controller,
)
from quadnav_jax.evaluation.rollout import EpisodeBatch, evaluate_controllers, run_episode

__all__ = [
    "CONTROLLER_NAMES",
    "EpisodeBatch",
    "Interval",
    "bootstrap_ci",
    "build_controller",
    "build_controllers",
    "check_controller_names",
    "evaluate_controllers",
    "load_json",
    "load_pid_gains",
    "load_trajectories",
    "make_observation_adapter",
    "make_policy_controller",
    "run_episode",
    "save_json",
    "save_trajectories",
    "summarize_episodes",
    "wilson_interval",
]
