"""Vectorised evaluation of controllers on identical episodes: the one rollout, metrics, files.

Controllers are built by name in `quadnav_jax.controller_registry` (it loads trained runs, so
it sits above this package).
"""

from quadnav_jax.evaluation.evaluator import (
    AheadCompile,
    EpisodeBatch,
    compile_evaluation_ahead,
    evaluate_controllers,
)
from quadnav_jax.evaluation.io import load_json, load_trajectories, save_json, save_trajectories
from quadnav_jax.evaluation.metrics import (
    Interval,
    bootstrap_ci,
    summarize_episodes,
    wilson_interval,
)
from quadnav_jax.evaluation.rollout import (
    EpisodeKeys,
    Rollout,
    episode_keys,
    rollout,
    run_episodes_until_done,
)

__all__ = [
    "AheadCompile",
    "EpisodeBatch",
    "EpisodeKeys",
    "Interval",
    "Rollout",
    "bootstrap_ci",
    "compile_evaluation_ahead",
    "episode_keys",
    "evaluate_controllers",
    "load_json",
    "load_trajectories",
    "rollout",
    "run_episodes_until_done",
    "save_json",
    "save_trajectories",
    "summarize_episodes",
    "wilson_interval",
]
