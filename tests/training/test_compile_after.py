"""The job a run compiles after its own programs (the final comparison) runs on the compile
thread at the lowest CPU priority, so that it takes the cores the training blocks leave idle
rather than slowing them; the rest of the process keeps its priority. With one compile thread
(two cores or fewer) XLA's compile workers would still take the blocks' cores, so there the job
waits until the run has solved or spent half its budget."""

from __future__ import annotations

import os
import sys
import threading

import pytest
from small_run import TINY_RUN

from quadnav_jax.cli import compose_run_config
from quadnav_jax.training.driver import train_single
from quadnav_jax.training.programs import RunPrograms, _at_lowest_priority, compile_after_due


def _priority() -> int:
    return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())


@pytest.mark.skipif(sys.platform != "linux", reason="a thread's own priority is Linux's")
def test_the_job_runs_at_nice_19_and_the_caller_keeps_its_priority():
    before = _priority()
    seen = []
    worker = threading.Thread(target=_at_lowest_priority, args=(lambda: seen.append(_priority()),))
    worker.start()
    worker.join()
    assert seen == [19]
    assert _priority() == before


def test_the_job_is_due_once_the_run_has_solved_or_half_its_budget_is_spent():
    assert not compile_after_due(solved=False, budget_spent=0.0)
    assert not compile_after_due(solved=False, budget_spent=0.49)
    assert compile_after_due(solved=False, budget_spent=0.5)
    assert compile_after_due(solved=True, budget_spent=0.0)


# preset=tiny: 320 transitions in 20 iterations of 16 (8 envs x 2 steps).
RUN = [*TINY_RUN, "total_env_steps=320", "checkpoint_every_seconds=1e6"]


def _blocks_before_start(calls: list[str]) -> list[int]:
    """The iteration counts after each block the run trained before it queued the job."""
    return [int(c.split()[1]) for c in calls[: calls.index("start")] if c.startswith("block")]


def _run(tmp_path, monkeypatch, cores: int, overrides: list[str]) -> tuple[list, list]:
    """One run as on a machine of `cores` cores with a compile_after job that notes when it ran:
    (the driver's calls in order: "block <iterations so far>" and "start" for the call of
    start_compile_after that queued the job, the job's runs)."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(cores)), raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: cores)
    calls, ran, done = [], [], threading.Event()
    blocks = [0]

    def block(self, carry, count):
        blocks[0] += count
        calls.append(f"block {blocks[0]}")
        return RUN_BLOCK(self, carry, count)

    def start(self):
        if self._compiling is not None and self._compile_after is not None:
            calls.append("start")
        START(self)

    def job():
        ran.append(list(calls))
        done.set()

    monkeypatch.setattr(RunPrograms, "run_block", block)
    monkeypatch.setattr(RunPrograms, "start_compile_after", start)
    train_single(compose_run_config(RUN + overrides), tmp_path / "run", compile_after=job)
    assert done.wait(120), "the compile_after job never ran"
    return calls, ran


RUN_BLOCK, START = RunPrograms.run_block, RunPrograms.start_compile_after


def test_with_two_cores_the_job_waits_for_half_the_budget(tmp_path, monkeypatch):
    calls, ran = _run(tmp_path, monkeypatch, 2, [])
    # Queued after the first block that took the run to 10 of its 20 iterations, not before.
    *before, last = _blocks_before_start(calls)
    assert last >= 10 and all(iterations < 10 for iterations in before)
    assert len(ran) == 1 and "start" in ran[0]


def test_with_two_cores_the_job_starts_once_the_run_has_solved(tmp_path, monkeypatch):
    # Every iteration is a grid point, the evaluation is ready at once and every evaluation
    # counts as solved: the job is queued at the first one, after the first block.
    monkeypatch.setattr(RunPrograms, "evaluation_compiled", lambda self: True)
    calls, ran = _run(tmp_path, monkeypatch, 2, ["solved_success=0", "eval_every_episodes=1"])
    assert _blocks_before_start(calls) == [1]
    assert len(ran) == 1 and "start" in ran[0]


def test_with_cores_to_spare_the_job_is_queued_with_the_programs(tmp_path, monkeypatch):
    calls, ran = _run(tmp_path, monkeypatch, 8, [])
    assert calls[0] == "start"  # before the first block
    assert len(ran) == 1
