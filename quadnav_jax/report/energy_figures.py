"""The energy study's figures (docs/energy.md): level-flight power against speed, and each
controller's speed profile. Both are drawn from data files only (the validation's curve JSON,
the evaluations' trajectories), so the report can redraw them at any time."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from quadnav_jax.plots import save_figure  # noqa: E402
from quadnav_jax.report.energy_markdown import POWER_FIGURE, SPEED_FIGURE  # noqa: E402
from quadnav_jax.report.figures import stamp_png  # noqa: E402

MOVING = 1.0  # m/s: below this, energy per metre is not drawn (it diverges at hover)


def plot_power_curve(curve: Mapping[str, Any], path: str | os.PathLike) -> Path:
    """Electrical power and energy per metre against speed: the closed form as a line, the
    simulator's flown points as dots, hover power and the least-energy speed marked.

    `curve` is the validation's curve (benchmarks/energy_validation.py --curve-json): keys
    `closed_form` and `simulator` ({speed_mps, power_w} lists), `hover_power_w`,
    `least_energy_speed_mps`, `least_energy_j_per_m`, `least_power_speed_mps`, `least_power_w`.
    """
    model_v = np.asarray(curve["closed_form"]["speed_mps"], float)
    model_p = np.asarray(curve["closed_form"]["power_w"], float)
    sim_v = np.asarray(curve["simulator"]["speed_mps"], float)
    sim_p = np.asarray(curve["simulator"]["power_w"], float)
    v_star, e_star = curve["least_energy_speed_mps"], curve["least_energy_j_per_m"]
    figure, (power_axes, energy_axes) = plt.subplots(1, 2, figsize=(10, 4))
    power_axes.plot(model_v, model_p, label="closed form")
    power_axes.plot(sim_v, sim_p, "o", label="simulator")
    power_axes.axhline(
        curve["hover_power_w"],
        color="grey",
        linestyle="--",
        label=f"hover, {curve['hover_power_w']:.0f} W",
    )
    if curve.get("least_power_speed_mps") is not None:
        power_axes.plot(
            [curve["least_power_speed_mps"]],
            [curve["least_power_w"]],
            "v",
            color="black",
            label=f"least power, {curve['least_power_speed_mps']:.1f} m/s",
        )
    power_axes.set(xlabel="speed (m/s)", ylabel="electrical power (W)", title="level flight")
    moving_model, moving_sim = model_v > MOVING, sim_v > MOVING
    energy_axes.plot(
        model_v[moving_model], model_p[moving_model] / model_v[moving_model], label="closed form"
    )
    energy_axes.plot(
        sim_v[moving_sim], sim_p[moving_sim] / sim_v[moving_sim], "o", label="simulator"
    )
    energy_axes.axvline(
        v_star, color="grey", linestyle=":", label=f"least energy, {v_star:.1f} m/s"
    )
    energy_axes.set(
        xlabel="speed (m/s)",
        ylabel="energy per metre (J/m)",
        title="energy per metre",
        ylim=(0, 4 * e_star),
    )
    for axes in (power_axes, energy_axes):
        axes.legend()
        axes.grid(alpha=0.3)
    figure.tight_layout()
    return save_figure(figure, path)


def plot_speed_profiles(
    profiles: Mapping[str, tuple[np.ndarray, np.ndarray]],
    path: str | os.PathLike,
    least_energy_speed: float | None = None,
) -> Path:
    """Speed against time, one line per controller: `profiles[label] = (time_s, speed_mps)`
    (a median over the episodes that reached the goal, or one plan's profile); the least-energy
    speed as a dotted line."""
    figure, axes = plt.subplots(figsize=(10, 4))
    for label, (time, speed) in profiles.items():
        axes.plot(time, speed, label=label)
    if least_energy_speed is not None:
        axes.axhline(
            least_energy_speed,
            color="grey",
            linestyle=":",
            label=f"least-energy speed, {least_energy_speed:.1f} m/s",
        )
    axes.set(
        xlabel="time (s)",
        ylabel="speed (m/s)",
        title="speed profile (median over the episodes that reached the goal)",
    )
    axes.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside, not over
    axes.grid(alpha=0.3)
    figure.tight_layout()
    return save_figure(figure, path)


def _profile_label(label: str, profile: Mapping[str, Any]) -> str:
    """The legend entry: the controller, and how many episodes its median is over."""
    if "episodes" not in profile:  # one plan, no episodes
        return label
    return f"{label} ({profile['episodes']} of {profile['episodes_flown']} episodes)"


def make_energy_figures(
    study: Mapping[str, Any], out: Path, command: str, results: dict
) -> list[str]:
    """Draw the energy figures the study's files allow into `out`, record each in
    results['figures'] (stamped with `command`); returns the file names drawn."""
    if study.get("status") != "ok":
        return []
    drawn = []

    def record(path: Path, title: str, caption: str, sources: list[str]) -> None:
        stamp_png(path, command, caption)
        results["figures"][path.name] = {
            "title": title,
            "caption": caption,
            "sources": sources,
            "command": command,
        }
        drawn.append(path.name)

    curve = study.get("validation")
    if curve:
        path = plot_power_curve(curve, out / POWER_FIGURE)
        record(
            path,
            "Energy model: power against speed",
            "Level-flight electrical power (left) and energy per metre (right) against speed: "
            "closed form and the simulator's flown points; hover power and the least-energy "
            "speed marked.",
            [curve["source"]],
        )
    else:
        results.setdefault("missing_figures", []).append(f"{POWER_FIGURE}: no validation curve")
    bound = study.get("lower_bound") or {}
    profiles = {
        _profile_label(label, p): (np.asarray(p["time_s"]), np.asarray(p["speed_mps"]))
        for label, p in study["profiles"].items()
    }
    path = plot_speed_profiles(
        profiles, out / SPEED_FIGURE, bound.get("analytic_least_energy_speed_mps")
    )
    record(
        path,
        "Energy study: speed profiles",
        "Speed against time per controller over the episodes that reached the goal (every "
        "seed pooled; the legend says how many of the episodes flown): the median over those "
        "still flying, up to the step at which half of them have ended. Failed episodes are "
        "left out (a seed that did not learn hovers until the time limit). The lower bound's "
        "optimised plan as lower_bound.json gives its speeds.",
        [study["folder"]],
    )
    return drawn
