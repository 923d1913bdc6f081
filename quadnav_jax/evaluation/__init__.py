"""Vectorised evaluation of learned and classical controllers on identical episodes."""

from quadnav_jax.evaluation.rollout import EpisodeBatch, evaluate_controllers, run_episode

__all__ = ["EpisodeBatch", "evaluate_controllers", "run_episode"]
