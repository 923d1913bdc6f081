"""`python -m quadnav_jax.train experiment=goalA [key=value ...]`: train, evaluate, compare.

Training is quadnav_jax.training.driver: the jitted blocks of quadnav_jax.training.loop (a block
of iterations, then the evaluation of the frozen policy on `eval_episodes` episodes, the best
kept, as in section 3.4; evaluations every `eval_every_episodes` episodes of the experiment's
expected length), logs and checkpoints; several seeds at once are training.seeds. At the end the best actor is evaluated on
`final_eval_episodes` episodes beside PID1, PID2 and the straight-line reference, on identical
episodes, into RUN_DIR/final_eval.json. `num_seeds > 1` trains the seeds at once with jax.vmap.

    python -m quadnav_jax.train experiment=goalA
    python -m quadnav_jax.train experiment=goalB algo=ddpg env.physics=rigid seed=3 run_dir=runs/b3
    python -m quadnav_jax.train resume=true run_dir=runs/b3 total_env_steps=400000

A resume keeps the run's saved config (experiment, algo and preset included); the command line may
change its budgets and switches only.
"""

from __future__ import annotations

import csv
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

PROCESS_START = time.time()


PROG = "quadnav_jax.train"
KEYS = (
    "seed",
    "num_seeds",
    "run_dir",
    "resume",
    "overwrite",
    "num_envs",
    "total_env_steps",
    "total_episodes",
    "eval_every_episodes",
    "eval_episodes",
    "final_eval_episodes",
    "solved_success",
    "target_success",
    "target_battery",
    "progress_bar",
    "compilation_cache_dir",
)
"""The run's keys its --help lists (the task is env.*, the learner agent.*)."""

EXIT_TERMINATED_EARLY = 128 + signal.SIGTERM
"""Exit code of a SIGTERM before training's own handler (which checkpoints) is installed."""


def _terminated_before_training(signum: int, frame: Any) -> None:
    """SIGTERM while the run is still being set up: say so, and exit non-zero (nothing to save)."""
    del frame
    print(
        f"quadnav_jax.train: terminated by signal {signum} before training started; "
        "no checkpoint was written",
        file=sys.stderr,
        flush=True,
    )
    sys.stdout.flush()
    # Not SystemExit: raised inside a garbage-collector callback or an import, it can be swallowed.
    os._exit(EXIT_TERMINATED_EARLY)


if __name__ == "__main__":  # before the slow imports below: a SIGTERM during them says so
    signal.signal(signal.SIGTERM, _terminated_before_training)
    # Before mujoco loads (physics.model below): training renders nothing.
    from quadnav_jax.runtime import skip_mujoco_rendering

    skip_mujoco_rendering()


import jax  # noqa: E402

from quadnav_jax.config import ConfigError, RunConfig, replace  # noqa: E402
from quadnav_jax.physics.model import check_env_model
from quadnav_jax.runtime import configure_xla, unroll_threefry_on_cpu  # noqa: E402


def resolve_run_dir(config: RunConfig) -> Path:
    """The run folder: run_dir, or runs/<name>-<algo>-s<seed> (numbered if it already exists)."""
    if config.run_dir:
        return Path(config.run_dir)
    base = Path("runs") / f"{config.name}-{config.agent.algo}-s{config.seed}"
    if config.resume or not base.exists():
        return base
    index = 1
    while Path(f"{base}-{index}").exists():
        index += 1
    return Path(f"{base}-{index}")


def check_resumable(run_dir: Path) -> None:
    """ConfigError saying what is missing or unreadable unless `run_dir` holds a run to resume:
    its folder, config.json and loop_state.json (both JSON objects)."""
    # Start-up time: hydra, orbax and the training modules load after the signal handler.
    from quadnav_jax.cli import check_run_folder
    from quadnav_jax.training import checkpoint

    check_run_folder(
        "resume=true run_dir", run_dir, (checkpoint.CONFIG_FILE, checkpoint.LOOP_STATE_FILE)
    )


def refuse_seed_batch_resume(run_dir: Path) -> None:
    """ConfigError if `run_dir` holds a num_seeds > 1 run: its seeds train in one program without
    checkpoints (no loop_state.json), so there is nothing to resume from."""
    # Start-up time: orbax and the training modules load after the signal handler is in place.
    from quadnav_jax.training import checkpoint

    if (
        not (run_dir / checkpoint.CONFIG_FILE).is_file()
        or (run_dir / checkpoint.LOOP_STATE_FILE).exists()
    ):
        return
    saved = load_saved_config(run_dir)
    if saved.num_seeds > 1:
        raise ConfigError(
            f"{run_dir} is a num_seeds={saved.num_seeds} run: those seeds train in "
            "one program without checkpoints, so it cannot resume; rerun it with "
            "overwrite=true, or train each seed alone (seed=N) to resume them"
        )


def load_saved_config(run_dir: Path) -> RunConfig:
    """The run's saved config; ConfigError naming config.json if it no longer validates."""
    # Start-up time: orbax and the training modules load after the signal handler is in place.
    from quadnav_jax.training import checkpoint

    try:
        return checkpoint.load_run_config(run_dir)
    except (ConfigError, TypeError) as err:
        raise ConfigError(
            f"{run_dir / checkpoint.CONFIG_FILE} is not a valid run config: {err}"
        ) from None


