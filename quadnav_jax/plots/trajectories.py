"""Isometric and top view of a few episodes per controller (paper Figs. 3-4)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from quadnav_jax.plots.style import (
    GOAL_COLOR,
    START_COLOR,
    controller_colors,
    episode_field,
    save_figure,
)


def _flown_path(episodes: Any, index: int) -> np.ndarray:
    """Positions [L + 1, 3] of episode `index` up to its end (the frozen tail is dropped)."""
    position = episode_field(episodes, "position")[index]
    length = int(episode_field(episodes, "length")[index])
    return position[: length + 1]


def plot_trajectories(
    results: Mapping[str, Any],
    path: str | os.PathLike,
    goal_radius: float = 0.5,
    episodes_per_controller: int = 5,
    title: str | None = None,
) -> Path:
    """Isometric (left) and top view (right) of the first episodes of every controller (Figs. 3-4).

    The same episode indices are drawn for every controller (they share initial states); solid
    lines reached the goal, dashed ones failed and end in a cross. Start, goal and the goal
    sphere (`goal_radius`) are marked.
    """
    names = list(results)
    colors = controller_colors(names)
    fig = plt.figure(figsize=(14, 6))
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    ax_top = fig.add_subplot(1, 2, 2)
    fig.subplots_adjust(wspace=0.25)
    # Controllers often fly nearly the same line: earlier ones are drawn wider, so all stay visible.
    widths = dict(zip(names, np.linspace(3.2, 1.2, len(names)) if len(names) > 1 else [1.6]))
    points, goals, starts = [], [], []
    for name in names:
        episodes = results[name]
        success = episode_field(episodes, "success").astype(bool)
        count = min(episodes_per_controller, success.shape[0])
        for i in range(count):
            xyz = _flown_path(episodes, i)
            style = "-" if success[i] else "--"
            for ax, coords in (
                (ax3d, (xyz[:, 0], xyz[:, 1], xyz[:, 2])),
                (ax_top, (xyz[:, 0], xyz[:, 1])),
            ):
                ax.plot(*coords, style, color=colors[name], lw=widths[name], alpha=0.8)
            if not success[i]:
                ax3d.scatter(*xyz[-1], marker="x", color=colors[name], s=40)
                ax_top.scatter(
                    xyz[-1, 0], xyz[-1, 1], marker="x", color=colors[name], s=40, zorder=3
                )
            points.append(xyz)
            starts.append(xyz[0])
        goals.append(episode_field(episodes, "goal")[:count])
    goal_points = np.unique(np.round(np.concatenate(goals), 3), axis=0)
    start = np.mean(starts, axis=0)

    # Start and goal markers, a goal sphere (3-D) and circle (top view) of radius goal_radius.
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    for goal in goal_points:
        ax3d.plot_surface(
            goal[0] + goal_radius * np.cos(u) * np.sin(v),
            goal[1] + goal_radius * np.sin(u) * np.sin(v),
            goal[2] + goal_radius * np.cos(v),
            color=GOAL_COLOR,
            alpha=0.25,
            lw=0,
        )
        ax3d.scatter(*goal, marker="*", s=160, color=GOAL_COLOR, depthshade=False)
        ax_top.add_patch(plt.Circle(goal[:2], goal_radius, color=GOAL_COLOR, alpha=0.25))
        ax_top.scatter(goal[0], goal[1], marker="*", s=160, color=GOAL_COLOR, zorder=4)
    ax3d.scatter(*start, marker="o", s=50, color=START_COLOR, depthshade=False)
    ax_top.scatter(start[0], start[1], marker="o", s=50, color=START_COLOR, zorder=4)

    everything = np.concatenate(points + [goal_points, start[None]])
    low, high = everything.min(axis=0) - 1.0, everything.max(axis=0) + 1.0
    low[2] = 0.0
    ax3d.set(
        xlim=(low[0], high[0]), ylim=(low[1], high[1]), zlim=(0.0, high[2]), title="isometric view"
    )
    ax3d.set_xlabel("x (m)", labelpad=6)
    ax3d.set_ylabel("y (m)", labelpad=6)
    ax3d.set_zlabel("z (m)", labelpad=2)
    ax3d.zaxis.set_major_locator(matplotlib.ticker.MaxNLocator(5))
    # Height is stretched (true scale would flatten a 3 m climb over 14 m of flight).
    ax3d.set_box_aspect((1.0, 1.0, 0.55))
    ax3d.view_init(elev=25, azim=-60)
    ax_top.set(
        xlim=(low[0], high[0]),
        ylim=(low[1], high[1]),
        xlabel="x (m)",
        ylabel="y (m)",
        title="top view",
        aspect="equal",
    )
    ax_top.grid(alpha=0.3)

    handles = [Line2D([], [], color=colors[n], lw=2, label=n) for n in names]
    handles += [
        Line2D([], [], color="gray", ls="-", label="reached goal"),
        Line2D([], [], color="gray", ls="--", marker="x", label="failed (end)"),
        Line2D([], [], color=START_COLOR, marker="o", ls="", label="start"),
        Line2D(
            [],
            [],
            color=GOAL_COLOR,
            marker="*",
            ms=12,
            ls="",
            label=f"goal (radius {goal_radius:g} m)",
        ),
    ]
    ax_top.legend(
        handles=handles, loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=9, frameon=False
    )
    fig.suptitle(title or f"trajectories: first {episodes_per_controller} episodes per controller")
    return save_figure(fig, path)
