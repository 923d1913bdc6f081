"""Immutable, validated configuration: the one place every default of quadnav_jax is written.

The YAML files under experiments/ only override these defaults; hydra is given these dataclasses as
its schema, so an unknown key or a value of the wrong type is rejected before anything runs.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

Vec3 = tuple[float, float, float]

# Paper section 4.1: start [0, 0, 0], goal A and goal B.
GOAL_A: Vec3 = (-10.0, 10.0, 3.0)
GOAL_B: Vec3 = (5.0, -10.0, 2.0)

PHYSICS_CHOICES = ("mjx", "rigid")
BATTERY_VELOCITY_CHOICES = ("measured", "commanded")
GOAL_SAMPLING_CHOICES = ("fixed", "uniform")


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the value and the valid choices."""


def _choice(name: str, value: Any, choices: Sequence[Any]) -> None:
    if value not in choices:
        raise ConfigError(f"{name}={value!r} is not valid; valid choices: {list(choices)}")


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ConfigError(f"{name}={value!r} must be a positive finite number")


def _vec3(name: str, value: Any) -> Vec3:
    try:
        vec = tuple(float(v) for v in value)
    except TypeError as err:
        raise ConfigError(f"{name}={value!r} must be three numbers") from err
    if len(vec) != 3 or not all(math.isfinite(v) for v in vec):
        raise ConfigError(f"{name}={value!r} must be three finite numbers")
    return vec  # type: ignore[return-value]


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
    """Largest tilt the velocity loop may ask for (rad)."""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            _positive(f"controller.{field.name}", getattr(self, field.name))
        if self.max_tilt >= math.pi / 2:
            raise ConfigError(f"controller.max_tilt={self.max_tilt} must be below pi/2")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Every parameter of the navigation task (PAPER.md sections 3.1-3.3)."""

    physics: str = "mjx"
    """Physics backend: 'mjx' (MuJoCo MJX, real ground contact) or 'rigid' (plain-JAX 6-DoF)."""
    model_path: str = "default"
    """MJCF file; 'default' is assets/quadrotor.xml."""
    control_period: float = 0.25
    """Seconds between policy actions; must be a whole number of physics timesteps."""
    velocity_limit: Vec3 = (1.0, 1.0, 1.0)
    """Per-axis limit (m/s) that scales the tanh action (eq. 2)."""
    battery_capacity: float = 200.0
    """Battery at the start of an episode (section 4.1)."""
    battery_exponent: float = 1.1
    """Exponent of eq. 3."""
    battery_velocity: str = "measured"
    """Velocity in eq. 3: 'measured' (mean |v| over the control step) or 'commanded'."""
    observe_battery: bool = True
    """Battery level is the 7th observation (eq. 1); False for the no-battery agent (sec. 4.2)."""
    battery_terminal: bool = True
    """An empty battery ends the episode with the crash penalty."""
    battery_in_reward: bool = True
    """The battery term -drain/100 of eq. 4 is in the reward."""
    start: Vec3 = (0.0, 0.0, 0.0)
    """Start position; z is replaced by the rest height on the landing feet (on the ground)."""
    goals: tuple[Vec3, ...] = (GOAL_A,)
    """Goal set: one is drawn uniformly per episode ('fixed' sampling)."""
    goal_sampling: str = "fixed"
    """'fixed': one of `goals` per episode; 'uniform': uniform in `goal_region_*`."""
    goal_region_low: Vec3 = (-12.0, -12.0, 1.0)
    """Lower corner of the uniform goal region."""
    goal_region_high: Vec3 = (12.0, 12.0, 4.5)
    """Upper corner of the uniform goal region."""
    goal_radius: float = 0.5
    """Success when the distance to the goal is below this (m)."""
    arena_half_width: float = 15.0
    """|x| and |y| bound of the arena (m)."""
    arena_z_min: float = 0.5
    """Lower z bound, active once the vehicle has taken off (m)."""
    arena_z_max: float = 5.0
    """Upper z bound (m)."""
    progress_weight: float = 1.0
    """Weight of ||X_g - X_{t-1}|| - ||X_g - X_t|| (eq. 4)."""
    battery_reward_divisor: float = 100.0
    """The battery term of eq. 4 is -drain / divisor."""
    goal_reward: float = 50.0
    """Bonus on reaching the goal (eq. 4)."""
    crash_penalty: float = 5.0
    """Subtracted on a crash or an empty battery (eq. 4)."""
    out_of_bounds_penalty: float = 5.0
    """Subtracted on leaving the arena (the paper treats it like a crash)."""
    tilt_limit: float = 1.0
    """Tilt beyond which the vehicle is 'unstable' and the episode ends as a crash (rad)."""
    max_episode_steps: int = 150
    """Time limit in control steps; a truncation, not a terminal (learners bootstrap)."""
    init_position_noise: float = 0.02
    """Std of the start x/y offset (m)."""
    init_tilt_noise: float = 0.05
    """Std of the start roll and pitch (rad): the paper's 'bad initial orientation'."""
    init_yaw_noise: float = 0.1
    """Std of the start yaw (rad)."""
    init_angular_velocity_noise: float = 0.3
    """Std of the start body rates (rad/s)."""
    mass_noise: float = 0.05
    """Per-episode mass (and inertia) scale drawn uniformly in [1 - m, 1 + m]."""
    thrust_noise: float = 0.05
    """Per-episode thrust scale drawn uniformly in [1 - t, 1 + t]."""
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    """Low-level velocity controller gains."""

    def __post_init__(self) -> None:
        _choice("env.physics", self.physics, PHYSICS_CHOICES)
        _choice("env.battery_velocity", self.battery_velocity, BATTERY_VELOCITY_CHOICES)
        _choice("env.goal_sampling", self.goal_sampling, GOAL_SAMPLING_CHOICES)
        for name in ("control_period", "battery_capacity", "battery_exponent", "goal_radius",
                     "arena_half_width", "arena_z_max", "tilt_limit", "battery_reward_divisor"):
            _positive(f"env.{name}", getattr(self, name))
        velocity_limit = _vec3("env.velocity_limit", self.velocity_limit)
        if min(velocity_limit) <= 0:
            raise ConfigError(f"env.velocity_limit={self.velocity_limit} must be positive")
        object.__setattr__(self, "velocity_limit", velocity_limit)
        object.__setattr__(self, "start", _vec3("env.start", self.start))
        for name in ("goal_region_low", "goal_region_high"):
            object.__setattr__(self, name, _vec3(f"env.{name}", getattr(self, name)))
        if not isinstance(self.max_episode_steps, int) or self.max_episode_steps <= 0:
            raise ConfigError(f"env.max_episode_steps={self.max_episode_steps!r} must be a positive int")
        if not 0 <= self.arena_z_min < self.arena_z_max:
            raise ConfigError(f"env.arena_z_min={self.arena_z_min} must be in [0, arena_z_max)")
        for name in ("init_position_noise", "init_tilt_noise", "init_yaw_noise",
                     "init_angular_velocity_noise", "mass_noise", "thrust_noise",
                     "progress_weight", "goal_reward", "crash_penalty", "out_of_bounds_penalty"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"env.{name}={value!r} must be a finite number >= 0")
        if self.mass_noise >= 1 or self.thrust_noise >= 1:
            raise ConfigError("env.mass_noise and env.thrust_noise must be below 1")
        goals = tuple(_vec3("env.goals[i]", goal) for goal in self.goals)
        if not goals:
            raise ConfigError("env.goals must hold at least one goal")
        object.__setattr__(self, "goals", goals)
        for goal in goals + ((self.goal_region_low, self.goal_region_high)
                             if self.goal_sampling == "uniform" else ()):
            self.check_inside_arena(goal)
        if isinstance(self.controller, dict):
            object.__setattr__(self, "controller", ControllerConfig(**self.controller))

    def check_inside_arena(self, point: Sequence[float]) -> None:
        """Raise ConfigError naming `point` if it lies outside the arena (section 3.5)."""
        x, y, z = point
        w = self.arena_half_width
        if not (-w <= x <= w and -w <= y <= w and self.arena_z_min <= z <= self.arena_z_max):
            raise ConfigError(
                f"goal {tuple(point)} is outside the arena: x and y must be within +-{w}, "
                f"z within [{self.arena_z_min}, {self.arena_z_max}]"
            )

    @property
    def observation_size(self) -> int:
        """7 with the battery level (eq. 1), 6 without."""
        return 7 if self.observe_battery else 6


def replace(config: Any, **changes: Any) -> Any:
    """A copy of a frozen config with `changes` applied (and validated again)."""
    return dataclasses.replace(config, **changes)
