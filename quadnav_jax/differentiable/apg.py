"""Analytic policy gradients (beyond the paper): the TD3 actor trained by backpropagating the cost
through the simulator, a third learner beside DDPG and TD3.

The actor is the same flax `Actor` as the run config's TD3 actor (layer sizes
`agent.actor_hidden_sizes`, observation divided by the env's `observation_scale`, tanh output), so
a run directory written here is loaded by `load_policy` and flown as controller `agent`.

The learner is `apg_learner.py`: its objective (eq. 3's battery drain plus a charge per metre
towards the goal, per control step), truncated segments of `apg.horizon` steps from the states
the policy reached, and clipped Adam. Gradients go through `flight_env` (rigid backend by
default: contact-free in the air and cheap on CPU; `apg.gradient_physics=mjx` uses the
contact-free MJX model). Periodic and final evaluations
fly the real env of the run config (MJX with contacts by default, terminations and all). Every
setting is a key `apg.*` of the run config; `out` (required) is the run directory:

    python -m quadnav_jax.differentiable.apg experiment=goalA out=/tmp/apg_goalA apg.iterations=400

Prints the time to solve (process start to the first evaluation with at least `solved_success`
success on `apg.eval_episodes` held-out real-env episodes), success and battery, then compares the
best actor (`agent`) and the actor at the end of training (`agent_final`, the last evaluation's)
with pid1, pid2 and straight_line on identical episodes (final_eval.json in the run dir).
"""

from __future__ import annotations

import time

PROCESS_START = time.perf_counter()  # before the heavy imports: time-to-solve counts them

import dataclasses  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any

import jax  # noqa: E402
import numpy as np  # noqa: E402

from quadnav_jax.agents.policy import make_policy_controller  # noqa: E402
from quadnav_jax.cli import check_output_paths, parse_command_line, run_main  # noqa: E402
from quadnav_jax.config import ConfigError, EnvConfig, RunConfig, to_dict  # noqa: E402
from quadnav_jax.controller_registry import AGENT_FINAL  # noqa: E402
from quadnav_jax.differentiable.apg_learner import train_apg  # noqa: E402
from quadnav_jax.envs.quadnav_env import QuadNavEnv  # noqa: E402
from quadnav_jax.evaluation.evaluator import evaluate_controllers  # noqa: E402
from quadnav_jax.physics.model import check_env_model
from quadnav_jax.runtime import configure_xla  # noqa: E402

# training: the run directory must be the one load_policy reads (config.json, checkpoints/best
# and checkpoints/final), and its writers live in training.checkpoint.
from quadnav_jax.training.checkpoint import save_best, save_final, save_run_config  # noqa: E402

PROG = "quadnav_jax.differentiable.apg"
KEYS = ("apg", "out", "seed", "eval_seed", "solved_success")
"""The config keys this tool reads (besides the experiment's env and agent.actor_hidden_sizes)."""
FINAL_CONTROLLERS = ("pid1", "pid2", "straight_line", "agent", AGENT_FINAL)
"""Controllers of the final evaluation, on identical episodes (`agent`: the best actor,
`agent_final`: the actor at the end of training)."""


def evaluate_actor(
    env: QuadNavEnv, agent_config: EnvConfig, actor_params: Any, key: jax.Array, num_episodes: int
) -> dict[str, float]:
    """Success rate and battery of the deterministic actor on `num_episodes` episodes of `env`
    (the real env: contacts and every termination)."""
    controller = make_policy_controller(actor_params, agent_config, env)
    episodes = jax.device_get(
        evaluate_controllers(env, {"agent": controller}, key, num_episodes)["agent"]
    )
    success = np.asarray(episodes.success)
    battery = np.asarray(episodes.battery_used)
    return {
        "success_rate": float(success.mean()),
        "battery_used_mean": float(battery.mean()),
        "battery_used_successful_mean": float(battery[success].mean()) if success.any() else None,
        "episode_return_mean": float(np.asarray(episodes.episode_return).mean()),
    }


