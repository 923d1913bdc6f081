"""The Python drivers of a training run: `train_single` (one seed: the jitted blocks of
`training.loop` called from Python, with checkpoints, resume, logs, a progress bar and early
stopping) and `train_seeds` (several seeds vmapped in one `make_train` program)."""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import math
import os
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
from quadnav_jax.config import RunConfig, replace
from quadnav_jax.runtime import fast_compile_options
from quadnav_jax.training import checkpoint, guard, run_log
from quadnav_jax.training.loop import (
    budget_iterations,
    eval_interval_iterations,
    in_graph_schedule,
    make_train,
    make_train_fns,
    split_seed_key,
)
from quadnav_jax.training.sharding import shard_for_devices

# Seconds JAX spends turning the Python functions into executables, from its jax.monitoring
# events, summed over threads (compiles overlap, so the sum can exceed the wall time they took).
COMPILE_EVENTS = {
    "/jax/core/compile/jaxpr_trace_duration": "tracing_s",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lowering_s",
    "/jax/core/compile/backend_compile_duration": "xla_compile_s",
    "/jax/compilation_cache/cache_retrieval_time_sec": "cache_load_s",
}
compile_work = dict.fromkeys(COMPILE_EVENTS.values(), 0.0)


def _count_compile_work(event: str, duration: float, **_: Any) -> None:
    """jax.monitoring listener: add a compile event's seconds to its part of `compile_work`."""
    if event in COMPILE_EVENTS:
        compile_work[COMPILE_EVENTS[event]] += duration


_listening = False


def count_compile_work() -> None:
    """Start summing JAX's compile events into `compile_work` (once per process; called by the
    entry point and by `train_single`, never on import)."""
    global _listening
    if not _listening:
        jax.monitoring.register_event_duration_secs_listener(_count_compile_work)
        _listening = True


