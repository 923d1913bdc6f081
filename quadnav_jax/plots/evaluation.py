"""The evaluator's figures of one run of `evaluate_controllers`."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from quadnav_jax.plots.battery import plot_battery_boxplot
from quadnav_jax.plots.style import (
    episode_field,
)
from quadnav_jax.plots.trajectories import plot_trajectories


def plot_evaluation(
    results: Mapping[str, Any],
    out_dir: str | os.PathLike,
    prefix: str = "",
    goal_radius: float = 0.5,
    capacity: float | None = None,
    reference: float | None = None,
    title: str | None = None,
) -> dict[str, Path]:
    """The evaluator's figures: `<prefix>trajectories.png` and `<prefix>battery_boxplot.png`."""
    out_dir = Path(out_dir)
    battery = {name: episode_field(episodes, "battery_used") for name, episodes in results.items()}
    success = {name: episode_field(episodes, "success") for name, episodes in results.items()}
    suffix = f" - {title}" if title else ""
    return {
        "trajectories_plot": plot_trajectories(
            results,
            out_dir / f"{prefix}trajectories.png",
            goal_radius=goal_radius,
            title=f"trajectories: first 5 episodes per controller{suffix}",
        ),
        "battery_boxplot": plot_battery_boxplot(
            battery,
            out_dir / f"{prefix}battery_boxplot.png",
            successes=success,
            capacity=capacity,
            reference=reference,
            title=f"battery used per episode{suffix}\n(boxes: episodes that reached the goal)",
        ),
    }
