"""`python -m quadnav_jax.apps.train_brax experiment=goalA algo=brax_ppo`: brax's PPO or SAC, unchanged.

brax's own trainer (`algo=brax_ppo` or `algo=brax_sac`; options in `BraxConfig`) trains on the
same env as `python -m quadnav_jax.train`, wrapped by `quadnav_jax.envs.wrap_for_brax` (its
`wrap_env_fn`), with the brax-on-current-JAX shim applied around the call only. Every periodic
evaluation (brax's evaluator, `eval_episodes` episodes) is logged; the first at or above
`solved_success` gives the time to solve, counted from process start (imports and compilation
included, as for the project's learner). The run ends with the same final comparison as
`quadnav_jax.train`: the best policy (controller 'agent') and the final one ('agent_final')
beside PID1, PID2 and the straight line on `final_eval_episodes` identical episodes, into
RUN_DIR/final_eval.json.

    python -m quadnav_jax.apps.train_brax experiment=goalA algo=brax_sac env.physics=rigid

Two policies are kept, as `quadnav_jax.train` keeps `checkpoints/best` and `checkpoints/final`:
the final one (the parameters brax's trainer returns) and the best one, the parameters of the
periodic evaluation with the highest return (the project learner's rule; the evaluation before
training, of the untrained policy, is no candidate). No callback of brax's SAC sees the
parameters (PPO's `policy_params_fn` does, apart from the score), so both trainers write their
own per-evaluation checkpoints (PPO's `save_checkpoint_path`, SAC's `checkpoint_logdir`) into a
temporary folder, and the best one is read back from it. The final comparison flies the best
policy as 'agent' and the final one as 'agent_final' (the final one alone as 'agent' where no
evaluation during training kept parameters); the last line printed says which is which.
brax's network is not the project's `Actor`, so `agent_run=` cannot read a brax run.

RUN_DIR (default runs/<experiment>-brax_<algorithm>-s<seed>) holds config.json, params.pkl (brax's
`brax.io.model` format: the final policy), params_best.pkl (the same format: the best policy),
curve.csv, final_eval.json (+ trajectories, figures) and summary.json.
"""

from __future__ import annotations

import csv
import json
import math
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

PROCESS_START = time.time()

import jax

from quadnav_jax.apps.brax_compat import brax_on_current_jax
from quadnav_jax.cli import enable_compilation_cache, parse_command_line, run_main
from quadnav_jax.config import ConfigError, RunConfig, replace, to_dict
from quadnav_jax.control.base import Controller
from quadnav_jax.controller_registry import AGENT_FINAL, build_controllers
from quadnav_jax.envs import QuadNavEnv, wrap_for_brax
from quadnav_jax.evaluate import evaluate_run_config, format_table
from quadnav_jax.runtime import configure_xla

PROG = "quadnav_jax.apps.train_brax"
KEYS = (
    "brax",
    "seed",
    "run_dir",
    "num_envs",
    "eval_episodes",
    "final_eval_episodes",
    "solved_success",
)
"""The keys its --help lists (the task is env.*)."""
CHECKPOINT_ARGUMENT = {"ppo": "save_checkpoint_path", "sac": "checkpoint_logdir"}
"""The trainer's argument naming the folder of its per-evaluation checkpoints (one per evaluation
during training, `<step:012d>/`, the parameters that evaluation flew)."""
FINAL_PARAMS, BEST_PARAMS = "params.pkl", "params_best.pkl"
"""The final and the best policy's parameters in RUN_DIR (brax.io.model's format)."""
BASELINES = ("pid1", "pid2", "straight_line")
"""The controllers the final comparison puts beside the trained policy (as quadnav_jax.train does)."""


def resolve_run_dir(config: RunConfig) -> Path:
    """`run_dir` if set, else runs/<experiment>-brax_<algorithm>-s<seed>."""
    if config.run_dir:
        return Path(config.run_dir)
    return Path("runs") / f"{config.name}-brax_{config.brax.algorithm}-s{config.seed}"


