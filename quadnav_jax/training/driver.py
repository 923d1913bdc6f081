"""The Python driver of a one-seed training run: `train_single` calls the jitted blocks of
`training.loop` (compiled by `training.programs`) from Python, with best-model selection,
checkpoints (`training.loop_checkpoints`), resume, logs, a progress bar and early stopping.
Several seeds at once are `training.seeds.train_seeds`."""

from __future__ import annotations

import dataclasses
import math
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from quadnav_jax.agents import Hyperparams
from quadnav_jax.config import RunConfig
from quadnav_jax.training import checkpoint, guard, run_log
from quadnav_jax.training.loop import (
    budget_iterations,
    eval_interval_iterations,
    make_train_fns,
    split_seed_key,
)
from quadnav_jax.training.loop_checkpoints import LoopCheckpoints
from quadnav_jax.training.programs import (
    RunPrograms,
    compile_after_due,
    compile_work,
    count_compile_work,
)
from quadnav_jax.training.selection import improves, reaches_target


class _StopFlag:
    """Set by SIGINT/SIGTERM: the loop checkpoints and stops at the end of the block."""

    def __init__(self):
        self.signal: int | None = None

    def __call__(self, signum, frame):
        del frame
        if self.signal is not None:  # a second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.signal = signum


def train_single(
    config: RunConfig,
    run_dir: Path,
    process_start: float | None = None,
    compile_after: Callable[[], Any] | None = None,
) -> dict[str, Any]:
    """Train one seed: the jitted blocks of `make_train` (iterations, then the evaluation) driven
    from Python, with best-model selection, checkpoints (by iterations and by wall time), resume,
    logs and a progress bar; `process_start` (default: now) is when this process started. The
    run's config.json is written once the state exists (on resume: after the restore succeeded).
    `compile_after` is a job (a compile of what follows training) for the compile thread, after
    the run's own programs.

    The time to solve counts the run's active time: every process's wall time from its start,
    up to its last checkpoint for the processes before a resume (what a killed process did after
    its last checkpoint is redone, so counted once)."""
    process_start = time.time() if process_start is None else process_start
    count_compile_work()
    if config.resume:  # a damaged checkpoint stops the run before anything compiles
        checkpoint.verified_loop_state(run_dir)
    setup_started = time.time()
    fns = make_train_fns(config)
    per_iteration = fns.transitions_per_iteration
    key, eval_key = split_seed_key(jax.random.PRNGKey(config.seed))  # make_train's derivation
    hparams = Hyperparams.from_config(
        config.agent
    )  # arguments, not constants: a new tau reuses the programs
    programs = RunPrograms(config, fns, key, eval_key, hparams, compile_after)
    if config.resume:
        carry, loop = checkpoint.restore_latest(run_dir, programs.carry_spec)
        # The command line's values of the traced hyperparameters hold from here on (no recompile).
        carry = carry.replace(
            learner=carry.learner.replace(hparams=jax.tree.map(jnp.copy, hparams))
        )
        dropped = run_log.truncate_logs(run_dir, loop.transitions)
        print(
            f"resumed {run_dir} at iteration {loop.iteration} ({loop.transitions} transitions)"
            + (f"; {dropped} log rows after it dropped" if dropped else "")
        )
    else:
        loop = checkpoint.LoopState()
        carry = programs.initial_carry(key, hparams)
    checkpoint.save_run_config(run_dir, config)
    carry = programs.place(carry)
    log = run_log.RunLog(run_dir, loop.transitions if config.resume else None)
    earlier_active_s = loop.active_s  # the processes before this one

    def active_s() -> float:
        return earlier_active_s + time.time() - process_start

    # Where the wall time goes before the first block (the time-to-solve benchmark prints it).
    loop.startup_s = setup_started - process_start
    loop.setup_s = time.time() - setup_started
    total_iterations = budget_iterations(config, per_iteration)
    eval_interval = eval_interval_iterations(config, per_iteration)
    if total_iterations and total_iterations < eval_interval:
        print(
            f"warning: the budget ({total_iterations} iterations) is shorter than the evaluation "
            f"interval ({eval_interval} iterations, eval_every_episodes={config.eval_grid.every_episodes}): "
            "test_curve.csv gets only the end-of-run evaluation"
        )
    bar = tqdm(
        total=total_iterations * per_iteration if total_iterations else config.total_episodes,
        initial=loop.transitions if total_iterations else loop.episodes,
        unit=" steps" if total_iterations else " episodes",
        disable=not config.progress_bar,
        dynamic_ncols=True,
        file=sys.stdout,
        mininterval=1.0 if sys.stdout.isatty() else 15.0,
    )
    stop = _StopFlag()
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    status = "finished"
    last_evaluation: tuple[int, dict[str, float]] | None = None  # (iteration, summary)
    first_block = True  # of this process (a resumed run compiles again)
    saves = LoopCheckpoints(run_dir, loop, active_s)

    def log_evaluation(summary: dict[str, float], episodes: int, transitions: int) -> None:
        log.row(
            "test_curve",
            dict(
                episodes=episodes,
                transitions=transitions,
                return_mean=summary["eval_return"],
                success_rate=summary["eval_success"],
                battery_used_mean=summary["eval_battery"],
                wall_s=active_s(),
            ),
        )

    def budget_fraction() -> float:
        """The fraction of the transition (or episode) budget used so far."""
        if total_iterations:
            return loop.iteration / total_iterations
        return loop.episodes / config.total_episodes

    def budget_spent() -> bool:
        """Whether the transition (or episode) budget is used up."""
        return budget_fraction() >= 1.0

    def start_compile_after_if_due() -> None:
        """Queue the final comparison's compile once `compile_after_due` (a pool that defers it:
        with few cores it would take the training blocks' cores before the run has solved)."""
        if compile_after_due(loop.time_to_solve_s is not None, budget_fraction()):
            programs.start_compile_after()

    # Actors of the evaluation grid not evaluated yet. The evaluation compiles on the compile
    # thread while the first blocks train; rather than wait for it, training goes on and the
    # actors of the grid points it passed are evaluated, in order, once it is ready (a host copy
    # of each: the next block donates the carry). Each evaluation's result is the same as at its
    # grid point; only when the run learns it is later.
    pending: list[_PendingEvaluation] = []

    def evaluate_pending() -> bool:
        """Evaluate the pending actors in order; True (the rest dropped) at one that stops."""
        nonlocal last_evaluation
        while pending:
            actor = pending.pop(0)
            eval_started = time.time()
            summary = programs.evaluate_policy(actor.actor_params, eval_key)
            last_evaluation = (actor.iteration, summary)
            loop.eval_seconds += time.time() - eval_started
            loop.evaluations += 1
            log_evaluation(summary, actor.episodes, actor.transitions)
            if improves(config.best_actor_by, summary, loop.best_evaluation()):
                loop.best_return = summary["eval_return"]
                loop.best_success = summary["eval_success"]
                loop.best_battery = summary["eval_battery"]
                saves.save_best_in_background(
                    actor.iteration,
                    actor.actor_params,
                    dict(summary, episodes=actor.episodes, transitions=actor.transitions),
                )
            if loop.time_to_solve_s is None and summary["eval_success"] >= config.solved_success:
                loop.time_to_solve_s = active_s()
                loop.first_solved_transitions = actor.transitions
                start_compile_after_if_due()
            stops = reaches_target(config.target_success, config.target_battery, summary)
            # At the target success but above the battery target (the same rule without its
            # battery condition): say why the run goes on, rather than leave it to be guessed.
            too_costly = not stops and reaches_target(config.target_success, 0.0, summary)
            bar.write(
                f"eval @ {actor.episodes} episodes: return {summary['eval_return']:.2f}, "
                f"success {summary['eval_success']:.0%}, battery {summary['eval_battery']:.1f}"
                + (
                    f" (above target_battery={config.target_battery:g}: training goes on)"
                    if too_costly
                    else ""
                ),
                file=sys.stdout,
            )
            if stops:
                pending.clear()
                return True
        return False

    start_compile_after_if_due()  # a resumed run may be past it already
    try:
        while not budget_spent():
            # A block runs to the next evaluation, checkpoint or budget end (one program for any
            # length); the first is one iteration, so its compile wait is not mixed into a rate.
            # It also ends about when the next checkpoint by wall time is due.
            stop_at = min(
                _next_multiple(loop.iteration, eval_interval),
                _next_multiple(loop.iteration, config.checkpoint_every_iterations),
                total_iterations or math.inf,
                loop.iteration + 1 if first_block else math.inf,
            )
            if loop.timed_iterations:
                seconds_left = config.checkpoint_every_seconds - (time.time() - saves.last_save)
                per_second = loop.timed_iterations / max(loop.train_seconds, 1e-9)
                stop_at = min(
                    stop_at, loop.iteration + max(1, math.ceil(seconds_left * per_second))
                )
            count = int(stop_at - loop.iteration)
            started = time.time()
            carry, block_out = programs.run_block(carry, count)
            totals, finite = jax.device_get(block_out)
            totals = {k: float(v) for k, v in totals.items()}
            guard.raise_if_nonfinite(totals, finite, loop.iteration + 1, loop.iteration + count)
            elapsed = time.time() - started
            if first_block:  # awaited the compile: not a rate
                loop.first_iteration_s, first_block = elapsed, False
            else:
                loop.train_seconds += elapsed
                loop.timed_iterations += count
            loop.iteration += count
            loop.transitions += count * per_iteration
            finished = int(totals["episodes"])
            loop.episodes += finished
            loop.successes += int(totals["successes"])
            loop.recent_episodes.append(finished)
            loop.recent_successes.append(int(totals["successes"]))
            start_compile_after_if_due()
            row = run_log.metrics_row(
                loop,
                totals,
                count,
                per_iteration * count / max(elapsed, 1e-9),
                config.updates_per_iteration * count / max(elapsed, 1e-9),
            )
            log.row("metrics", row)
            bar.set_postfix(
                episodes=loop.episodes,
                success=f"{row['train_success_rate_rolling']:.2f}",
                steps_per_s=f"{row['env_steps_per_s']:.0f}",
                refresh=False,
            )
            bar.update(count * per_iteration if total_iterations else finished)

            if (
                loop.iteration % eval_interval == 0 or budget_spent()
            ):  # the grid, and the last actor
                # A host copy of its own (also what a best checkpoint writes): the next block
                # donates the carry's buffers.
                actor_params = jax.tree.map(
                    lambda x: np.array(x, copy=True), carry.learner.actor_params
                )
                pending.append(
                    _PendingEvaluation(
                        loop.iteration, loop.episodes, loop.transitions, actor_params
                    )
                )
            checkpoint_due = (
                loop.iteration % config.checkpoint_every_iterations == 0
                or time.time() - saves.last_save >= config.checkpoint_every_seconds
            )
            # Waited for at the budget's end, before a checkpoint (the saved state then holds
            # every evaluation up to it) and before an interrupted run stops.
            must_evaluate = budget_spent() or checkpoint_due or stop.signal is not None
            if pending and (must_evaluate or programs.evaluation_compiled()):
                if evaluate_pending():
                    status = "solved"
                    break
            if checkpoint_due:
                saves.save_latest(carry)
            if stop.signal is not None:
                status = "interrupted"
                break
    except BaseException as error:
        # The best actor so far reaches the disk before the error leaves, and the error is what
        # the user sees: a write that failed meanwhile would otherwise replace it.
        saves.note_failed_writes(error)
        raise
    finally:
        if status != "solved" and not budget_spent():  # interrupted, or an error on its way out
            programs.cancel_compile_after()  # not started yet: the process need not wait for it
        bar.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        saves.close()
    saves.save_latest(carry)
    if (
        loop.evaluations == 0
        or status != "interrupted"
        and not (run_dir / checkpoint.BEST_FILE).exists()
    ):
        # The end-of-run evaluation: a curve row too.
        summary = programs.evaluate_policy(carry.learner.actor_params, eval_key)
        last_evaluation = (loop.iteration, summary)
        loop.evaluations += 1
        log_evaluation(summary, loop.episodes, loop.transitions)
        checkpoint.save_best(
            run_dir,
            loop.iteration,
            carry.learner.actor_params,
            dict(summary, episodes=loop.episodes, transitions=loop.transitions),
        )
    if status != "interrupted":  # a resumed run trains on: its end is not this process's
        final_info: dict[str, Any] = dict(episodes=loop.episodes, transitions=loop.transitions)
        if last_evaluation is not None and last_evaluation[0] == loop.iteration:
            final_info.update(last_evaluation[1])  # the periodic evaluation of this very actor
        checkpoint.save_final(run_dir, loop.iteration, carry.learner.actor_params, final_info)
    log.close()
    seconds = max(loop.train_seconds, 1e-9)
    rates = dict(
        env_steps_per_s=loop.timed_iterations * per_iteration / seconds,
        updates_per_s=loop.timed_iterations * config.updates_per_iteration / seconds,
    )
    state = {
        k: v
        for k, v in dataclasses.asdict(loop).items()
        if k not in ("checkpoint_sha256", "recent_episodes", "recent_successes")
    }
    # This process's compile work, before the final comparison.
    return dict(
        state, **rates, compile_work_s=dict(compile_work), status=status, signal=stop.signal
    )


@dataclasses.dataclass(frozen=True)
class _PendingEvaluation:
    """An actor of the evaluation grid waiting for the evaluation's compile: where it was taken
    (iteration, episodes, transitions) and its parameters, on the host."""

    iteration: int
    episodes: int
    transitions: int
    actor_params: Any


def _next_multiple(value: int, step: int) -> int:
    """The smallest multiple of `step` above `value`."""
    return (value // step + 1) * step
