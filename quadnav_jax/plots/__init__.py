"""Every figure of quadnav_jax, one function each, saved as PNG (matplotlib, Agg backend).

  * `plot_trajectories`: isometric and top view of a few episodes per controller (paper Figs. 3-4),
  * `plot_battery_boxplot`: battery used per controller on the same episodes (Fig. 6),
  * `plot_battery_comparison`: per-episode battery with vs without the constraint (Fig. 5),
  * `plot_test_curve`: periodic test return / success rate vs training episodes (Figs. 2 and 7),
  * `plot_evaluation`: the evaluator's figures of one run of `evaluate_controllers`.

Its modules (every function above is importable from `quadnav_jax.plots`): `style` (colours,
the PNG writer), `trajectories`, `battery`, `curves` and `evaluation`, one figure family each.

Inputs are plain arrays: a controller's episodes may be an EpisodeBatch or a mapping of its
fields (as `evaluation.io.load_trajectories` returns them), so figures can be redrawn from files.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only, never a window (CI, servers); before any module loads pyplot

from quadnav_jax.plots.battery import plot_battery_boxplot, plot_battery_comparison  # noqa: E402
from quadnav_jax.plots.curves import plot_test_curve  # noqa: E402
from quadnav_jax.plots.evaluation import plot_evaluation  # noqa: E402
from quadnav_jax.plots.style import controller_colors, save_figure  # noqa: E402
from quadnav_jax.plots.trajectories import plot_trajectories  # noqa: E402

__all__ = [
    "controller_colors",
    "plot_battery_boxplot",
    "plot_battery_comparison",
    "plot_evaluation",
    "plot_test_curve",
    "plot_trajectories",
    "save_figure",
]
