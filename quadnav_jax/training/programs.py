"""The programs of a one-seed training run (`driver.train_single`): init, the checked block of
iterations and the periodic evaluation, compiled on threads ahead of their first use, and the
seconds JAX spends compiling, counted from its monitoring events."""

from __future__ import annotations

import concurrent.futures
import os
import sys
import threading
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from quadnav_jax.agents import Hyperparams
from quadnav_jax.config import RunConfig
from quadnav_jax.runtime import fast_compile_options
from quadnav_jax.training import checkpoint, guard
from quadnav_jax.training.loop import TrainFns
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


def compile_after_due(solved: bool, budget_spent: float) -> bool:
    """Whether a run whose pool defers `compile_after` should start it now: once the run has
    solved (what follows is the battery target or the budget's end, minutes on such a machine,
    and the time to solve no longer depends on the cores training gets), or once half its
    budget is spent (a run that has not solved then still has it compiled before its end)."""
    return solved or budget_spent >= 0.5


def _at_lowest_priority(job: Callable[[], Any]) -> Any:
    """`job()` with the calling thread at nice 19 (Linux: a thread's own priority; elsewhere, or
    where not permitted, at the priority it has). The thread stays there: only the compile pool's
    last job runs it, and an unprivileged thread cannot raise its priority back."""
    if sys.platform == "linux":
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
        except OSError:
            pass
    return job()


class RunPrograms:
    """A one-seed run's jitted programs, their compiles started on threads at construction:
    init (not compiled on resume), the checked block of iterations (on the run's devices, with
    `place` putting a carry there) and the periodic evaluation of the frozen policy; then the
    caller's `compile_after` job (the final comparison's compile), while the blocks train: at
    once where the compile pool has threads to spare, else once the driver calls
    `start_compile_after` (`compile_after_due`)."""

    def __init__(
        self,
        config: RunConfig,
        fns: TrainFns,
        key: jax.Array,
        eval_key: jax.Array,
        hparams: Hyperparams,
        compile_after: Callable[[], Any] | None = None,
    ) -> None:
        self.init = jax.jit(fns.init)
        self.carry_spec = jax.eval_shape(self.init, key, hparams)
        self.place, self.block = shard_for_devices(
            self.carry_spec, with_finiteness_check(fns.run_iterations), config.num_envs
        )
        self.evaluate = jax.jit(fns.evaluate)
        count_spec = jax.ShapeDtypeStruct((), jnp.int32)
        # Compile init, the block and the evaluation on parallel threads (XLA compiles outside
        # the GIL): start-up then costs about the longest compile, not the sum. With few cores
        # the compiles slow each other down, so at most one thread per two cores; they are
        # queued in the order they are needed, so with one thread the evaluation compiles while
        # the first blocks train (the driver evaluates the grid's first actors once it is ready:
        # `evaluation_compiled`). Each call first awaits its compile. The block's AOT compile
        # fills jit's cache. With rigid physics on one device, init (run once) compiles with
        # runtime.fast_compile_options (none once the entry point unrolled the Threefry hash;
        # bit-identical results, tested for rigid physics only), and init and the evaluation
        # run through their executables. The evaluation keeps XLA's default options: with the
        # fast ones a trained actor's returns differ in their last bit. Elsewhere the AOT
        # compiles fill jit's cache and the jitted calls reuse them.
        cores = (
            len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else os.cpu_count() or 1
        )
        threads = min(3, max(1, cores // 2))
        compiling = concurrent.futures.ThreadPoolExecutor(threads)
        self.single_device = jax.device_count() == 1
        fast = self.single_device and config.env.physics == "rigid"
        quick = (fast_compile_options(jax.default_backend()) or None) if fast else None
        # Tracing and lowering are Python (under the GIL): one thread runs them in order ahead
        # of the compiles, so the block is traced while XLA compiles init.
        tracing = concurrent.futures.ThreadPoolExecutor(1)
        lowered = {}
        if not config.resume:
            lowered["init"] = tracing.submit(self.init.lower, key, hparams)
        lowered["block"] = tracing.submit(self.block.lower, self.carry_spec, count_spec)
        lowered["evaluate"] = tracing.submit(
            self.evaluate.lower, self.carry_spec.learner.actor_params, eval_key
        )
        tracing.shutdown(wait=False)
        options = {"init": quick}
        self._compiled = {
            name: compiling.submit(
                lambda name=name: lowered[name].result().compile(options.get(name))
            )
            for name in lowered
        }
        compiling.submit(checkpoint.orbax_checkpoint)  # imported before the first save needs it
        # Last in the queue: what follows training (the final comparison), compiled while the
        # blocks train, so that it is ready when training ends; at the lowest CPU priority, so
        # that it takes only what the blocks leave idle. Only the calling thread's priority can
        # be lowered, not that of XLA's compile workers, which took most of a 2-core machine
        # from the blocks (BENCHMARKS.md, "The final comparison's compile waits on two cores"):
        # with one compile thread the job waits for `start_compile_after`.
        self._compiling = compiling
        self._compile_after = compile_after
        self._after: concurrent.futures.Future | None = None
        if compile_after is None or threads > 1:
            self.start_compile_after()

    def start_compile_after(self) -> None:
        """Queue the `compile_after` job on the compile thread (once; it follows whatever compile
        is still queued) and let the thread end after it."""
        if self._compiling is None:
            return
        if self._compile_after is not None:
            self._after = self._compiling.submit(_at_lowest_priority, self._compile_after)
        self._compiling.shutdown(wait=False)
        self._compiling = None

    def cancel_compile_after(self) -> None:
        """Drop the `compile_after` job if it has not started (an interrupted run exits without
        waiting for a compile it will not use; one under way is waited for at exit)."""
        if self._after is not None:
            self._after.cancel()
        elif self._compiling is not None:  # never queued
            self._compile_after = None
            self.start_compile_after()

    def _call(self, name: str, jitted: Any, *args: Any) -> Any:
        """Program `name` on `args`: its compile awaited (normally long done), not redone."""
        executable = self._compiled[name].result()
        return executable(*args) if self.single_device else jitted(*args)

    def initial_carry(self, key: jax.Array, hparams: Hyperparams) -> Any:
        """A fresh run's training carry."""
        return self._call("init", self.init, key, hparams)

    def run_block(self, carry: Any, count: int) -> tuple[Any, Any]:
        """`count` iterations from `carry`: (carry, (summed metrics, parameters finite))."""
        self._compiled["block"].result()
        return self.block(carry, np.int32(count))

    def evaluation_compiled(self) -> bool:
        """Whether the periodic evaluation's compile has finished (its call would not wait)."""
        return self._compiled["evaluate"].done()

    def evaluate_policy(self, actor_params: Any, eval_key: jax.Array) -> dict[str, float]:
        """The frozen policy on the periodic evaluation episodes."""
        summary = self._call("evaluate", self.evaluate, actor_params, eval_key)
        return {k: float(v) for k, v in jax.device_get(summary).items()}
