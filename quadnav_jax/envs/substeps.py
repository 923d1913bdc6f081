"""One control step's substeps: the cascaded velocity controller and the physics backend run
`substeps` times on a held velocity command, with what the step then reads of them (the mean
|v| eq. 3 charges, the lowest height and the largest tilt the terminations check, and under
`energy_model=rotor_power` the electrical energy drawn)."""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from quadnav_jax.control.velocity_controller import VelocityController
from quadnav_jax.envs.energy import RotorPowerBattery
from quadnav_jax.physics.base import VehicleParams
from quadnav_jax.physics.rotations import cos_tilt


class SubstepFlight(NamedTuple):
    """The end of a control step's substeps and what was measured over them."""

    physics: Any  # the backend's state after the last substep
    controller_integral: jnp.ndarray  # [3] the low-level loop's integrator
    mean_abs_velocity: jnp.ndarray  # [3] mean |v| over the substeps (eq. 3)
    min_height: jnp.ndarray  # lowest height of the substeps (ground contact)
    max_tilt: jnp.ndarray  # largest tilt of the substeps, in radians
    energy: Any  # rotor_power's drawn energy of the step (RotorPowerBattery), else None


def fly_substeps(
    physics_backend: Any,
    controller: VelocityController,
    energy: RotorPowerBattery | None,
    substeps: int,
    physics: Any,
    controller_integral: jnp.ndarray,
    vehicle: VehicleParams,
    battery: jnp.ndarray,
    command: jnp.ndarray,
) -> SubstepFlight:
    """Run the controller and physics for the `substeps` of one control step on `command`."""
    soc = None if energy is None else energy.soc(battery)

    def substep(carry, _):
        physics, integral, abs_velocity_sum, min_height, min_cos_tilt, *drawn = carry
        kinematics = physics_backend.kinematics(physics)
        thrusts, integral = controller(kinematics, command, integral)
        if energy is not None:  # rotor_power: this substep's electrical energy
            drawn = [energy.substep(drawn[0], soc, thrusts * vehicle.thrust_scale, kinematics)]
        physics = physics_backend.step(physics, thrusts * vehicle.thrust_scale, vehicle)
        kinematics = physics_backend.kinematics(physics)
        carry = (
            physics,
            integral,
            abs_velocity_sum + jnp.abs(kinematics.velocity),
            jnp.minimum(min_height, kinematics.position[2]),
            jnp.minimum(min_cos_tilt, cos_tilt(kinematics.quat)),
            *drawn,
        )
        return carry, None

    init = (
        physics,
        controller_integral,
        jnp.zeros(3),
        jnp.asarray(jnp.inf),
        jnp.ones(()),
    ) + (() if energy is None else (energy.init_step(),))
    (physics, integral, abs_velocity_sum, min_height, min_cos_tilt, *drawn), _ = jax.lax.scan(
        substep, init, None, length=substeps
    )
    # The largest tilt of the substeps; arccos is decreasing, so it is taken once, after the loop.
    max_tilt = jnp.arccos(jnp.clip(min_cos_tilt, -1.0, 1.0))
    return SubstepFlight(
        physics,
        integral,
        abs_velocity_sum / substeps,
        min_height,
        max_tilt,
        drawn[0] if drawn else None,
    )
