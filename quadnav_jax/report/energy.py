"""The energy study's numbers (docs/energy.md, "The study"), read from the folder that
benchmarks/energy_study.sh writes:

  validation.json (or validation.txt)  the level-flight power curve of the validation
  seed<S>/trajectories.npz             agent, nobattery, pid2, straight_line on identical episodes
  straight_line_least_energy/          the straight line at the least-energy speed (one evaluation)
  lower_bound.json                     the optimised open-loop plans, the best one replayed

Per controller and seed: success rate, and over the successful episodes the battery used, the
electrical energy (J drawn, summed over the steps), the time to goal and the mean cruise speed
(the mean speed over the middle half of the path flown); then the mean over seeds with a 95%
bootstrap interval (stats.seed_statistic). The answer compares the two agents paired: per seed,
the mean difference in energy over the episodes both completed, then over seeds.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from quadnav_jax.evaluation.io import load_trajectories
from quadnav_jax.evaluation.metrics import bootstrap_ci
from quadnav_jax.report.runs import read_json
from quadnav_jax.report.stats import finite, seed_statistic

ENERGY_FOLDER = "energy"  # under report.extras, where energy_study.sh writes (results/energy)
STUDY_COMMAND = "SEEDS=5 bash benchmarks/energy_study.sh"
LEAST_ENERGY_RUN = "straight_line_least_energy"
# (controller name in trajectories.npz, row label), in table order.
SEED_CONTROLLERS = (
    ("agent", "battery-aware agent"),
    ("nobattery", "no-battery agent"),
    ("pid2", "PID2"),
    ("straight_line", "straight line at the limit"),
)
LEAST_ENERGY_LABEL = "straight line at the least-energy speed"
CRUISE = (0.25, 0.75)  # the middle half of the path: acceleration and arrival left out
METRICS = ("battery_used", "electrical_energy_kj", "time_to_goal_s", "cruise_speed_mps")


def middle_half_speed(step_lengths: np.ndarray, speeds: np.ndarray) -> float:
    """Mean speed over the steps that start within the middle half of the path ([T] each: the
    distance covered in each step, the speed at its end); NaN for a path of zero length."""
    total = float(np.sum(step_lengths))
    if total <= 0:
        return float("nan")
    start_fraction = (np.cumsum(step_lengths) - step_lengths) / total
    chosen = (start_fraction >= CRUISE[0]) & (start_fraction <= CRUISE[1])
    return float(np.mean(speeds[chosen])) if np.any(chosen) else float("nan")


def episode_metrics(episodes: Mapping[str, np.ndarray], control_period: float) -> dict[str, Any]:
    """Per episode ([N] each): success, battery used, electrical energy (kJ; NaN where it was not
    recorded), time to goal (s), cruise speed (m/s)."""
    alive = np.asarray(episodes["alive"]) > 0
    if "electrical_energy" in episodes:
        joules = np.where(alive, np.asarray(episodes["electrical_energy"], float), 0.0).sum(1)
    else:  # an evaluation from before the field was recorded
        joules = np.full(alive.shape[0], np.nan)
    speeds = np.linalg.norm(np.asarray(episodes["end_of_step_velocity"], float), axis=-1)
    position = np.asarray(episodes["position"], float)
    step_lengths = np.linalg.norm(np.diff(position, axis=1), axis=-1) * alive
    cruise = [middle_half_speed(step_lengths[i], speeds[i] * alive[i]) for i in range(len(alive))]
    return {
        "success": np.asarray(episodes["success"], bool),
        "battery_used": np.asarray(episodes["battery_used"], float),
        "electrical_energy_kj": joules / 1000.0,
        "time_to_goal_s": np.asarray(episodes["length"], float) * control_period,
        "cruise_speed_mps": np.asarray(cruise),
    }


def _successful_mean(values: np.ndarray, success: np.ndarray) -> float | None:
    chosen = values[success]
    chosen = chosen[np.isfinite(chosen)]
    return float(chosen.mean()) if chosen.size else None


def _controller_row(per_seed: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Seed statistics of one controller from its per-seed episode metrics."""
    row = {
        "success_rate": seed_statistic({s: float(m["success"].mean()) for s, m in per_seed.items()})
    }
    for metric in METRICS:
        row[metric] = seed_statistic(
            {s: _successful_mean(m[metric], m["success"]) for s, m in per_seed.items()}
        )
    return row


