"""Gradient-tuned PID: a few Adam steps lower the battery on held-out noisy episodes."""

from __future__ import annotations

import json

import jax
import numpy as np

from quadnav_jax.config import TunePIDConfig
from quadnav_jax.control.baselines import PID2, pid_gains
from quadnav_jax.differentiable.tune_pid import (
    evaluate_log_gains,
    gains_json,
    log_gains,
    tune_pid_gains,
)

ITERATIONS = 6


def test_tuning_lowers_the_battery_on_held_out_episodes(pid_flight, record_property):
    settings = TunePIDConfig(
        init="pid2",
        episodes=pid_flight.batch,
        horizon=pid_flight.num_steps,
        iterations=ITERATIONS,
        lr=0.1,
    )
    gains, history = tune_pid_gains(pid_flight.config, settings, jax.random.PRNGKey(0))
    assert len(history) == ITERATIONS and all(np.isfinite(row["cost"]) for row in history)
    assert all(g > 0 for g in gains.values())
    held_out = jax.random.PRNGKey(12345)  # episodes never seen in tuning
    before = evaluate_log_gains(
        pid_flight.env, log_gains(PID2), held_out, 2, pid_flight.batch, pid_flight.num_steps
    )
    after = evaluate_log_gains(
        pid_flight.env, log_gains(gains), held_out, 2, pid_flight.batch, pid_flight.num_steps
    )
    print(f"\ntuned gains {gains}\nheld-out before {before}\nheld-out after  {after}")
    record_property("held_out_battery_pid2", round(before["battery_used"], 2))
    record_property("held_out_battery_tuned", round(after["battery_used"], 2))
    assert before["success_rate"] == 1.0 and after["success_rate"] == 1.0
    assert after["battery_used"] < before["battery_used"] - 10.0
    assert after["cost"] < before["cost"]


def test_gains_json_is_what_the_evaluator_loads(tmp_path):
    record = gains_json(PID2)
    path = tmp_path / "pid_tuned_goalA.json"
    path.write_text(json.dumps({**record, "gains": PID2}))
    expected = pid_gains(**PID2)
    for name in ("kp", "ki", "kd"):
        np.testing.assert_allclose(record[name], np.asarray(getattr(expected, name)), rtol=1e-6)
    try:
        from quadnav_jax.controller_registry import load_pid_gains
    except ImportError:  # the registry is optional for this package
        return
    loaded = load_pid_gains(path)
    for name in ("kp", "ki", "kd"):
        np.testing.assert_allclose(np.asarray(getattr(loaded, name)), record[name], rtol=1e-6)
