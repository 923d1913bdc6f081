"""Work handed to a worker thread that its caller may want before the thread got to it."""

from __future__ import annotations

import concurrent.futures
import sys
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class LateJob(Generic[T]):
    """`work` for a worker thread (call the job there); `result()` is what the caller gets when it
    needs the work done: the work's value, awaited if it is under way; or None if it had not
    started (it is then cancelled, and the caller does the work itself rather than wait behind
    the thread's queue) or if it failed (the error is printed as a warning: the caller's own
    attempt then shows it, or succeeds)."""

    def __init__(self, work: Callable[[], T], what: str) -> None:
        self._work = work
        self._what = what  # names the work in the warning
        self._future: concurrent.futures.Future = concurrent.futures.Future()

    def __call__(self) -> None:
        if not self._future.set_running_or_notify_cancel():  # the caller did it itself
            return
        try:
            self._future.set_result(self._work())
        except BaseException as error:  # handed to result()
            self._future.set_exception(error)

    def result(self) -> T | None:
        if self._future.cancel():
            return None
        try:
            return self._future.result()
        except Exception as error:  # noqa: BLE001 - the caller redoes the work; the error is shown
            print(f"warning: {self._what} failed ({error!r}); doing it now", file=sys.stderr)
            return None
