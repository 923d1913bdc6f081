"""The run folder's rules without training: the lock, the overwrite rule, the resume shape check,
the log truncation, the rolling success rate and strict JSON."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import struct
import time

import numpy as np
import pytest

from quadnav_jax.config import RunConfig, replace
from quadnav_jax.training import checkpoint, run_dir, run_log


def strict_json(text: str):
    """json.loads that rejects NaN and infinities (JavaScript's JSON.parse does)."""

    def reject(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=reject)


def test_second_lock_names_the_folder_and_the_holder(tmp_path):
    with run_dir.RunLock(tmp_path / "run"):
        assert (tmp_path / "run" / run_dir.LOCK_FILE).read_text().strip() == str(os.getpid())
        with pytest.raises(
            run_dir.RunDirError, match=rf"{tmp_path / 'run'} is in use .*pid {os.getpid()}"
        ):
            run_dir.RunLock(tmp_path / "run")
    run_dir.RunLock(tmp_path / "run").release()  # released: free again


@pytest.mark.parametrize(
    "marker", ["config.json", "loop_state.json", "metrics.csv", "seed7/config.json"]
)
def test_earlier_run_needs_overwrite(tmp_path, marker):
    (tmp_path / marker).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / marker).write_text("{}")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(run_dir.RunDirError, match="overwrite=true"):
        run_dir.prepare_fresh(tmp_path, overwrite=False)
    with run_dir.RunLock(tmp_path):
        run_dir.prepare_fresh(tmp_path, overwrite=True)
        assert [p.name for p in tmp_path.iterdir()] == [run_dir.LOCK_FILE]
    run_dir.prepare_fresh(tmp_path / "new", overwrite=False)  # nothing there: fine


@pytest.mark.parametrize(
    "changes, message",
    [
        (dict(num_envs=32), "num_envs: 64 -> 32"),
        (
            dict(buffer_size=4000, batch_size=16),
            "batch_size: 256 -> 16; buffer_size: 200000 -> 4000",
        ),
        (dict(her_relabel_prob=0.5), "her_relabel_prob: 0.0 -> 0.5"),
    ],
)
def test_resume_refuses_shape_changes(changes, message):
    saved = RunConfig()
    with pytest.raises(run_dir.RunDirError, match=message):
        run_dir.check_resume_shapes(saved, replace(saved, **changes))


def test_resume_refuses_network_and_observation_changes():
    saved = RunConfig()
    agent = dataclasses.replace(saved.agent, actor_hidden_sizes=(64,), num_critics=2)
    env = dataclasses.replace(saved.env, observe_battery=False)
    with pytest.raises(run_dir.RunDirError) as err:
        run_dir.check_resume_shapes(saved, replace(saved, agent=agent, env=env))
    for key in ("agent.actor_hidden_sizes", "agent.num_critics", "env.observe_battery"):
        assert key in str(err.value)


def test_resume_allows_budgets_and_traced_values():
    saved = RunConfig()
    agent = dataclasses.replace(saved.agent, tau=0.01, max_grad_norm=0.0)
    run_dir.check_resume_shapes(
        saved,
        replace(
            saved,
            total_env_steps=10**6,
            checkpoint_every_seconds=5.0,
            agent=agent,
            her_relabel_prob=0.0,
        ),
    )