def _episode_row(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """One evaluation's statistics, the interval a bootstrap over its episodes."""

    def over_episodes(values: np.ndarray) -> dict[str, Any]:
        values = values[np.isfinite(values)]
        if not values.size:
            return {"mean": None, "ci95": None, "interval": None}
        interval = bootstrap_ci(values)
        return {
            "mean": interval.estimate,
            "ci95": [interval.low, interval.high],
            "interval": "95% bootstrap over episodes",
        }

    success = metrics["success"]
    row = {"success_rate": over_episodes(success.astype(float))}
    row.update({m: over_episodes(metrics[m][success]) for m in METRICS})
    return row


def median_speed_profile(
    episodes: Sequence[Mapping[str, np.ndarray]], control_period: float
) -> dict[str, Any]:
    """Speed at the end of each control step over the episodes that reached the goal (of every
    seed pooled): the median over those still flying, up to the last step at which at least half
    of them are; with how many episodes that is, of how many. A failed episode is left out: it
    mostly hovers until the time limit, and pooled with the others it would drag the median of a
    controller whose seeds partly failed to zero."""
    speeds = np.concatenate(
        [np.linalg.norm(np.asarray(e["end_of_step_velocity"], float), axis=-1) for e in episodes]
    )
    alive = np.concatenate([np.asarray(e["alive"]) > 0 for e in episodes])
    success = np.concatenate([np.asarray(e["success"], bool) for e in episodes])
    speeds, flying = speeds[success], alive[success]
    time, median = [], []
    for t in range(flying.shape[1] if success.any() else 0):
        if flying[:, t].sum() * 2 < flying.shape[0]:
            break
        time.append((t + 1) * control_period)
        median.append(float(np.median(speeds[flying[:, t], t])))
    return {
        "time_s": time,
        "speed_mps": median,
        "episodes": int(success.sum()),
        "episodes_flown": int(success.size),
    }


def _answer(per_seed: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> dict[str, Any]:
    """Battery-aware minus no-battery energy, per seed over the episodes both completed."""
    recorded = all(
        np.any(np.isfinite(m[c]["electrical_energy_kj"]))
        for m in per_seed.values()
        for c in ("agent", "nobattery")
    )
    metric = "electrical_energy_kj" if recorded else "battery_used"
    differences, references = {}, {}
    for seed, metrics in per_seed.items():
        agent, nobattery = metrics["agent"], metrics["nobattery"]
        both = agent["success"] & nobattery["success"]
        if np.any(both):
            differences[seed] = float(np.mean(agent[metric][both] - nobattery[metric][both]))
            references[seed] = float(np.mean(nobattery[metric][both]))
    stat = seed_statistic(differences)
    relative = None
    if stat["mean"] is not None:
        relative = stat["mean"] / float(np.mean(list(references.values())))
    if stat["mean"] is None:
        verdict = "no common success"
    elif stat["ci95"] is None:
        verdict = "one seed"  # no interval over seeds
    elif stat["ci95"][1] < 0:
        verdict = "less"
    elif stat["ci95"][0] > 0:
        verdict = "more"
    else:
        verdict = "no measurable difference"
    return {"metric": metric, "difference": stat, "relative": relative, "verdict": verdict}


def read_validation(folder: Path) -> dict[str, Any] | None:
    """The validation's curve: validation.json (energy_validation --curve-json), else the points
    parsed from the printed validation.txt (the closed form then only at the flown speeds)."""
    curve = read_json(folder / "validation.json")
    if curve is not None:
        return {**curve, "source": str(folder / "validation.json")}
    path = folder / "validation.txt"
    if not path.is_file():
        return None
    text = path.read_text()
    number = r"([-+]?[\d.]+|nan)"
    rows = re.findall(rf"^\s*{number}\s+{number}\s+{number}\s+{number}\s+[-+][\d.]+%", text, re.M)
    hover = re.search(rf"hover: simulator {number} W, momentum theory {number} W", text)
    optima = re.search(
        rf"least power {number} W at {number} m/s; least energy per metre {number} J/m at "
        rf"{number} m/s",
        text,
    )
    if not rows or hover is None or optima is None:
        return None
    table = np.asarray(rows, float)
    return {
        "closed_form": {"speed_mps": table[:, 1].tolist(), "power_w": table[:, 3].tolist()},
        "simulator": {"speed_mps": table[:, 1].tolist(), "power_w": table[:, 2].tolist()},
        "hover_power_w": float(hover.group(2)),
        "hover_sim_power_w": float(hover.group(1)),
        "least_power_w": float(optima.group(1)),
        "least_power_speed_mps": float(optima.group(2)),
        "least_energy_j_per_m": float(optima.group(3)),
        "least_energy_speed_mps": float(optima.group(4)),
        "source": str(path),
    }


def read_lower_bound(path: Path, control_period: float) -> dict[str, Any] | None:
    """The best plan of benchmarks/energy_lower_bound.py replayed in the real env, with the cruise
    speed of its speed profile and the analytic least-energy speed it is compared with."""
    try:
        entries = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(entries, list):
        return None
    best = next((e for e in entries if isinstance(e, dict) and e.get("start") == "best"), None)
    if best is None:
        return None
    replay = best.get("real_env_lower_bound") or {}
    plan = next((e for e in entries if e.get("start") == best.get("from")), {})
    steps = plan.get("steps_to_goal") or replay.get("steps")
    profile = np.asarray(plan.get("speed_profile_mps") or [], float)[: steps or None]
    cruise = middle_half_speed(profile * control_period, profile) if profile.size else None
    return {
        "success": replay.get("success") if isinstance(replay.get("success"), bool) else None,
        "battery_used": finite(replay.get("battery_used")),
        "time_to_goal_s": replay["steps"] * control_period if replay.get("success") else None,
        "cruise_speed_mps": finite(cruise),
        "analytic_least_energy_speed_mps": finite(best.get("analytic_least_energy_speed_mps")),
        "from": best.get("from"),
        "speed_profile_mps": profile.tolist(),
        "source": str(path),
    }


def summarize_energy_study(folder: str | Path) -> dict[str, Any]:
    """Every number of the energy section, or {'status': 'not run'} without the study's files."""
    folder = Path(folder)
    seed_dirs = sorted(
        (p for p in folder.glob("seed*") if (p / "trajectories.npz").is_file()),
        key=lambda p: int(re.sub(r"\D", "", p.name) or 0),
    )
    if not seed_dirs:
        return {"status": "not run", "folder": str(folder)}
    evaluation = read_json(seed_dirs[0] / "eval.json") or {}
    per_seed, episodes = {}, {name: [] for name, _ in SEED_CONTROLLERS}
    control_period = None
    for path in seed_dirs:
        data = load_trajectories(path / "trajectories.npz")
        control_period = float(data["meta"]["control_period"])
        per_seed[path.name] = {
            name: episode_metrics(data[name], control_period)
            for name, _ in SEED_CONTROLLERS
            if name in data
        }
        for name in per_seed[path.name]:
            episodes[name].append(data[name])
    rows = {
        label: _controller_row({s: m[name] for s, m in per_seed.items() if name in m})
        for name, label in SEED_CONTROLLERS
        if episodes[name]
    }
    profiles = {
        label: median_speed_profile(episodes[name], control_period)
        for name, label in SEED_CONTROLLERS
        if episodes[name]
    }
    least = folder / LEAST_ENERGY_RUN / "trajectories.npz"
    if least.is_file():
        data = load_trajectories(least)
        rows[LEAST_ENERGY_LABEL] = _episode_row(
            episode_metrics(data["straight_line"], control_period)
        )
        profiles[LEAST_ENERGY_LABEL] = median_speed_profile([data["straight_line"]], control_period)
    bound = read_lower_bound(folder / "lower_bound.json", control_period)
    if bound and bound["speed_profile_mps"]:
        speeds = bound["speed_profile_mps"]
        profiles["lower bound (plan)"] = {
            "time_s": [(t + 1) * control_period for t in range(len(speeds))],
            "speed_mps": speeds,
        }
    paired = all({"agent", "nobattery"} <= set(m) for m in per_seed.values())
    return {
        "status": "ok",
        "folder": str(folder),
        "seeds": list(per_seed),
        "episodes_per_seed": evaluation.get("num_episodes"),
        "physics": (evaluation.get("env") or {}).get("physics"),
        "device": evaluation.get("device"),
        "created_utc": evaluation.get("created_utc"),
        "control_period": control_period,
        "controllers": rows,
        "lower_bound": bound,
        "answer": _answer(per_seed) if paired else None,
        "validation": read_validation(folder),
        "profiles": profiles,
    }