def resolve_resume(config: RunConfig, overrides: list[str]) -> RunConfig:
    """The config a command line runs: `config` itself, or on resume=true the run's saved config
    with `overrides` applied (budgets and switches), once its folder is checked to be resumable."""
    if not config.resume or config.brax.algorithm:  # a brax run has no resume
        return config
    # Start-up time: hydra, orbax and the training modules load after the signal handler.
    from quadnav_jax.cli import apply_overrides, check_output_paths
    from quadnav_jax.training import run_dir as run_folder

    if config.overwrite:
        raise ConfigError("resume=true and overwrite=true contradict each other: pass one of them")
    # Every input and output checked before anything is written or compiled.
    run_dir = resolve_run_dir(config)
    check_output_paths(config, folders={"run_dir": run_dir})
    refuse_seed_batch_resume(run_dir)
    check_resumable(run_dir)
    # The saved config is the base; the command line may only change budgets and switches.
    saved = load_saved_config(run_dir)
    resumed = apply_overrides(saved, overrides)
    run_folder.check_resume_shapes(saved, resumed)
    return resumed


def _device_summary() -> str:
    device = jax.devices()[0]
    return f"{jax.device_count()} x {device.platform}: {getattr(device, 'device_kind', device.platform)}"


def comparison_names(config: RunConfig, final_actor: bool) -> list[str]:
    """The controllers of a run's final comparison: the paper's baselines the config names, the
    best actor, the final one (`final_actor`: the run saved it) and the no-battery agent."""
    # Start-up time: the registry (checkpoints, the differentiable tools) loads only at the end.
    from quadnav_jax.controller_registry import AGENT_FINAL

    names = [c for c in ("pid1", "pid2", "straight_line") if c in config.controllers] + ["agent"]
    if final_actor:
        names.append(AGENT_FINAL)  # the registry gives it the best actor's compiled functions
    if config.nobattery_run:
        names.append("nobattery")
    return names


def final_comparison(config: RunConfig, run_dir: Path, env=None) -> dict[str, Any]:
    """The best actor (`agent`) and the final one (`agent_final`, where the run saved it) vs
    PID1, PID2, straight line (and the no-battery agent) on identical episodes."""
    # Start-up time: the evaluation entry point loads only for the final comparison.
    from quadnav_jax.envs import QuadNavEnv
    from quadnav_jax.evaluate import evaluate_run_config, format_table
    from quadnav_jax.training import checkpoint

    names = comparison_names(config, checkpoint.has_actor(run_dir, "final"))
    eval_config = replace(config, agent_run=str(run_dir), controllers=tuple(names))
    report = evaluate_run_config(
        eval_config, out_dir=run_dir, json_name="final_eval.json", env=env or QuadNavEnv(config.env)
    )
    print(format_table(report))
    return report


def compile_final_comparison(config: RunConfig) -> tuple[Any, Any]:
    """The env of `final_comparison(config, run_dir, env)` and its program, compiled from the
    actor's shapes (the actors do not exist yet): (env, the compile job that ran, or None where
    a controller cannot be built yet; the final comparison then says why). Training runs this on
    its compile thread after its own programs (`train_single(compile_after=)`): on the 2-core CPU
    the MJX comparison's compile (about 10 s) then overlaps the training blocks instead of
    following the solve."""
    # Start-up time: the registry, the env and the evaluator load on the compile thread.
    from quadnav_jax.controller_registry import (
        LEARNED_CONTROLLERS,
        build_controller,
        policy_controller,
    )
    from quadnav_jax.envs import QuadNavEnv
    from quadnav_jax.evaluation import compile_evaluation_ahead
    from quadnav_jax.training.checkpoint import abstract_actor

    env = QuadNavEnv(config.env)
    actor_spec = abstract_actor(config)
    controllers = {}
    for name in comparison_names(config, final_actor=True):
        if LEARNED_CONTROLLERS.get(name, ("",))[0] == "agent_run":  # this run's actors
            controllers[name] = policy_controller(actor_spec, config.env, env)
        else:
            try:
                controllers[name] = build_controller(name, config, env)
            except (ConfigError, OSError):
                return env, None
    compile_job = compile_evaluation_ahead(
        env, controllers, jax.random.PRNGKey(config.eval_seed), config.final_eval_episodes
    )
    compile_job()
    return env, compile_job


