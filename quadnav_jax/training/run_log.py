"""The logs of a training run: the rows of metrics.csv and test_curve.csv (TensorBoard scalars
beside them), cut back to the restored step on resume so that no row appears twice: the CSV rows
by `truncate_logs`, the TensorBoard events by the resumed writer's purge step."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

METRICS = "metrics"
TEST_CURVE = "test_curve"
ROLLING_EPISODES = 100
"""Training episodes (at least, whole blocks) behind metrics.csv's rolling success rate."""


class RunLog:
    """CSV + TensorBoard scalars of a run; `resumed_at`: the transitions of the checkpoint a
    resumed run restarts from (None for a new run)."""

    def __init__(self, run_dir: Path, resumed_at: int | None = None):
        from tensorboardX import SummaryWriter  # start-up time: loaded only by a training run

        self.run_dir = run_dir
        # The events of the earlier processes stay in their files; a purge step makes TensorBoard
        # hide those logged after the restored checkpoint (steps are transitions), as
        # truncate_logs drops their CSV rows, so that the curves do not double back.
        purge_step = None if resumed_at is None else resumed_at + 1
        self.writer = SummaryWriter(str(run_dir / "tensorboard"), purge_step=purge_step)

    def row(self, table: str, values: dict[str, Any]) -> None:
        """Append one row to `table`.csv (its header first) and its scalars to TensorBoard."""
        path = self.run_dir / f"{table}.csv"
        new = not path.exists()
        with path.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(values))
            if new:
                writer.writeheader()
            writer.writerow(values)
        step = int(values.get("transitions", 0))
        for key, value in values.items():
            if isinstance(value, (int, float)) and key != "transitions":
                self.writer.add_scalar(f"{table}/{key}", value, step)

    def close(self) -> None:
        """Flush TensorBoard's events."""
        self.writer.close()


def truncate_logs(run_dir: Path, transitions: int) -> int:
    """Drop the rows of metrics.csv and test_curve.csv logged after `transitions` (by a process
    that died after its last checkpoint) and any half-written last row; returns the rows dropped."""
    dropped = 0
    for table in (METRICS, TEST_CURVE):
        path = run_dir / f"{table}.csv"
        if not path.is_file():
            continue
        with path.open(newline="") as handle:
            reader = csv.DictReader(handle)
            fields = reader.fieldnames or []
            rows = list(reader)
        kept = [
            row
            for row in rows
            if None not in row.values()
            and None not in row
            and _number(row.get("transitions")) is not None
            and _number(row["transitions"]) <= transitions
        ]
        dropped += len(rows) - len(kept)
        temporary = path.with_name(f".{path.name}.tmp")
        with temporary.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=fields)
            writer.writeheader()
            writer.writerows(kept)
        os.replace(temporary, path)
    return dropped


def _number(text: str | None) -> float | None:
    try:
        return float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None


def rolling_success_rate(episodes: list[int], successes: list[int]) -> float:
    """Success rate of the newest blocks holding at least ROLLING_EPISODES episodes; the lists
    (per block, oldest first) are trimmed in place to those blocks (0.0 before any episode)."""
    total = 0
    for start in range(len(episodes) - 1, -1, -1):
        total += episodes[start]
        if total >= ROLLING_EPISODES:
            del episodes[:start], successes[:start]
            break
    count = sum(episodes)
    return sum(successes) / count if count else 0.0


def metrics_row(
    loop: Any, totals: dict[str, float], count: int, env_steps_per_s: float, updates_per_s: float
) -> dict[str, float]:
    """One metrics.csv row from a block's summed metrics: training episodes that finished in the
    block (their count, and means over them), the rolling success rate, and the update metrics
    (mean over the block's updating iterations)."""
    episodes, updating = totals["episodes"], totals["updating"]

    def per_episode(name: str) -> float | None:
        return totals[name] / episodes if episodes else None  # None: an empty cell

    summed = ("episodes", "successes", "return_sum", "battery_sum", "updating")
    return dict(
        iteration=loop.iteration,
        transitions=loop.transitions,
        episodes=loop.episodes,
        episodes_finished=int(episodes),
        train_success_rate=per_episode("successes"),
        train_return_mean=per_episode("return_sum"),
        train_battery_mean=per_episode("battery_sum"),
        train_success_rate_rolling=rolling_success_rate(
            loop.recent_episodes, loop.recent_successes
        ),
        env_steps_per_s=env_steps_per_s,
        updates_per_s=updates_per_s,
        updating=updating / count,
        **{k: (v / updating if updating else 0.0) for k, v in totals.items() if k not in summed},
    )