def trainer(config: RunConfig) -> tuple[Callable[..., Any], dict[str, Any]]:
    """brax's train function for `config.brax.algorithm` and its keyword arguments."""
    brax = config.brax
    common = dict(
        num_timesteps=brax.num_timesteps,
        num_evals=brax.num_evals,
        num_eval_envs=config.eval_grid.episodes,
        episode_length=brax.episode_length or config.env.max_episode_steps,
        action_repeat=brax.action_repeat,
        num_envs=config.num_envs,
        learning_rate=brax.learning_rate,
        discounting=brax.discounting,
        reward_scaling=brax.reward_scaling,
        normalize_observations=brax.normalize_observations,
        batch_size=brax.batch_size,
        seed=config.seed,
        wrap_env_fn=wrap_for_brax,
        # Periodic evaluations fly the policy without its exploration noise, as the project's
        # learner's do (brax's default evaluates the stochastic policy).
        deterministic_eval=True,
    )
    if brax.algorithm == "ppo":
        from brax.training.agents.ppo import (
            train as ppo,  # brax's trainers load only for a brax run
        )

        return ppo.train, dict(
            common,
            unroll_length=brax.unroll_length,
            num_minibatches=brax.num_minibatches,
            num_updates_per_batch=brax.num_updates_per_batch,
            entropy_cost=brax.entropy_cost,
        )
    if brax.algorithm == "sac":
        from brax.training.agents.sac import (
            train as sac,  # brax's trainers load only for a brax run
        )

        return sac.train, dict(
            common,
            grad_updates_per_step=brax.grad_updates_per_step,
            min_replay_size=brax.min_replay_size,
            max_replay_size=brax.max_replay_size,
        )
    raise ConfigError("brax.algorithm is '': choose algo=brax_ppo or algo=brax_sac")


def policy_controller(make_inference_fn: Callable[..., Any], params: Any) -> Controller:
    """The trained brax policy (its deterministic action, already in [-1, 1]^3) as a Controller."""

    def act(params: Any, obs: jax.Array, state: Any, key: jax.Array):
        action, _ = make_inference_fn(params, deterministic=True)(obs, key)
        return action, state

    return Controller(params=params, init_state=lambda obs: (), act=act)


def best_evaluation(curve: Sequence[dict[str, float]], checkpoints: Path) -> dict[str, Any] | None:
    """The row of `curve` with the highest return among the evaluations whose parameters brax
    checkpointed under `checkpoints` (the first of equals), with those parameters under
    'params'; None when there is none."""
    best: dict[str, Any] | None = None
    for row in curve:
        saved = checkpoints / f"{int(row['transitions']):012d}"
        if not saved.is_dir() or math.isnan(row["return_mean"]):
            continue
        if best is None or row["return_mean"] > best["return_mean"]:
            best = dict(row, checkpoint=saved)
    if best is None:
        return None
    from brax.training import checkpoint  # brax's checkpoint reader loads only for a brax run

    # A tuple, as the trainers return their parameters (the reader gives a list).
    return dict(best, params=tuple(checkpoint.load(best.pop("checkpoint"))))


def train(config: RunConfig, env: QuadNavEnv | None = None) -> dict[str, Any]:
    """Train with brax's trainer; returns the summary (curve, time to solve), the final
    parameters and the best evaluation's (`best`: its curve row and 'params', or None)."""
    env = env or QuadNavEnv(config.env)
    train_fn, kwargs = trainer(config)
    curve: list[dict[str, float]] = []
    solved: dict[str, float] = {}
    started = time.time()

    def progress(num_steps: int, metrics: dict[str, Any]) -> None:
        success = float(metrics.get("eval/episode_success", float("nan")))
        row = dict(
            transitions=int(num_steps),
            seconds=time.time() - PROCESS_START,
            success_rate=success,
            return_mean=float(metrics.get("eval/episode_reward", float("nan"))),
            battery_used_mean=float(metrics.get("eval/episode_battery_drain", float("nan"))),
        )
        curve.append(row)
        if not solved and success >= config.solved_success:
            solved.update(time_to_solve_s=row["seconds"], transitions_to_solve=row["transitions"])
        print(
            f"{config.brax.algorithm} eval: {row['transitions']:>8} transitions, {row['seconds']:6.1f} s, "
            f"success {success:.2f}, return {row['return_mean']:.2f}",
            flush=True,
        )

    with tempfile.TemporaryDirectory(prefix="brax_evaluations_") as checkpoints:
        kwargs[CHECKPOINT_ARGUMENT[config.brax.algorithm]] = checkpoints
        with brax_on_current_jax():
            make_inference_fn, params, _ = train_fn(environment=env, progress_fn=progress, **kwargs)
        train_wall = time.time() - started
        best = best_evaluation(curve, Path(checkpoints))
    return dict(
        status="solved" if solved else "finished",
        algorithm=config.brax.algorithm,
        time_to_solve_s=solved.get("time_to_solve_s"),
        transitions_to_solve=solved.get("transitions_to_solve"),
        transitions=curve[-1]["transitions"] if curve else 0,
        train_wall_s=train_wall,
        curve=curve,
        make_inference_fn=make_inference_fn,
        params=params,
        best=best,
    )