def apg_run_config(run_config: RunConfig, out: Path) -> RunConfig:
    """The RunConfig written beside the actor: the composed one, run_dir set. Its agent section
    (TD3 actor sizes) is what `load_policy` rebuilds the actor from; the env is the real one."""
    return dataclasses.replace(run_config, run_dir=str(out), agent_run=str(out))


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command line: train, evaluate periodically in the real env, save, final comparison."""
    argv = list(sys.argv[1:] if argv is None else argv)
    run_config = parse_command_line(argv, PROG, __doc__, KEYS)
    configure_xla()  # before the backend starts: XLA reads its flags then
    # Entry-point layer: the final comparison is evaluate's own (its table and final_eval.json).
    from quadnav_jax.evaluate import evaluate_run_config, format_table

    if not run_config.out:
        raise ConfigError(
            f"{PROG} needs out=DIR: the run directory (config.json, checkpoints/best and "
            "checkpoints/final, apg.json)"
        )
    out = Path(run_config.out)
    check_output_paths(run_config, folders={"out": out})
    check_env_model(run_config.env)
    apg = run_config.apg
    run_config = apg_run_config(run_config, out)
    save_run_config(out, run_config)
    real_env = QuadNavEnv(run_config.env)
    # Held-out episodes: never the training resets, and not the final evaluation's either.
    held_out = jax.random.PRNGKey(run_config.eval_seed + 1)
    evaluations: list[dict[str, Any]] = []
    best: dict[str, Any] = {}
    solved: dict[str, Any] = {}

    def on_evaluation(iteration: int, actor_params: Any, row: dict) -> bool:
        summary = evaluate_actor(
            real_env, run_config.env, actor_params, held_out, apg.eval_episodes
        )
        wall = time.perf_counter() - PROCESS_START
        record = {
            "iteration": iteration,
            "transitions": row["transitions"],
            "wall_seconds": wall,
            **summary,
        }
        evaluations.append(record)
        battery = summary["battery_used_successful_mean"]
        print(
            f"eval @ iter {iteration:4d} ({row['transitions']} transitions, {wall:6.1f} s): "
            f"success {summary['success_rate']:.2f}, battery (successes) "
            f"{battery if battery is not None else float('nan'):.1f}, cost {row['cost']:.2f}",
            flush=True,
        )
        score = (summary["success_rate"], -(battery if battery is not None else np.inf))
        if not best or score > best["score"]:
            best.update(score=score, record=record)
            save_best(out, iteration, actor_params, {**record, "learner": "apg"})
        if not solved and summary["success_rate"] >= run_config.solved_success:
            solved.update(record)
            print(
                f"SOLVED: time-to-solve {wall:.1f} s (process start to first eval with >= "
                f"{run_config.solved_success:.0%} success), {row['transitions']} transitions",
                flush=True,
            )
            return apg.stop_on_solve
        over_time = apg.max_seconds and time.perf_counter() - PROCESS_START > apg.max_seconds
        return bool(over_time)

    final_params, history = train_apg(
        run_config,
        jax.random.PRNGKey(run_config.seed),
        on_evaluation,
        log_every=max(1, apg.eval_every // 5),
    )
    # Training stops right after an evaluation (the last iteration's, or one that asked to
    # stop), so the final actor is the one the last evaluation flew: its numbers go beside it.
    last = evaluations[-1]
    save_final(out, last["iteration"], final_params, {**last, "learner": "apg"})
    report = evaluate_run_config(
        run_config,
        controllers=list(FINAL_CONTROLLERS),
        out_dir=out,
        json_name="final_eval.json",
        env=real_env,
    )
    print(format_table(report))
    record = {
        "learner": "apg",
        "command": " ".join([f"python -m {PROG}", *argv]),
        "settings": to_dict(apg),
        "time_to_solve_seconds": solved.get("wall_seconds"),
        "transitions_to_solve": solved.get("transitions"),
        "best": best.get("record"),
        "final": last,
        "evaluations": evaluations,
        "history": history,
        "total_seconds": time.perf_counter() - PROCESS_START,
    }
    (out / "apg.json").write_text(json.dumps(record, indent=1))
    if solved:
        print(f"time-to-solve {solved['wall_seconds']:.1f} s, {solved['transitions']} transitions")
    else:
        print("not solved within the budget")
    print(
        f"wrote {out}/config.json, checkpoints/best, checkpoints/final, apg.json, final_eval.json"
    )
    return record


if __name__ == "__main__":
    run_main(main)
