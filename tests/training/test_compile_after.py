"""The job a run compiles after its own programs (the final comparison) runs on the compile
thread at the lowest CPU priority, so that it takes the cores the training blocks leave idle
rather than slowing them; the rest of the process keeps its priority."""

from __future__ import annotations

import os
import sys
import threading

import pytest

from quadnav_jax.training.programs import _at_lowest_priority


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
