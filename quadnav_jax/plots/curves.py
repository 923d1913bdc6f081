"""Periodic test return and success rate of the frozen policy vs training episodes (Figs. 2
and 7), from records or a run's test_curve.csv."""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from quadnav_jax.plots.style import (
    save_figure,
)


def _read_records(records: Sequence[Mapping[str, Any]] | str | os.PathLike) -> list[dict[str, Any]]:
    """Rows of a CSV file (numbers parsed) or a list of dicts, as a list of dicts."""
    if isinstance(records, (str, os.PathLike)):
        with open(records, newline="") as f:
            rows = list(csv.DictReader(f))

        def number(value: str) -> Any:
            try:
                return float(value)
            except (TypeError, ValueError):
                return value

        return [{k: number(v) for k, v in row.items()} for row in rows]
    return [dict(r) for r in records]


def plot_test_curve(
    records: Sequence[Mapping[str, Any]] | str | os.PathLike,
    path: str | os.PathLike,
    x_key: str = "episodes",
    return_key: str = "return_mean",
    success_key: str | None = "success_rate",
    group_key: str | None = "seed",
    mark_x: float | None = None,
    mark_label: str = "best model",
    title: str | None = None,
) -> Path:
    """Test return (and success rate) of the frozen policy vs training episodes (Figs. 2 and 7).

    `records` is a list of dicts or a CSV file with one row per periodic evaluation. Rows with a
    `group_key` (e.g. seed) draw one thin line per group plus their mean; a missing success
    column leaves out the lower panel. `mark_x` draws a vertical line (e.g. the chosen model).
    """
    rows = _read_records(records)
    if not rows:
        raise ValueError("plot_test_curve needs at least one evaluation record")
    for key in (x_key, return_key):
        if key not in rows[0]:
            raise KeyError(f"records have no {key!r} column; columns: {sorted(rows[0])}")
    panels = [return_key] + ([success_key] if success_key and success_key in rows[0] else [])
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(8, 3.2 * len(panels)), sharex=True, squeeze=False
    )
    grouped = group_key is not None and group_key in rows[0]
    groups = sorted({float(r[group_key]) for r in rows}) if grouped else [None]
    for ax, key in zip(axes[:, 0], panels):
        curves = {}
        for group in groups:
            mine = sorted(
                (r for r in rows if not grouped or float(r[group_key]) == group),
                key=lambda r: float(r[x_key]),
            )
            x = np.array([float(r[x_key]) for r in mine])
            y = np.array([float(r[key]) for r in mine])
            curves[group] = (x, y)
            several = len(groups) > 1
            label = f"{group_key} {group:g}" if several else None
            ax.plot(
                x,
                y,
                marker="o",
                ms=3,
                lw=1.0 if several else 1.8,
                alpha=0.5 if several else 1.0,
                label=label,
            )
        if len(groups) > 1:
            # Seeds are evaluated at different episode counts: average them on a shared grid.
            lo = max(c[0].min() for c in curves.values())
            hi = min(c[0].max() for c in curves.values())
            grid = np.unique(np.concatenate([c[0] for c in curves.values()]))
            grid = grid[(grid >= lo) & (grid <= hi)]
            if grid.size:
                mean = np.mean([np.interp(grid, x, y) for x, y in curves.values()], axis=0)
                ax.plot(grid, mean, color="black", lw=2.2, label=f"mean over {group_key}s")
        if mark_x is not None:
            ax.axvline(mark_x, color="tab:red", ls="--", lw=1.2, label=mark_label)
        if len(groups) > 1 or mark_x is not None:
            ax.legend(fontsize=8, ncol=2)
        ax.set_ylabel(key.replace("_", " "))
        ax.grid(alpha=0.3)
    if success_key in panels:
        axes[panels.index(success_key), 0].set_ylim(-0.05, 1.05)
    axes[-1, 0].set_xlabel(x_key.replace("_", " "))
    fig.suptitle(title or "test curve of the frozen policy")
    return save_figure(fig, path)
