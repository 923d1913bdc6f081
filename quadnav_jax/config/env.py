"""`EnvConfig`: every parameter of the navigation task, its choices and the paper's goals."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from quadnav_jax.config.observation import (
    GOAL_DIRECTION_FEATURES,
    GOAL_FEATURES,
    GOAL_OFFSET_FEATURES,
    OBS_BATTERY,
    OBS_GOAL,
    OBS_POSITION,
    OBSERVATION_FEATURES,
)
from quadnav_jax.config.validation import (
    ConfigError,
    Vec3,
    as_vec3,
    check_at_least_zero,
    check_choice,
    check_positive,
    check_types,
)
from quadnav_jax.config.vehicle import ControllerConfig, EnergyConfig

# Paper section 4.1: start [0, 0, 0], goal A and goal B.
GOAL_A: Vec3 = (-10.0, 10.0, 3.0)
GOAL_B: Vec3 = (5.0, -10.0, 2.0)

PHYSICS_CHOICES = ("mjx", "rigid")
"""Physics backends (quadnav_jax.physics.make_physics builds them by these names)."""
OBSERVATION_CHOICES = tuple(GOAL_FEATURES)
"""'eq1': the paper's observation; 'relative': eq. 1 followed by goal - position; 'direction':
eq. 1 followed by the unit vector toward the goal."""
BATTERY_VELOCITY_CHOICES = ("measured", "commanded")
ENERGY_MODEL_CHOICES = ("eq3", "rotor_power")
"""Battery models: the paper's eq. 3, or electrical rotor power into a battery (docs/energy.md)."""
GOAL_SAMPLING_CHOICES = ("fixed", "uniform")
REWARD_CHOICES = ("shaped", "sparse")
"""Eq. 4 whole ('shaped'), or only its goal bonus and failure penalties ('sparse')."""
START_NOISE_STDS = 3
"""The start's x/y offset is drawn with std init_position_noise: this many stds stay in the arena."""


