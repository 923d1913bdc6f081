"""What every figure shares: the PNG writer, the colours of controllers, start, goal and
failures, and reading a field of a controller's episodes."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

DPI = 130
START_COLOR = "black"
GOAL_COLOR = "tab:red"
FAILURE_COLOR = "tab:red"


def episode_field(episodes: Any, name: str) -> np.ndarray:
    """A field of an EpisodeBatch or of a {field: array} mapping, as numpy."""
    value = episodes[name] if isinstance(episodes, Mapping) else getattr(episodes, name)
    return np.asarray(value)


def controller_colors(names: Iterable[str]) -> dict[str, Any]:
    """A fixed colour per controller, in order (tab10; the goal's red is skipped)."""
    palette = [c for i, c in enumerate(plt.get_cmap("tab10").colors) if i != 3]
    return {name: palette[i % len(palette)] for i, name in enumerate(names)}


def save_figure(fig: plt.Figure, path: str | os.PathLike) -> Path:
    """Write `fig` as a PNG at `path` (folders made), close it, return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path
