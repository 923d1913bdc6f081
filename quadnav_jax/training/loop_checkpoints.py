"""The checkpoints the one-seed training loop (`driver.train_single`) writes while it runs: the
best actor's on a thread of its own, the latest carry in order after them, their time counted in
the loop's `checkpoint_seconds`, and a failed best write noted on the error that ends the loop."""

from __future__ import annotations

import concurrent.futures
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from quadnav_jax.training import checkpoint


class LoopCheckpoints:
    """The best and latest checkpoints of one run folder, bookkept in the run's `loop` state.

    The best actor's checkpoint is written on a thread of its own: orbax takes ~0.2 s per save,
    mostly waiting (~0.05 s of CPU), and on a fine evaluation grid the best improves often.
    Writes keep their order; every latest checkpoint (the end of the run's included) first
    waits for them (that wait is counted in checkpoint_seconds), and so does an error that ends
    the loop, which stays the error raised (a failed write is noted on it)."""

    def __init__(
        self, run_dir: Path, loop: checkpoint.LoopState, active_s: Callable[[], float]
    ) -> None:
        self.run_dir, self.loop, self.active_s = run_dir, loop, active_s
        self.last_save = time.time()
        """When the latest checkpoint was last written (or the loop started)."""
        self._writer = concurrent.futures.ThreadPoolExecutor(1)
        self._pending: list[concurrent.futures.Future] = []

    def save_best_in_background(self, iteration: int, actor_params: Any, info: dict) -> None:
        """Queue the checkpoint of the best actor, the one of iteration `iteration`;
        `actor_params` are host arrays nothing writes to later (the driver's own copies: the
        next block donates the carry's buffers)."""
        self._pending.append(
            self._writer.submit(checkpoint.save_best, self.run_dir, iteration, actor_params, info)
        )

    def wait_for_best_writes(self) -> None:
        """Wait for the pending best-checkpoint writes, in order; a failed one raises here."""
        started = time.time()
        try:
            while self._pending:
                self._pending.pop(0).result()
        finally:
            self.loop.checkpoint_seconds += time.time() - started

    def save_latest(self, carry: Any) -> None:
        """The latest checkpoint (carry and loop state), after the pending best writes."""
        self.wait_for_best_writes()
        saving_started = time.time()
        self.loop.active_s = self.active_s()
        checkpoint.save_latest(self.run_dir, self.loop.iteration, carry, self.loop)
        self.loop.checkpoint_seconds += time.time() - saving_started
        self.last_save = time.time()

    def note_failed_writes(self, error: BaseException) -> None:
        """Wait for the pending best writes and note each failed one on `error`, the loop's own
        error (a write's error would otherwise replace it)."""
        for write in self._pending:
            if (write_error := write.exception()) is not None:
                error.add_note(f"writing the best checkpoint also failed: {write_error!r}")

    def close(self) -> None:
        """No more best writes; the pending ones are awaited by `save_latest`."""
        self._writer.shutdown(wait=False)
