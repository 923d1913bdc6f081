"""`python -m quadnav_jax.evaluate`: compare controllers on identical episodes (paper section 4.3).

    python -m quadnav_jax.evaluate experiment=goalA controllers=[pid1,pid2,straight_line] out=DIR
    python -m quadnav_jax.evaluate experiment=goalA controllers=[agent,pid1] agent_run=RUN_DIR eval_seed=7
    python -m quadnav_jax.evaluate experiment=goalA controllers=[agent,agent_final] agent_run=RUN_DIR

Runs `final_eval_episodes` episodes of every controller (same reset keys, so same initial states,
goals and vehicle noise), prints a table and writes DIR/eval.json (summary per controller plus
metadata), DIR/trajectories.npz (`<controller>/<field>` arrays) and the PNG figures of
quadnav_jax.plots.
An empty `out` means runs/eval-<experiment name>. `agent` flies the run's best actor (its best
periodic evaluation), `agent_final` its actor at the end of training.
"""

from __future__ import annotations

import datetime
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import jax

from quadnav_jax.cli import (
    check_output_paths,
    check_run_folder,
    enable_compilation_cache,
    parse_command_line,
    run_main,
)
from quadnav_jax.config import EnvConfig, RunConfig, to_dict
from quadnav_jax.control.base import Controller
from quadnav_jax.controller_registry import (
    LEARNED_CONTROLLERS,
    build_controllers,
    check_controller_names,
)
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.evaluation.evaluator import evaluate_controllers
from quadnav_jax.evaluation.io import save_json, save_trajectories
from quadnav_jax.evaluation.metrics import summarize_episodes
from quadnav_jax.physics.model import check_env_model
from quadnav_jax.runtime import configure_xla

PROG = "quadnav_jax.evaluate"
KEYS = (
    "controllers",
    "agent_run",
    "nobattery_run",
    "pid_tuned_path",
    "final_eval_episodes",
    "eval_seed",
    "out",
    "compilation_cache_dir",
)
"""The keys its --help lists (the episodes are the experiment's env.*)."""
REFERENCE_CONTROLLER = "straight_line"
"""Battery reference of the ratio column (docs/task.md "Baselines": the straight line at the
limit is near-optimal)."""


def default_out_dir(run_config: RunConfig) -> Path:
    """The output folder: `out` if set, else runs/eval-<experiment name>."""
    return Path(run_config.out) if run_config.out else Path("runs") / f"eval-{run_config.name}"


def artifact_prefix(json_name: str) -> str:
    """File-name prefix of an evaluation's npz and PNGs: '' for eval.json, 'final_eval_' for
    final_eval.json, so a final evaluation and a later one can share a run directory."""
    stem = Path(json_name).stem
    return "" if stem == "eval" else f"{stem}_"


def device_description() -> str:
    """Platform and kind of the default JAX device, e.g. 'cpu: cpu' or 'gpu: NVIDIA H100'."""
    device = jax.devices()[0]
    return f"{device.platform}: {device.device_kind}"


def trajectory_metadata(cfg: EnvConfig) -> dict[str, Any]:
    """The env settings that eq. 3 and eq. 4 need to be recomputed from trajectories.npz."""
    keys = (
        "control_period",
        "goal_radius",
        "battery_capacity",
        "battery_exponent",
        "battery_velocity",
        "progress_weight",
        "battery_reward_divisor",
        "battery_in_reward",
        "goal_reward",
        "crash_penalty",
        "out_of_bounds_penalty",
    )
    return {key: getattr(cfg, key) for key in keys}


