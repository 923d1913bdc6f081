"""The paper's PID baselines (section 4.3) and the straight-line reference from the nominal start.

Finding: with the paper's PID1 gains, PID1 in our simulator needs ~214 battery units to reach goal A
(82 steps), more than the capacity of 200. With the battery terminal on it runs out at step 75,
0.58 m from the goal; with `battery_terminal=False` (this directory's env) it gets there. The cause
is kp_z = 0.1: the PID commands vz = 0.1 x (z error), so the 3 m climb closes exponentially with a
10 s time constant and z is still ~0.5 m low when x and y have long arrived. PID2 (kp_z = 0.2)
reaches goal A on ~177 units in 62 steps.
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

from quadnav_jax.control.baselines import (
    PID1,
    PID2,
    make_pid_controller,
    make_straight_line_controller,
    pid_gains,
)
from quadnav_jax.envs.terminations import SUCCESS, TERMINATION_NAMES

MAX_STEPS = 150


def fly(flight, controller) -> dict:
    """One nominal episode until done; the env keeps the battery terminal off (conftest)."""
    act = jax.jit(controller.act)
    state = flight.reset(jax.random.PRNGKey(0))
    controller_state = controller.init_state(state.obs)
    key = jax.random.PRNGKey(1)
    used, distance = [], []
    for steps in range(1, MAX_STEPS + 1):  # noqa: B007 - read after the loop: the step it ended on
        key, act_key = jax.random.split(key)
        action, controller_state = act(controller.params, state.obs, controller_state, act_key)
        state = flight.step(state, action)
        used.append(float(state.info["battery_used"]))
        distance.append(float(state.info["distance"]))
        if float(state.done):
            break
    return {
        "termination": int(state.info["termination"]),
        "battery_used": used[-1],
        "steps": steps,
        "final_distance": distance[-1],
        "used": np.asarray(used),
        "distance": np.asarray(distance),
    }


@pytest.fixture(scope="module")
def episodes(flight):
    limit, period = flight.env.velocity_limit, flight.env.config.control_period
    controllers = {
        "pid1": make_pid_controller(pid_gains(**PID1), limit, period),
        "pid2": make_pid_controller(pid_gains(**PID2), limit, period),
        "straight_line": make_straight_line_controller(limit),
    }
    results = {name: fly(flight, controller) for name, controller in controllers.items()}
    for name, r in results.items():
        print(
            f"\n{name}: {TERMINATION_NAMES[r['termination']]} after {r['steps']} steps, battery used "
            f"{r['battery_used']:.2f}, final distance {r['final_distance']:.3f} m"
        )
    return results


def test_pid2_reaches_goal_a_within_the_battery(episodes, record_property):
    pid2 = episodes["pid2"]
    record_property("pid2_battery_used", round(pid2["battery_used"], 2))
    assert pid2["termination"] == SUCCESS
    assert pid2["battery_used"] < 200.0  # it would also succeed with the battery terminal on
    assert pid2["final_distance"] < 0.5


def test_pid1_reaches_goal_a_only_without_the_battery_limit(episodes, record_property):
    pid1, pid2 = episodes["pid1"], episodes["pid2"]
    record_property("pid1_battery_used", round(pid1["battery_used"], 2))
    record_property("pid1_steps", pid1["steps"])
    assert pid1["termination"] == SUCCESS
    # More than the 200-unit capacity of section 4.1: with the battery terminal PID1 runs dry just
    # before the goal (measured: 201 at 75 steps, 0.58 m short).
    assert pid1["battery_used"] > 200.0
    assert pid1["battery_used"] > pid2["battery_used"] and pid1["steps"] > pid2["steps"]
    # Where PID1 is when the 200 units are spent: just short of the 0.5 m goal radius.
    empty = int(np.argmax(pid1["used"] >= 200.0))
    short = pid1["distance"][empty]
    print(f"\npid1 spends 200 units at step {empty + 1}, {short:.3f} m from goal A")
    record_property("pid1_distance_when_empty", round(short, 3))
    assert 0.5 < short < 1.0


def test_straight_line_reference_is_cheapest(episodes, record_property):
    line = episodes["straight_line"]
    record_property("straight_line_battery_used", round(line["battery_used"], 2))
    assert line["termination"] == SUCCESS
    # Below the analytic 139.5 of docs/task.md (the 0.5 m goal radius and the gentle take-off save a
    # little), and well below both PIDs: per metre, flying at the limit is cheapest (eq. 3).
    assert 125.0 < line["battery_used"] < 139.5
    assert line["battery_used"] < min(
        episodes["pid1"]["battery_used"], episodes["pid2"]["battery_used"]
    )
