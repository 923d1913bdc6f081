"""The cascaded velocity controller: hover holds altitude, velocity steps are tracked.

Measured step responses (nominal vehicle, hover start, physics rate 100 Hz), printed by
`pytest -s` and recorded in the test report as user properties:
  vx 0 -> 1 m/s: rise (90%) ~0.6 s, overshoot ~13%, settles within 10% after ~2.1 s
      (the velocity integrator winds up during the tilt-limited acceleration, then unwinds slowly);
  vz 0 -> +1 m/s: rise ~0.5 s, overshoot ~5%, settles within 10% after ~0.5 s.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from quadnav_jax.envs.terminations import RUNNING

STEP_SECONDS = 4.0
# Bounds with margin over the measured numbers above; a regression past them changes the
# dynamics every policy and PID result depends on.
BOUNDS = {  # axis: (max settling time s, max overshoot fraction, max rise time s)
    "vx": (3.0, 0.20, 1.0),
    "vy": (3.0, 0.20, 1.0),
    "vz_up": (1.0, 0.10, 0.8),
    "vz_down": (1.0, 0.10, 0.8),
}


def step_response(velocity: np.ndarray, target: float, dt: float) -> dict[str, float]:
    """Settling time (last exit from +-10% of the target), overshoot and 90% rise time."""
    normalised = velocity / target
    outside = np.nonzero(np.abs(normalised - 1.0) > 0.1)[0]
    return {
        "settling_time": float((outside[-1] + 1) * dt) if len(outside) else 0.0,
        "overshoot": float(max(normalised.max() - 1.0, 0.0)),
        "rise_time": float(np.argmax(normalised >= 0.9) * dt),
        "final_error": float(abs(normalised[-1] - 1.0)),
    }


@pytest.mark.parametrize(
    "name, axis, target, height",
    [
        ("vx", 0, 1.0, 2.0),
        ("vy", 1, -1.0, 2.0),
        ("vz_up", 2, 1.0, 1.0),
        ("vz_down", 2, -1.0, 4.9),
    ],
)
def test_velocity_step_is_tracked(flight, record_property, name, axis, target, height):
    seconds = STEP_SECONDS if axis < 2 else 2.5  # vertical: stay clear of floor and ceiling
    steps = int(round(seconds / flight.dt))
    commands = jnp.zeros((steps, 3)).at[:, axis].set(target)
    velocity, position = flight.substeps(jnp.array([0.0, 0.0, height]), commands)
    velocity, position = np.asarray(velocity), np.asarray(position)
    response = step_response(velocity[:, axis], target, flight.dt)
    print(
        f"\n{name} step 0 -> {target} m/s: "
        + ", ".join(f"{k}={v:.3f}" for k, v in response.items())
    )
    for key, value in response.items():
        record_property(f"{name}_{key}", round(value, 4))
    max_settle, max_overshoot, max_rise = BOUNDS[name]
    assert response["settling_time"] < max_settle
    assert response["overshoot"] < max_overshoot
    assert response["rise_time"] < max_rise
    assert response["final_error"] < 0.1
    # The other axes stay near zero (decoupling) and the altitude is held in horizontal steps.
    others = [i for i in range(3) if i != axis]
    assert np.max(np.abs(velocity[:, others])) < 0.15
    if axis < 2:
        assert np.max(np.abs(position[:, 2] - height)) < 0.05


def test_hover_holds_altitude(flight, record_property):
    """Climb at 1 m/s for 2 s, then command zero velocity for 10 s. The vehicle coasts up ~0.24 m
    while the velocity loop brakes; then the loop's integrator (the integral of the velocity error
    is a position offset) pulls it back slowly, ~6 cm over the next 8 s, and the vertical speed
    dies out. Nothing moves sideways without noise."""
    state = flight.reset(jax.random.PRNGKey(0))
    for _ in range(8):
        state = flight.step(state, jnp.array([0.0, 0.0, 1.0]))
    switch = float(state.obs[2])
    positions = []
    for _ in range(40):  # 10 s of hover
        state = flight.step(state, jnp.zeros(3))
        positions.append(np.asarray(state.obs[:3]))
        assert int(state.info["termination"]) == RUNNING
    positions = np.asarray(positions)
    braking = float(np.max(positions[:, 2]) - switch)
    held = positions[8:, 2]  # from 2 s after the switch on
    hold_band = float(np.max(held) - np.min(held))
    final_speed = abs(float(state.info["velocity"][2]))
    drift = float(np.max(np.linalg.norm(positions[:, :2], axis=1)))
    print(
        f"\nhover after climbing to {switch:.3f} m: braking overshoot {braking:.4f} m, then z held "
        f"within {hold_band:.4f} m for 8 s (final |vz| {final_speed:.4f} m/s), max xy drift {drift:.2e} m"
    )
    record_property("hover_braking_overshoot_m", round(braking, 4))
    record_property("hover_hold_band_m", round(hold_band, 4))
    assert 1.5 < switch < 2.5
    assert 0 < braking < 0.35
    assert hold_band < 0.1
    assert np.all(np.diff(held) <= 1e-4)  # a monotone return, no oscillation
    assert final_speed < 0.005
    assert drift < 0.01  # no noise: no reason to move sideways
    # Hovering drains ~ sqrt(3)^1.1 = 1.83 per control step (eq. 3).
    np.testing.assert_allclose(float(state.metrics["battery_drain"]), np.sqrt(3) ** 1.1, rtol=1e-3)