# The per-episode noise of the start and the vehicle (docs/task.md, "Readings where the paper is
# silent"), zeroed: the paper's nominal start and vehicle.
NO_NOISE = dict(
    init_position_noise=0.0,
    init_tilt_noise=0.0,
    init_yaw_noise=0.0,
    init_angular_velocity_noise=0.0,
    mass_noise=0.0,
    thrust_noise=0.0,
)


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Every parameter of the navigation task (paper sections 3.1-3.5; docs/task.md)."""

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
    observation: str = "eq1"
    """'eq1' (the paper's), 'relative' (eq. 1 followed by goal - position, one feature that
    means the same for every goal) or 'direction' (eq. 1 followed by the unit vector toward the
    goal); the last two are not in the paper (BENCHMARKS.md, "Findings")."""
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
    reward: str = "shaped"
    """'shaped': eq. 4 as written; 'sparse': only its goal and failure terms (no progress, no
    battery term), the goal-reaching reward hindsight relabelling is made for (docs/task.md)."""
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
    energy_model: str = "eq3"
    """'eq3' (the paper's drain per control step) or 'rotor_power' (electrical power of the rotors
    integrated over the substeps into `energy`'s battery; the battery entry of eq. 1 is then the
    state of charge times battery_capacity)."""
    body_drag: bool = False
    """Airframe and rotor drag in the dynamics (docs/energy.md); off keeps the paper's task."""
    energy: EnergyConfig = dataclasses.field(default_factory=EnergyConfig)
    """The battery of `energy_model=rotor_power`."""

    def __post_init__(self) -> None:
        if isinstance(self.controller, dict):
            object.__setattr__(self, "controller", ControllerConfig(**self.controller))
        check_types(self, "env.")
        check_choice("env.physics", self.physics, PHYSICS_CHOICES)
        check_choice("env.battery_velocity", self.battery_velocity, BATTERY_VELOCITY_CHOICES)
        check_choice("env.goal_sampling", self.goal_sampling, GOAL_SAMPLING_CHOICES)
        check_choice("env.energy_model", self.energy_model, ENERGY_MODEL_CHOICES)
        check_choice("env.observation", self.observation, OBSERVATION_CHOICES)
        check_choice("env.reward", self.reward, REWARD_CHOICES)
        for name in (
            "control_period",
            "battery_capacity",
            "battery_exponent",
            "goal_radius",
            "arena_half_width",
            "arena_z_max",
            "tilt_limit",
            "battery_reward_divisor",
        ):
            check_positive(f"env.{name}", getattr(self, name))
        velocity_limit = as_vec3("env.velocity_limit", self.velocity_limit)
        if min(velocity_limit) <= 0:
            raise ConfigError(f"env.velocity_limit={self.velocity_limit} must be positive")
        object.__setattr__(self, "velocity_limit", velocity_limit)
        object.__setattr__(self, "start", as_vec3("env.start", self.start))
        for name in ("goal_region_low", "goal_region_high"):
            object.__setattr__(self, name, as_vec3(f"env.{name}", getattr(self, name)))
        if any(low > high for low, high in zip(self.goal_region_low, self.goal_region_high)):
            raise ConfigError(
                f"env.goal_region_low={list(self.goal_region_low)} must not exceed "
                f"env.goal_region_high={list(self.goal_region_high)} on any axis"
            )
        if not isinstance(self.max_episode_steps, int) or self.max_episode_steps <= 0:
            raise ConfigError(
                f"env.max_episode_steps={self.max_episode_steps!r} must be a positive int"
            )
        if not 0 <= self.arena_z_min < self.arena_z_max:
            raise ConfigError(f"env.arena_z_min={self.arena_z_min} must be in [0, arena_z_max)")
        for name in (
            "init_position_noise",
            "init_tilt_noise",
            "init_yaw_noise",
            "init_angular_velocity_noise",
            "mass_noise",
            "thrust_noise",
            "progress_weight",
            "goal_reward",
            "crash_penalty",
            "out_of_bounds_penalty",
        ):
            check_at_least_zero(f"env.{name}", getattr(self, name))
        if self.mass_noise >= 1 or self.thrust_noise >= 1:
            raise ConfigError("env.mass_noise and env.thrust_noise must be below 1")
        goals = tuple(as_vec3("env.goals[i]", goal) for goal in self.goals)
        if not goals:
            raise ConfigError("env.goals must hold at least one goal")
        object.__setattr__(self, "goals", goals)
        for goal in goals + (
            (self.goal_region_low, self.goal_region_high) if self.goal_sampling == "uniform" else ()
        ):
            self.check_inside_arena(goal)
        if isinstance(self.controller, dict):
            object.__setattr__(self, "controller", ControllerConfig(**self.controller))
        if isinstance(self.energy, dict):
            object.__setattr__(self, "energy", EnergyConfig(**self.energy))
        self._check_start()

    def _check_start(self) -> None:
        """Start, start noise and goal radius against the arena and the goals (section 3.5)."""
        w = self.arena_half_width
        if self.goal_radius >= w:
            raise ConfigError(
                f"env.goal_radius={self.goal_radius} must be below env.arena_half_width={w}"
            )
        x, y, _ = self.start  # z: the rest height on the feet replaces it
        if not (-w <= x <= w and -w <= y <= w):
            raise ConfigError(
                f"env.start={list(self.start)} is outside the arena: x and y must be within +-{w}"
            )
        room = w - max(abs(x), abs(y))
        if START_NOISE_STDS * self.init_position_noise > room:
            raise ConfigError(
                f"env.init_position_noise={self.init_position_noise} must be at most "
                f"{room / START_NOISE_STDS:g}: {START_NOISE_STDS} stds of the start offset stay "
                f"inside the arena (|x|, |y| <= {w})"
            )
        for goal in self.goals:
            if math.dist(goal, self.start) <= self.goal_radius:
                raise ConfigError(
                    f"env.goals holds {list(goal)}, within env.goal_radius={self.goal_radius} of "
                    f"env.start={list(self.start)}: every episode would succeed at its first step"
                )

    def check_inside_arena(self, point: Sequence[float]) -> None:
        """Raise ConfigError naming `point` if it lies outside the arena (section 3.5)."""
        x, y, z = point
        w = self.arena_half_width
        if not (-w <= x <= w and -w <= y <= w and self.arena_z_min <= z <= self.arena_z_max):
            raise ConfigError(
                f"goal {tuple(point)} is outside the arena: x and y must be within +-{w}, "
                f"z within [{self.arena_z_min}, {self.arena_z_max}]"
            )

    def without_noise(self) -> EnvConfig:
        """This task from the nominal start with the nominal vehicle (every NO_NOISE field zero)."""
        return dataclasses.replace(self, **NO_NOISE)

    @property
    def observation_features(self) -> tuple[str, ...]:
        """Names of the observation entries, in order: eq. 1's, then those `observation` appends."""
        eq1 = OBSERVATION_FEATURES if self.observe_battery else OBSERVATION_FEATURES[:OBS_BATTERY]
        return eq1 + GOAL_FEATURES[self.observation]

    @property
    def observation_size(self) -> int:
        """7 with the battery level (eq. 1), 6 without; 3 more under observation=relative or
        direction."""
        return len(self.observation_features)

    @property
    def goal_features_slice(self) -> slice | None:
        """Where the entries `observation` appends sit (None under observation=eq1)."""
        appended = GOAL_FEATURES[self.observation]
        if not appended:
            return None
        first = self.observation_features.index(appended[0])
        return slice(first, first + len(appended))

    def observation_scale(self) -> tuple[float, ...]:
        """Per-feature scale (arena size, capacity) learners divide observations by; a goal
        offset has its axis's scale, so scaled offset = scaled goal - scaled position; the unit
        vector toward the goal has scale 1."""
        w, h = self.arena_half_width, self.arena_z_max
        axis = (w, w, h)
        scale = {"battery": self.battery_capacity}
        for names in (OBSERVATION_FEATURES[OBS_POSITION], OBSERVATION_FEATURES[OBS_GOAL]):
            scale.update(zip(names, axis))
        scale.update(zip(GOAL_OFFSET_FEATURES, axis))
        scale.update(dict.fromkeys(GOAL_DIRECTION_FEATURES, 1.0))  # already within [-1, 1]
        return tuple(scale[name] for name in self.observation_features)