def with_finiteness_check(run_iterations: Callable) -> Callable:
    """`run_iterations(carry, n) -> (carry, totals)` as `checked_block(carry, n) -> (carry,
    (totals, finite))`, `finite` saying whether the learner's parameters it leaves are finite
    (guard.finite_parameters): one program, so the NaN guard has no compile of its own."""

    def checked_block(carry: Any, count: Any) -> tuple[Any, tuple[dict, dict]]:
        carry, totals = run_iterations(carry, count)
        return carry, (totals, guard.finite_parameters(carry.learner))

    return checked_block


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
    config: RunConfig, run_dir: Path, process_start: float | None = None
) -> dict[str, Any]:
    """Train one seed: the jitted blocks of `make_train` (iterations, then the evaluation) driven
    from Python, with best-model selection, checkpoints (by iterations and by wall time), resume,
    logs and a progress bar; `process_start` (default: now) is when this process started. The
    run's config.json is written once the state exists (on resume: after the restore succeeded).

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
    init = jax.jit(fns.init)
    carry_spec = jax.eval_shape(init, key, hparams)
    place, run_iterations = shard_for_devices(
        carry_spec, with_finiteness_check(fns.run_iterations), config.num_envs
    )
    evaluate = jax.jit(fns.evaluate)
    count_spec = jax.ShapeDtypeStruct((), jnp.int32)
    # Compile init, the block and the evaluation on parallel threads (XLA compiles outside the
    # GIL): start-up then costs about the longest compile, not the sum. With few cores the
    # compiles slow each other down, so at most one thread per two cores; they are queued in the
    # order they are needed, so with one thread the evaluation compiles while the first blocks
    # train (it is needed only at the first evaluation). Each call first awaits its compile. The
    # block's AOT compile fills jit's cache. With rigid physics on one device, init (run once)
    # compiles with runtime.fast_compile_options (none once the entry point unrolled the Threefry
    # hash; bit-identical results, tested for rigid physics only), and init and the evaluation
    # run through their executables. The evaluation keeps XLA's default options: with the fast
    # ones a trained actor's returns differ in their last bit. Elsewhere the AOT compiles fill
    # jit's cache and the jitted calls reuse them.
    cores = (
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )
    compiling = concurrent.futures.ThreadPoolExecutor(min(3, max(1, cores // 2)))
    single_device = jax.device_count() == 1
    fast = single_device and config.env.physics == "rigid"
    quick = (fast_compile_options(jax.default_backend()) or None) if fast else None
    # Tracing and lowering are Python (under the GIL): one thread runs them in order ahead of
    # the compiles, so the block is traced while XLA compiles init.
    tracing = concurrent.futures.ThreadPoolExecutor(1)
    lowered = {}
    if not config.resume:
        lowered["init"] = tracing.submit(init.lower, key, hparams)
    lowered["block"] = tracing.submit(run_iterations.lower, carry_spec, count_spec)
    lowered["evaluate"] = tracing.submit(evaluate.lower, carry_spec.learner.actor_params, eval_key)
    tracing.shutdown(wait=False)
    options = {"init": quick}
    compiled = {
        name: compiling.submit(lambda name=name: lowered[name].result().compile(options.get(name)))
        for name in lowered
    }
    compiling.submit(checkpoint.orbax_checkpoint)  # imported before the first save needs it
    compiling.shutdown(wait=False)

    def call(name: str, jitted: Any, *args: Any) -> Any:
        """Program `name` on `args`: its compile awaited (normally long done), not redone."""
        executable = compiled[name].result()
        return executable(*args) if single_device else jitted(*args)

    def run_evaluation(actor_params) -> dict[str, float]:
        """The frozen policy on the periodic evaluation episodes."""
        summary = call("evaluate", evaluate, actor_params, eval_key)
        return {k: float(v) for k, v in jax.device_get(summary).items()}

    if config.resume:
        carry, loop = checkpoint.restore_latest(run_dir, carry_spec)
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
        carry = call("init", init, key, hparams)
    checkpoint.save_run_config(run_dir, config)
    carry = place(carry)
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
    last_save = time.time()

    # The best actor's checkpoint is written on a thread of its own: orbax takes ~0.2 s per
    # save, mostly waiting (~0.05 s of CPU), and on a fine evaluation grid the best improves
    # often. Writes keep their order; every latest checkpoint (the end of the run's included)
    # first waits for them (that wait is counted in checkpoint_seconds), and so does an error
    # that ends the loop, which stays the error raised (a failed write is noted on it).
    best_writer = concurrent.futures.ThreadPoolExecutor(1)
    best_writes: list[concurrent.futures.Future] = []

    def save_best_in_background(actor_params: Any, info: dict) -> None:
        # A host copy of its own: the next block donates the carry's buffers.
        params = jax.tree_util.tree_map(lambda x: np.array(x, copy=True), actor_params)
        best_writes.append(
            best_writer.submit(checkpoint.save_best, run_dir, loop.iteration, params, info)
        )

    def wait_for_best_writes() -> None:
        """Wait for the pending best-checkpoint writes, in order; a failed one raises here."""
        started = time.time()
        try:
            while best_writes:
                best_writes.pop(0).result()
        finally:
            loop.checkpoint_seconds += time.time() - started

    def save_latest() -> None:
        nonlocal last_save
        wait_for_best_writes()
        saving_started = time.time()
        loop.active_s = active_s()
        checkpoint.save_latest(run_dir, loop.iteration, carry, loop)
        loop.checkpoint_seconds += time.time() - saving_started
        last_save = time.time()

    def log_evaluation(summary: dict[str, float]) -> None:
        log.row(
            "test_curve",
            dict(
                episodes=loop.episodes,
                transitions=loop.transitions,
                return_mean=summary["eval_return"],
                success_rate=summary["eval_success"],
                battery_used_mean=summary["eval_battery"],
                wall_s=active_s(),
            ),
        )

    def budget_spent() -> bool:
        """Whether the transition (or episode) budget is used up."""
        if total_iterations:
            return loop.iteration >= total_iterations
        return loop.episodes >= config.total_episodes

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
                seconds_left = config.checkpoint_every_seconds - (time.time() - last_save)
                per_second = loop.timed_iterations / max(loop.train_seconds, 1e-9)
                stop_at = min(
                    stop_at, loop.iteration + max(1, math.ceil(seconds_left * per_second))
                )
            count = int(stop_at - loop.iteration)
            started = time.time()
            compiled["block"].result()
            carry, block_out = run_iterations(carry, np.int32(count))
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
                eval_started = time.time()
                summary = run_evaluation(carry.learner.actor_params)
                last_evaluation = (loop.iteration, summary)
                loop.eval_seconds += time.time() - eval_started
                loop.evaluations += 1
                log_evaluation(summary)
                if summary["eval_return"] > loop.best_return:
                    loop.best_return, loop.best_success = (
                        summary["eval_return"],
                        summary["eval_success"],
                    )
                    save_best_in_background(
                        carry.learner.actor_params,
                        dict(summary, episodes=loop.episodes, transitions=loop.transitions),
                    )
                if (
                    loop.time_to_solve_s is None
                    and summary["eval_success"] >= config.solved_success
                ):
                    loop.time_to_solve_s = active_s()
                    loop.first_solved_transitions = loop.transitions
                bar.write(
                    f"eval @ {loop.episodes} episodes: return {summary['eval_return']:.2f}, "
                    f"success {summary['eval_success']:.0%}, battery {summary['eval_battery']:.1f}",
                    file=sys.stdout,
                )
                if config.target_success > 0 and summary["eval_success"] >= config.target_success:
                    status = "solved"
                    break
            if (
                loop.iteration % config.checkpoint_every_iterations == 0
                or time.time() - last_save >= config.checkpoint_every_seconds
            ):
                save_latest()
            if stop.signal is not None:
                status = "interrupted"
                break
    except BaseException as error:
        # The best actor so far reaches the disk before the error leaves, and the error is what
        # the user sees: a write that failed meanwhile would otherwise replace it.
        for write in best_writes:
            if (write_error := write.exception()) is not None:
                error.add_note(f"writing the best checkpoint also failed: {write_error!r}")
        raise
    finally:
        bar.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        best_writer.shutdown(wait=False)  # no more writes; save_latest awaits the pending ones
    save_latest()
    if (
        loop.evaluations == 0
        or status != "interrupted"
        and not (run_dir / checkpoint.BEST_FILE).exists()
    ):
        summary = run_evaluation(
            carry.learner.actor_params
        )  # the end-of-run evaluation: a curve row too
        last_evaluation = (loop.iteration, summary)
        loop.evaluations += 1
        log_evaluation(summary)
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


def _next_multiple(value: int, step: int) -> int:
    """The smallest multiple of `step` above `value`."""
    return (value // step + 1) * step


def train_seeds(config: RunConfig, run_dir: Path) -> dict[str, Any]:
    """Train `num_seeds` seeds at once: jax.jit(jax.vmap(make_train(config)))(keys)."""
    seeds = [config.seed + i for i in range(config.num_seeds)]
    keys = jnp.stack([jax.random.PRNGKey(s) for s in seeds])
    print(f"training seeds {seeds} together (vmapped, in-graph evaluation)")
    per_iteration = config.num_envs * config.env_steps_per_iteration
    interval, num_evals = in_graph_schedule(config, per_iteration)
    total = interval * num_evals * per_iteration  # what make_train runs, per seed
    bar = tqdm(
        total=total,
        unit=" steps/seed",
        disable=not config.progress_bar,
        dynamic_ncols=True,
        file=sys.stdout,
        mininterval=1.0 if sys.stdout.isatty() else 15.0,
    )

    def progress(transitions, success):  # called from the device after each in-graph evaluation
        done = int(np.max(transitions))
        bar.update(max(0, done - bar.n))
        bar.set_postfix(
            eval_success=" ".join(f"{v:.2f}" for v in np.atleast_1d(success)), refresh=False
        )

    started = time.time()
    try:
        # The hyperparameters as an argument shared by the seeds: a new tau reuses the program.
        train = jax.jit(jax.vmap(make_train(config, progress), in_axes=(0, None)))
        out = jax.block_until_ready(train(keys, Hyperparams.from_config(config.agent)))
    finally:
        bar.close()
    wall = time.time() - started
    out = jax.device_get(out)
    for index, seed in enumerate(seeds):
        seed_dir = run_dir / f"seed{seed}"
        checkpoint.save_run_config(
            seed_dir, replace(config, seed=seed, num_seeds=1, run_dir=str(seed_dir))
        )
        params = jax.tree_util.tree_map(lambda x, i=index: x[i], out["best_actor_params"])
        checkpoint.save_best(
            seed_dir, 0, params, dict(best_eval_return=float(out["best_eval_return"][index]))
        )
        curve = {k: np.asarray(v[index]) for k, v in out["curve"].items()}
        # The actor at the end of training: the curve's last evaluation flew this very actor.
        final = jax.tree_util.tree_map(lambda x, i=index: x[i], out["final_actor_params"])
        checkpoint.save_final(
            seed_dir,
            interval * num_evals,
            final,
            dict(
                episodes=int(curve["episodes"][-1]),
                transitions=int(curve["transitions"][-1]),
                **{k: float(curve[k][-1]) for k in ("eval_return", "eval_success", "eval_battery")},
            ),
        )
        with (seed_dir / "test_curve.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(
                [
                    "episodes",
                    "transitions",
                    "return_mean",
                    "success_rate",
                    "battery_used_mean",
                    "seed",
                ]
            )
            for row in zip(
                curve["episodes"],
                curve["transitions"],
                curve["eval_return"],
                curve["eval_success"],
                curve["eval_battery"],
            ):
                writer.writerow(
                    [int(row[0]), int(row[1]), float(row[2]), float(row[3]), float(row[4]), seed]
                )
    return dict(
        status="finished",
        seeds=seeds,
        train_wall_s=wall,
        episodes=[int(e) for e in out["episodes"]],
    )