def run(config: RunConfig) -> dict[str, Any]:
    """Train, save, and compare the policy with the baselines; the summary written to summary.json."""
    run_dir = resolve_run_dir(config)
    config = replace(config, run_dir=str(run_dir))
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.json").write_text(json.dumps(to_dict(config), indent=2))
    enable_compilation_cache(config)
    device = jax.devices()[0]
    print(
        f"quadnav_jax.apps.train_brax: {config.name}, brax {config.brax.algorithm}, "
        f"physics={config.env.physics}, {config.num_envs} envs, seed {config.seed}, run_dir {run_dir}, "
        f"device {device.platform}: {device.device_kind}"
    )
    env = QuadNavEnv(config.env)
    result = train(config, env)
    make_inference_fn, params = result.pop("make_inference_fn"), result.pop("params")
    best = result.pop("best")
    best_params = None if best is None else best.pop("params")
    from brax.io import model  # brax's own parameter file format

    model.save_params(str(run_dir / FINAL_PARAMS), params)
    if best_params is not None:
        model.save_params(str(run_dir / BEST_PARAMS), best_params)
    with (run_dir / "curve.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(
            handle, fieldnames=list(result["curve"][0]) if result["curve"] else ["transitions"]
        )
        writer.writeheader()
        writer.writerows(result["curve"])
    controllers = build_controllers([c for c in BASELINES if c in config.controllers], config, env)
    if best is None:
        controllers["agent"] = policy_controller(make_inference_fn, params)
        compared = f"agent = the final policy ({FINAL_PARAMS}; no evaluation during training)"
    else:
        controllers["agent"] = policy_controller(make_inference_fn, best_params)
        controllers[AGENT_FINAL] = policy_controller(make_inference_fn, params)
        compared = (
            f"agent = the best policy ({BEST_PARAMS}: return {best['return_mean']:.2f} at "
            f"{best['transitions']} transitions), {AGENT_FINAL} = the final one ({FINAL_PARAMS})"
        )
    eval_config = replace(config, controllers=tuple(controllers))
    report = evaluate_run_config(
        eval_config, controllers, out_dir=run_dir, json_name="final_eval.json", env=env
    )
    print(format_table(report))
    result.update(
        best_eval=best, compared=compared, final_eval=report, wall_s=time.time() - PROCESS_START
    )
    (run_dir / "summary.json").write_text(json.dumps(result, indent=2, default=float))
    solved = (
        "not solved"
        if result["time_to_solve_s"] is None
        else f"solved at {result['time_to_solve_s']:.1f} s ({result['transitions_to_solve']} transitions)"
    )
    print(f"done in {result['wall_s']:.0f} s, {solved}; results in {run_dir}")
    print(f"final comparison: {compared}")
    return result


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Entry point: hydra-style overrides, e.g. `experiment=goalA algo=brax_sac env.physics=rigid`."""
    configure_xla()  # before the backend starts: XLA reads its flags then
    return run(parse_command_line(argv, PROG, __doc__, KEYS))


if __name__ == "__main__":
    run_main(main)