def held_out_success(report: dict[str, Any]) -> dict[str, float | None]:
    """{'agent': best actor's, 'agent_final': final actor's} success on the final comparison."""
    # Start-up time: the registry (checkpoints, the differentiable tools) loads only at the end.
    from quadnav_jax.controller_registry import AGENT_FINAL

    return {
        name: (report["controllers"].get(name) or {}).get("success_rate")
        for name in ("agent", AGENT_FINAL)
    }


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Entry point of `python -m quadnav_jax.train`. The run folder is locked for the whole run
    (a second run into it stops at once), an earlier run in it is replaced only with
    overwrite=true, and a resume keeps every array shape. An interrupted run saves its
    checkpoint and exits with 128 + the signal's number (130 for SIGINT, 143 for SIGTERM)."""
    # First: a SIGTERM during set-up would otherwise end the run silently (the driver installs
    # the handler that checkpoints once training starts).
    signal.signal(signal.SIGTERM, _terminated_before_training)
    configure_xla()  # before the backend starts: XLA reads its flags then
    unroll_threefry_on_cpu()  # the same random bits, smaller programs (runtime.py)
    # Bring up the accelerator (seconds on a GPU) while the config is composed and the rest imported.
    threading.Thread(target=jax.devices, daemon=True).start()
    # Start-up time: hydra, orbax and the training modules load while the accelerator comes up.
    from quadnav_jax.cli import check_output_paths, enable_compilation_cache, parse_command_line
    from quadnav_jax.training import run_dir as run_folder
    from quadnav_jax.training.programs import count_compile_work

    count_compile_work()
    # --help and --print-config (a resume's: the saved config) exit here, before anything is built.
    config = parse_command_line(argv, PROG, __doc__, KEYS, resolve=resolve_resume)
    run_dir = resolve_run_dir(config)
    if config.brax.algorithm:  # algo=brax_ppo | brax_sac: brax's trainer on the same env
        # Start-up time: brax's trainers load only for a brax run.
        from quadnav_jax.apps import train_brax

        return train_brax.run(config)
    check_output_paths(config, folders={"run_dir": run_dir})
    check_env_model(config.env)
    # Nothing is written into the run folder before every check above has passed.
    with run_folder.RunLock(run_dir):
        if not config.resume:
            run_folder.prepare_fresh(run_dir, config.overwrite)
        config = replace(config, run_dir=str(run_dir), overwrite=False)
        enable_compilation_cache(config)
        return _train(config, run_dir)


def _train(config: RunConfig, run_dir: Path) -> dict[str, Any]:
    """Train, compare with the baselines, write summary.json and the curve (under the lock)."""
    # Start-up time: the training modules load after the accelerator was asked to come up.
    from quadnav_jax.evaluation.late_job import LateJob
    from quadnav_jax.training import checkpoint
    from quadnav_jax.training.driver import train_single
    from quadnav_jax.training.seeds import train_seeds

    print(
        f"quadnav_jax.train: {config.name}, {config.agent.algo}, physics={config.env.physics}, "
        f"{config.num_envs} envs, seed {config.seed}, run_dir {run_dir}, devices {_device_summary()}"
    )
    if config.num_seeds > 1:
        checkpoint.save_run_config(run_dir, config)
        result = train_seeds(config, run_dir)
        # Start-up time: loaded only where several seeds are compared.
        from quadnav_jax.envs import QuadNavEnv

        reports, env = {}, QuadNavEnv(config.env)  # one env: every seed reuses one compiled rollout
        for seed in result["seeds"]:
            seed_config = checkpoint.load_run_config(run_dir / f"seed{seed}")
            reports[seed] = final_comparison(seed_config, run_dir / f"seed{seed}", env)
        result["final_eval"] = {str(k): v for k, v in reports.items()}
        result["held_out_success"] = {str(k): held_out_success(v) for k, v in reports.items()}
    else:
        # The final comparison is prepared on training's compile thread, if it gets there first.
        ahead = LateJob(lambda: compile_final_comparison(config), "preparing the final comparison")
        # Writes config.json once its state exists.
        result = train_single(config, run_dir, PROCESS_START, compile_after=ahead)
        if result["status"] == "interrupted":
            print(
                f"interrupted: checkpoint saved in {run_dir}; continue with resume=true run_dir={run_dir}"
            )
            checkpoint.write_json(run_dir / "summary.json", result)
            raise SystemExit(128 + int(result["signal"]))
        env, compiled = ahead.result() or (None, None)
        result["final_eval"] = final_comparison(config, run_dir, env)
        result["held_out_success"] = held_out_success(result["final_eval"])
        # Whether the final comparison ran the program compiled while training ran.
        result["final_comparison_compiled_ahead"] = bool(compiled and compiled.served)
    result["wall_s"] = time.time() - PROCESS_START
    checkpoint.write_json(run_dir / "summary.json", result)
    _plot_curve(run_dir, result)
    print(f"done in {result['wall_s']:.0f} s; results in {run_dir}")
    return result


def _plot_curve(run_dir: Path, result: dict) -> None:
    # Start-up time: matplotlib loads only when a curve is plotted.
    from quadnav_jax.plots import plot_test_curve

    curves = sorted(run_dir.glob("**/test_curve.csv"))
    rows = []
    for path in curves:
        with path.open() as handle:
            rows.extend(
                {k: (float(v) if k != "seed" else v) for k, v in row.items()}
                for row in csv.DictReader(handle)
            )
    if rows:
        plot_test_curve(
            rows, run_dir / "test_curve.png", group_key="seed" if "seed" in rows[0] else None
        )


if __name__ == "__main__":
    # Start-up time: cli (hydra) loads inside main, after the signal handler; here only to wrap it.
    from quadnav_jax.cli import run_main

    run_main(main)
