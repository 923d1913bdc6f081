"""The vehicle's sections of `env`: the velocity controller's gains and the battery of
`env.energy_model=rotor_power`."""

from __future__ import annotations

import dataclasses
import math

from quadnav_jax.config.validation import ConfigError, check_positive, check_types


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Gains of the cascaded velocity controller (hector_quadrotor's role in the paper)."""

    velocity_gain_xy: float = 2.5
    """Desired acceleration per m/s of horizontal velocity error (1/s)."""
    velocity_gain_z: float = 4.0
    """Desired acceleration per m/s of vertical velocity error (1/s)."""
    velocity_integral_gain: float = 1.0
    """Integral gain on velocity error (1/s^2): removes the offset of unknown mass and thrust."""
    integral_limit: float = 1.0
    """Anti-windup clamp on the integrated velocity error (m)."""
    attitude_frequency: float = 14.0
    """Natural frequency of the attitude loop (rad/s); torque gains are inertia * freq^2."""
    attitude_damping: float = 0.9
    """Damping ratio of the attitude loop."""
    max_tilt: float = 0.6
    """Largest tilt the velocity loop may ask for (rad) while it asks for at least the weight."""
    min_lift: float = 0.1
    """Least vertical force the velocity loop asks for, as a fraction of the weight. A descent
    request below it leaves the horizontal request as it is, so the asked tilt reaches
    atan(tan(max_tilt) / min_lift) (1.43 rad at the defaults) with little thrust left to steer."""

    def __post_init__(self) -> None:
        check_types(self, "env.controller.")
        for field in dataclasses.fields(self):
            check_positive(f"env.controller.{field.name}", getattr(self, field.name))
        if self.max_tilt >= math.pi / 2:
            raise ConfigError(f"env.controller.max_tilt={self.max_tilt} must be below pi/2")
        if self.min_lift > 1:
            raise ConfigError(f"env.controller.min_lift={self.min_lift} must be at most 1")


@dataclasses.dataclass(frozen=True)
class EnergyConfig:
    """The battery of `env.energy_model=rotor_power` (docs/energy.md): a LiPo pack as an
    equivalent circuit (open-circuit voltage and series resistance over state of charge)."""

    capacity_wh: float = 57.0
    """Nominal energy of the pack (Wh) at its open-circuit voltage: a 3S 5 Ah LiPo."""
    cells_in_series: int = 3
    """Cells in series; voltages and resistance scale with it."""
    cutoff_voltage: float = 3.3
    """Terminal voltage per cell (V) at which the pack counts as empty (the ESCs' low-voltage cut)."""
    initial_soc: float = 1.0
    """State of charge at the start of an episode (1 = full)."""

    def __post_init__(self) -> None:
        check_positive("env.energy.capacity_wh", self.capacity_wh)
        check_positive("env.energy.cutoff_voltage", self.cutoff_voltage)
        if not isinstance(self.cells_in_series, int) or self.cells_in_series < 1:
            raise ConfigError(
                f"env.energy.cells_in_series={self.cells_in_series!r} must be an int >= 1"
            )
        if not 0 < self.initial_soc <= 1:
            raise ConfigError(f"env.energy.initial_soc={self.initial_soc} must be in (0, 1]")