def test_truncate_logs_keeps_rows_up_to_the_restored_step(tmp_path):
    with (tmp_path / "metrics.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["iteration", "transitions", "return_mean"])
        for i in range(1, 11):
            writer.writerow([i, 16 * i, 0.5 * i])
        handle.write("11,17")  # half a row: the process was killed while writing
    (tmp_path / "test_curve.csv").write_text("episodes,transitions\n3,48\n9,144\n")
    assert run_log.truncate_logs(tmp_path, 64) == 6 + 1 + 1
    with (tmp_path / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3, 4]
    assert (tmp_path / "test_curve.csv").read_text().splitlines() == [
        "episodes,transitions",
        "3,48",
    ]


def tensorboard_scalars(log_dir) -> dict[str, list[tuple[int, float]]]:
    """{tag: [(step, value), ...]} as TensorBoard shows the event files of `log_dir`: read in file
    name order (TFRecord framing: length, its crc, the Event, its crc), where a SessionLog START
    at step S hides every event read before it at a step >= S (TensorBoard's purge rule)."""
    from tensorboardX.proto.event_pb2 import Event, SessionLog

    shown: dict[str, list[tuple[int, float]]] = {}
    for path in sorted(log_dir.iterdir()):
        data, offset = path.read_bytes(), 0
        while offset < len(data):
            (length,) = struct.unpack_from("<Q", data, offset)
            event = Event.FromString(data[offset + 12 : offset + 12 + length])
            offset += 12 + length + 4
            if event.HasField("session_log") and event.session_log.status == SessionLog.START:
                for tag, points in shown.items():
                    shown[tag] = [(step, v) for step, v in points if step < event.step]
            for value in event.summary.value:
                shown.setdefault(value.tag, []).append((event.step, value.simple_value))
    return shown


def test_resumed_tensorboard_curves_match_the_truncated_csv(tmp_path):
    """A process logs 10 rows and is killed after its checkpoint at 64 transitions; the resumed
    process cuts the CSV back and logs on with other values. TensorBoard must show what
    metrics.csv holds: no curve doubles back over the killed process's last rows."""
    first = run_log.RunLog(tmp_path)
    for i in range(1, 11):
        first.row("metrics", {"transitions": 16 * i, "loss": float(i)})
    first.close()
    time.sleep(1.1)  # event files are named by the second they were opened in
    assert run_log.truncate_logs(tmp_path, 64) == 6
    resumed = run_log.RunLog(tmp_path, resumed_at=64)
    for i in range(5, 9):
        resumed.row("metrics", {"transitions": 16 * i, "loss": -float(i)})
    resumed.close()
    with (tmp_path / "metrics.csv").open() as handle:
        expected = [(int(r["transitions"]), float(r["loss"])) for r in csv.DictReader(handle)]
    assert [step for step, _ in expected] == [16 * i for i in range(1, 9)]
    assert tensorboard_scalars(tmp_path / "tensorboard")["metrics/loss"] == expected


def test_rolling_success_rate_covers_the_newest_hundred_episodes():
    rng = np.random.default_rng(0)
    episodes = [int(e) for e in rng.integers(0, 30, 40)]
    successes = [int(rng.integers(0, e + 1)) for e in episodes]
    # Reference: the newest blocks whose episodes add up to at least 100.
    cumulative = np.cumsum(episodes[::-1])
    blocks = int(np.searchsorted(cumulative, run_log.ROLLING_EPISODES) + 1)
    expected = sum(successes[-blocks:]) / sum(episodes[-blocks:])
    window_e, window_s = list(episodes), list(successes)
    assert run_log.rolling_success_rate(window_e, window_s) == pytest.approx(expected)
    assert window_e == episodes[-blocks:] and window_s == successes[-blocks:]
    assert run_log.rolling_success_rate([], []) == 0.0


def test_loop_state_json_is_strict_and_round_trips(tmp_path):
    state = checkpoint.LoopState(recent_episodes=[3, 4], recent_successes=[1, 0], active_s=12.5)
    path = tmp_path / checkpoint.LOOP_STATE_FILE
    checkpoint.write_json(path, dataclasses.asdict(state))
    values = strict_json(path.read_text())
    assert values["best_return"] is None  # -inf before any evaluation
    restored = checkpoint.LoopState.from_json(values)
    assert restored.best_return == -math.inf and restored == state
    checkpoint.write_json(tmp_path / "x.json", {"a": float("nan"), "b": [float("-inf"), 1.0]})
    assert strict_json((tmp_path / "x.json").read_text()) == {"a": None, "b": [None, 1.0]}


def test_garbled_loop_state_is_one_message(tmp_path):
    (tmp_path / checkpoint.LOOP_STATE_FILE).write_text('{"iteration": 4, "transi')
    with pytest.raises(
        checkpoint.CheckpointError, match=f"cannot read {tmp_path / 'loop_state.json'}"
    ):
        checkpoint.verified_loop_state(tmp_path)
    with pytest.raises(checkpoint.CheckpointError, match="no checkpoint to resume from"):
        checkpoint.verified_loop_state(tmp_path / "empty")