def evaluate_run_config(
    run_config: RunConfig,
    controllers: Sequence[str] | Mapping[str, Controller] | None = None,
    out_dir: str | Path | None = None,
    json_name: str = "eval.json",
    env: QuadNavEnv | None = None,
    plots: bool = True,
) -> dict[str, Any]:
    """Evaluate `controllers` (names for the registry, or ready {name: Controller}; default
    run_config.controllers) on run_config.final_eval_episodes identical episodes seeded by
    eval_seed; write `json_name`, the trajectories and the figures into `out_dir`; return the JSON."""
    if controllers is None:
        controllers = run_config.controllers
    if not isinstance(controllers, Mapping):
        controllers = check_controller_names(controllers)  # a typo fails before the env is built
    env = env or QuadNavEnv(run_config.env)
    if not isinstance(controllers, Mapping):
        controllers = build_controllers(controllers, run_config, env)
    out_dir = Path(out_dir) if out_dir is not None else default_out_dir(run_config)
    num_episodes = run_config.final_eval_episodes
    results = evaluate_controllers(
        env, controllers, jax.random.PRNGKey(run_config.eval_seed), num_episodes=num_episodes
    )
    # Keep the caller's order (jit returns dicts with sorted keys).
    results = {name: jax.device_get(results[name]) for name in controllers}

    cfg = env.config
    reference = None
    if REFERENCE_CONTROLLER in results:
        reference = summarize_episodes(results[REFERENCE_CONTROLLER], cfg.control_period)[
            "battery_used_mean"
        ]
    summaries = {}
    for name, batch in results.items():
        summaries[name] = summarize_episodes(batch, cfg.control_period, reference)
        summaries[name].setdefault("battery_ratio_to_reference", None)  # same keys in every file

    prefix = artifact_prefix(json_name)
    files = {
        "trajectories": save_trajectories(
            out_dir / f"{prefix}trajectories.npz", results, metadata=trajectory_metadata(cfg)
        )
    }
    if plots:
        from quadnav_jax import plots as figures  # matplotlib only when figures are drawn

        files.update(
            figures.plot_evaluation(
                results,
                out_dir,
                prefix=prefix,
                goal_radius=cfg.goal_radius,
                capacity=cfg.battery_capacity,
                reference=reference,
                title=f"{run_config.name}, {num_episodes} episodes",
            )
        )
    report = {
        "experiment": run_config.name,
        "eval_seed": run_config.eval_seed,
        "num_episodes": num_episodes,
        "max_episode_steps": cfg.max_episode_steps,
        "control_period": cfg.control_period,
        "jax_version": jax.__version__,
        "device": device_description(),
        "created_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "agent_run": run_config.agent_run,
        "nobattery_run": run_config.nobattery_run,
        "battery_reference": (
            {"controller": REFERENCE_CONTROLLER, "battery_used_mean": reference}
            if REFERENCE_CONTROLLER in results
            else None
        ),
        "controllers": summaries,
        "files": {key: path.name for key, path in files.items()},
        "env": to_dict(cfg),
    }
    save_json(out_dir / json_name, report)
    return report


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.0f}%"


def _number(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def format_table(report: Mapping[str, Any]) -> str:
    """The evaluation report as a fixed-width text table, one row per controller."""
    reference = report.get("battery_reference")
    ratio_header = f"vs {reference['controller']}" if reference else "vs reference"
    header = (
        "controller",
        "success [95% CI]",
        "battery used (successes)",
        ratio_header,
        "time to goal (s)",
        "failures",
    )
    rows = []
    for name, s in report["controllers"].items():
        low, high = s["success_rate_ci95"]
        battery = (
            "-"
            if s["battery_used_mean"] is None
            else f"{s['battery_used_mean']:.1f} +- {s['battery_used_std']:.1f}"
        )
        ratio = s.get("battery_ratio_to_reference")
        failures = (
            ", ".join(
                f"{reason} {count}"
                for reason, count in s["terminations"].items()
                if count and reason != "success"
            )
            or "none"
        )
        rows.append(
            (
                name,
                f"{_percent(s['success_rate'])} [{_percent(low)}, {_percent(high)}]",
                battery,
                "-" if ratio is None else f"{ratio:.3f}",
                _number(s["time_to_goal_mean"], 2),
                failures,
            )
        )
    widths = [max(len(str(row[i])) for row in [header, *rows]) for i in range(len(header))]
    line = lambda row: "  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip()  # noqa: E731
    title = (
        f"{report['experiment']}: {report['num_episodes']} episodes per controller, "
        f"eval_seed={report['eval_seed']}, device {report['device']}"
    )
    return "\n".join([title, line(header), line(["-" * w for w in widths]), *map(line, rows)])


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Entry point: compose the config from `argv` (hydra overrides), evaluate, print, write."""
    configure_xla()  # before the backend starts: XLA reads its flags then
    run_config = parse_command_line(argv, PROG, __doc__, KEYS)
    out_dir = default_out_dir(run_config)
    check_output_paths(run_config, folders={"out": out_dir})
    check_env_model(run_config.env)
    for name in check_controller_names(run_config.controllers):
        key = LEARNED_CONTROLLERS[name][0] if name in LEARNED_CONTROLLERS else None
        if key and getattr(run_config, key):
            # The folder only: its files are the registry's to read (before any compile, too).
            check_run_folder(key, getattr(run_config, key), ())
    enable_compilation_cache(run_config)
    report = evaluate_run_config(run_config, out_dir=out_dir)
    print(format_table(report))
    print(
        f"wrote {out_dir / 'eval.json'}, "
        + ", ".join(str(out_dir / f) for f in report["files"].values())
    )
    return report


if __name__ == "__main__":
    run_main(main)
