"""Battery used per controller on the same episodes (Fig. 6), and per episode with vs without
the battery constraint (Fig. 5)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from quadnav_jax.plots.style import (
    FAILURE_COLOR,
    controller_colors,
    save_figure,
)


def _jitter(count: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.12, 0.12, count)


def plot_battery_boxplot(
    battery_used: Mapping[str, Any],
    path: str | os.PathLike,
    successes: Mapping[str, Any] | None = None,
    capacity: float | None = None,
    reference: float | None = None,
    reference_label: str = "straight-line reference",
    title: str | None = None,
) -> Path:
    """Battery used per controller on the same episodes (Fig. 6).

    Boxes summarise successful episodes (the cost of reaching the goal) when `successes` is
    given, otherwise all episodes; every episode is drawn as a point, failures as red crosses.
    """
    names = list(battery_used)
    colors = controller_colors(names)
    fig, ax = plt.subplots(figsize=(1.6 * len(names) + 3.5, 4.8))
    boxed, labels = [], []
    for i, name in enumerate(names):
        used = np.asarray(battery_used[name], dtype=float).ravel()
        ok = (
            np.asarray(successes[name], dtype=bool).ravel()
            if successes is not None
            else np.ones_like(used, dtype=bool)
        )
        boxed.append(used[ok])
        labels.append(f"{name}\n{ok.sum()}/{ok.size} reached" if successes is not None else name)
        x = i + 1 + _jitter(used.size, seed=i)
        ax.scatter(x[ok], used[ok], s=10, color=colors[name], alpha=0.55, zorder=3)
        ax.scatter(x[~ok], used[~ok], s=18, marker="x", color=FAILURE_COLOR, alpha=0.7, zorder=3)
    box = ax.boxplot(
        [b if b.size else [np.nan] for b in boxed],
        positions=range(1, len(names) + 1),
        widths=0.5,
        showfliers=False,
        patch_artist=True,
        medianprops={"color": "black", "lw": 1.5},
    )
    for patch, name in zip(box["boxes"], names):
        patch.set(facecolor=colors[name], alpha=0.3)
    ax.set_xticks(range(1, len(names) + 1), labels)
    handles = [
        Line2D([], [], color="gray", marker="o", ls="", label="reached goal"),
        Line2D([], [], color=FAILURE_COLOR, marker="x", ls="", label="failed"),
    ]
    if capacity is not None:
        ax.axhline(capacity, color="black", ls=":", lw=1)
        handles.append(Line2D([], [], color="black", ls=":", label=f"capacity {capacity:g}"))
    if reference is not None:
        ax.axhline(reference, color="tab:gray", ls="--", lw=1)
        handles.append(
            Line2D([], [], color="tab:gray", ls="--", label=f"{reference_label} {reference:.1f}")
        )
    ax.legend(handles=handles, fontsize=9, loc="best")
    ax.set(
        ylabel="battery used per episode (eq. 3 units)",
        title=title or "battery used (boxes: episodes that reached the goal)",
    )
    ax.grid(axis="y", alpha=0.3)
    return save_figure(fig, path)


def plot_battery_comparison(
    battery_used: Mapping[str, Any],
    path: str | os.PathLike,
    successes: Mapping[str, Any] | None = None,
    capacity: float | None = None,
    title: str | None = None,
) -> Path:
    """Battery used per test episode, with vs without the battery constraint (Fig. 5).

    Left: every episode in order (hollow markers failed); right: the distributions of the
    successful episodes (all episodes when `successes` is not given), with their means.
    """
    names = list(battery_used)
    colors = controller_colors(names)
    fig, (ax_ep, ax_hist) = plt.subplots(
        1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [3, 2]}
    )
    all_values = np.concatenate([np.asarray(v, dtype=float).ravel() for v in battery_used.values()])
    bins = np.linspace(all_values.min(), all_values.max() + 1e-6, 25)
    for name in names:
        used = np.asarray(battery_used[name], dtype=float).ravel()
        ok = (
            np.asarray(successes[name], dtype=bool).ravel()
            if successes is not None
            else np.ones_like(used, dtype=bool)
        )
        episode = np.arange(used.size)
        ax_ep.plot(episode, used, color=colors[name], lw=0.8, alpha=0.5)
        ax_ep.scatter(episode[ok], used[ok], s=14, color=colors[name], label=name, zorder=3)
        ax_ep.scatter(
            episode[~ok], used[~ok], s=18, facecolors="none", edgecolors=colors[name], zorder=3
        )
        if ok.any():
            mean = used[ok].mean()
            ax_hist.hist(
                used[ok],
                bins=bins,
                color=colors[name],
                alpha=0.45,
                label=f"{name}: mean {mean:.1f} ({ok.sum()}/{ok.size})",
            )
            ax_hist.axvline(mean, color=colors[name], lw=2)
    if capacity is not None:
        ax_ep.axhline(capacity, color="black", ls=":", lw=1, label=f"capacity {capacity:g}")
    ax_ep.set(
        xlabel="test episode",
        ylabel="battery used (eq. 3 units)",
        title="per episode (hollow: failed)",
    )
    ax_ep.grid(alpha=0.3)
    ax_hist.set(
        xlabel="battery used (eq. 3 units)",
        ylabel="episodes",
        title="successful episodes" if successes is not None else "all episodes",
    )
    if ax_hist.get_legend_handles_labels()[0]:
        ax_hist.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)
    ax_ep.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
    fig.suptitle(title or "battery consumption with vs without the battery constraint", y=1.02)
    return save_figure(fig, path)
