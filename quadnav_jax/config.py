"""Immutable, validated configuration: the one place every default of quadnav_jax is written.

The YAML files under experiments/ only override these defaults; hydra is given these dataclasses as
its schema, so an unknown key or a value of the wrong type is rejected before anything runs.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import typing
from collections.abc import Sequence
from typing import Any, NamedTuple

Vec3 = tuple[float, float, float]

# Paper section 4.1: start [0, 0, 0], goal A and goal B.
GOAL_A: Vec3 = (-10.0, 10.0, 3.0)
GOAL_B: Vec3 = (5.0, -10.0, 2.0)

PHYSICS_CHOICES = ("mjx", "rigid")


class EvalGrid(NamedTuple):
    """A run's periodic evaluations (`RunConfig.eval_grid`)."""

    every_episodes: int
    """Expected training episodes between two evaluations."""
    episodes: int
    """Episodes flown by each evaluation."""


EVAL_GRID_BY_PHYSICS = {"rigid": (100, 50), "mjx": (400, 20)}
"""(eval_every_episodes, eval_episodes) of a run that leaves them at 0, by `env.physics`. A solve
is seen up to one interval after it happened, so a finer grid finds it sooner: on goal A with
rigid physics 100 and 50 took 20% fewer transitions to solve than 400 and 20 over five seeds
(2-core CPU, BENCHMARKS.md "Findings"), for ~10 ms per evaluation. An MJX evaluation costs
seconds on a CPU: four times as many, and longer ones, would cost more than they save."""
"""Physics backends (quadnav_jax.physics.make_physics builds them by these names)."""

# The observation of eq. 1: [x, y, z, goal_x, goal_y, goal_z, battery] (no battery entry when
# `EnvConfig.observe_battery` is False), followed under `EnvConfig.observation=relative` by the
# goal-relative vector [goal_x - x, goal_y - y, goal_z - z]. The one home of its layout: eq. 1's
# entries keep their places in both layouts.
OBS_POSITION = slice(0, 3)
OBS_GOAL = slice(3, 6)
OBS_BATTERY = 6
OBSERVATION_FEATURES = ("x", "y", "z", "goal_x", "goal_y", "goal_z", "battery")
"""Names of the entries of eq. 1, in order; the battery level exists only where it is observed."""
GOAL_OFFSET_FEATURES = ("goal_dx", "goal_dy", "goal_dz")
"""Names of the goal-relative entries (goal - position) appended by `observation=relative`."""
OBSERVATION_CHOICES = ("eq1", "relative")
"""'eq1': the paper's observation; 'relative': eq. 1 followed by goal - position."""
BATTERY_VELOCITY_CHOICES = ("measured", "commanded")
ENERGY_MODEL_CHOICES = ("eq3", "rotor_power")
"""Battery models: the paper's eq. 3, or electrical rotor power into a battery (docs/energy.md)."""
GOAL_SAMPLING_CHOICES = ("fixed", "uniform")
REWARD_CHOICES = ("shaped", "sparse")
"""Eq. 4 whole ('shaped'), or only its goal bonus and failure penalties ('sparse')."""


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the value and the valid choices."""


LEARNING_RATE_MAX = 1.0
"""Upper bound of every learning rate: Adam's step is about lr per update, in parameter units."""
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
"""An experiment name is a plain identifier: it becomes part of folder and file names."""
REPLAY_MIN_STEPS_PER_ENV = 2
"""The replay buffer holds buffer_size // num_envs steps per env and needs at least 2 of them
(training/replay.py: flashbax's time axis is never shorter than the sampled length plus one)."""
START_NOISE_STDS = 3
"""The start's x/y offset is drawn with std init_position_noise: this many stds stay in the arena."""


@functools.cache
def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls, globals())


def check_value_type(name: str, hint: Any, value: Any) -> Any:
    """`value` checked against annotation `hint` (an int is accepted for a float and converted)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}={value!r} must be true or false")
    elif hint is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(f"{name}={value!r} must be an integer")
    elif hint is float:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise ConfigError(f"{name}={value!r} must be a number")
        if not math.isfinite(value):
            raise ConfigError(f"{name}={value!r} must be a finite number")
        return float(value)
    elif hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}={value!r} must be a string")
    elif origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(
                f"{name}={value!r} must be a list: write {name}=[{value}]"
                if args and args[0] is str
                else f"{name}={value!r} must be a list in brackets: {name}=[...]"
            )
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(check_value_type(f"{name}[{i}]", args[0], v) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{name}={value!r} must hold {len(args)} values")
        return tuple(
            check_value_type(f"{name}[{i}]", a, v) for i, (a, v) in enumerate(zip(args, value))
        )
    return value


def _check_types(config: Any, section: str) -> None:
    """Every field of dataclass `config` of its annotated type, every float finite (in place)."""
    for field_name, hint in _field_types(type(config)).items():
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            continue  # a section validates itself
        value = check_value_type(f"{section}{field_name}", hint, getattr(config, field_name))
        object.__setattr__(config, field_name, value)


def _learning_rate(name: str, value: float) -> None:
    if not 0 < value <= LEARNING_RATE_MAX:
        raise ConfigError(f"{name}={value!r} must be in (0, {LEARNING_RATE_MAX}]")


def _probability(name: str, value: float) -> None:
    if not 0 <= value <= 1:
        raise ConfigError(f"{name}={value!r} must be a probability in [0, 1]")


def _at_least_zero(name: str, value: float) -> None:
    if not value >= 0:
        raise ConfigError(f"{name}={value!r} must be a finite number >= 0")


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
    """Largest tilt the velocity loop may ask for (rad) while it asks for at least the weight."""
    min_lift: float = 0.1
    """Least vertical force the velocity loop asks for, as a fraction of the weight. A descent
    request below it leaves the horizontal request as it is, so the asked tilt reaches
    atan(tan(max_tilt) / min_lift) (1.43 rad at the defaults) with little thrust left to steer."""

    def __post_init__(self) -> None:
        _check_types(self, "env.controller.")
        for field in dataclasses.fields(self):
            _positive(f"env.controller.{field.name}", getattr(self, field.name))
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
        _positive("env.energy.capacity_wh", self.capacity_wh)
        _positive("env.energy.cutoff_voltage", self.cutoff_voltage)
        if not isinstance(self.cells_in_series, int) or self.cells_in_series < 1:
            raise ConfigError(
                f"env.energy.cells_in_series={self.cells_in_series!r} must be an int >= 1"
            )
        if not 0 < self.initial_soc <= 1:
            raise ConfigError(f"env.energy.initial_soc={self.initial_soc} must be in (0, 1]")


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
    """'eq1' (the paper's) or 'relative' (eq. 1 followed by goal - position, one feature that
    means the same for every goal; not in the paper: BENCHMARKS.md, "Findings")."""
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
        _check_types(self, "env.")
        _choice("env.physics", self.physics, PHYSICS_CHOICES)
        _choice("env.battery_velocity", self.battery_velocity, BATTERY_VELOCITY_CHOICES)
        _choice("env.goal_sampling", self.goal_sampling, GOAL_SAMPLING_CHOICES)
        _choice("env.energy_model", self.energy_model, ENERGY_MODEL_CHOICES)
        _choice("env.observation", self.observation, OBSERVATION_CHOICES)
        _choice("env.reward", self.reward, REWARD_CHOICES)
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
            _positive(f"env.{name}", getattr(self, name))
        velocity_limit = _vec3("env.velocity_limit", self.velocity_limit)
        if min(velocity_limit) <= 0:
            raise ConfigError(f"env.velocity_limit={self.velocity_limit} must be positive")
        object.__setattr__(self, "velocity_limit", velocity_limit)
        object.__setattr__(self, "start", _vec3("env.start", self.start))
        for name in ("goal_region_low", "goal_region_high"):
            object.__setattr__(self, name, _vec3(f"env.{name}", getattr(self, name)))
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
            _at_least_zero(f"env.{name}", getattr(self, name))
        if self.mass_noise >= 1 or self.thrust_noise >= 1:
            raise ConfigError("env.mass_noise and env.thrust_noise must be below 1")
        goals = tuple(_vec3("env.goals[i]", goal) for goal in self.goals)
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
        """Names of the observation entries, in order: eq. 1's, then the goal-relative ones."""
        eq1 = OBSERVATION_FEATURES if self.observe_battery else OBSERVATION_FEATURES[:OBS_BATTERY]
        return eq1 + (GOAL_OFFSET_FEATURES if self.observation == "relative" else ())

    @property
    def observation_size(self) -> int:
        """7 with the battery level (eq. 1), 6 without; 3 more under observation=relative."""
        return len(self.observation_features)

    @property
    def goal_offset_slice(self) -> slice | None:
        """Where goal - position sits in the observation (None under observation=eq1)."""
        if self.observation != "relative":
            return None
        first = self.observation_features.index(GOAL_OFFSET_FEATURES[0])
        return slice(first, first + len(GOAL_OFFSET_FEATURES))

    def observation_scale(self) -> tuple[float, ...]:
        """Per-feature scale (arena size, capacity) learners divide observations by; a goal
        offset has its axis's scale, so scaled offset = scaled goal - scaled position."""
        w, h = self.arena_half_width, self.arena_z_max
        axis = (w, w, h)
        scale = {"battery": self.battery_capacity}
        for names in (OBSERVATION_FEATURES[OBS_POSITION], OBSERVATION_FEATURES[OBS_GOAL]):
            scale.update(zip(names, axis))
        scale.update(zip(GOAL_OFFSET_FEATURES, axis))
        return tuple(scale[name] for name in self.observation_features)


def replace(config: Any, **changes: Any) -> Any:
    """A copy of a frozen config with `changes` applied (and validated again)."""
    return dataclasses.replace(config, **changes)


ALGO_CHOICES = ("td3", "ddpg")
EXPLORATION_CHOICES = ("ou", "gaussian")
EPSILON_CLOCK_CHOICES = ("transitions", "env_steps")
"""What epsilon's step counts: transitions of all envs together, or control steps of one env."""


@dataclasses.dataclass(frozen=True)
class AgentConfig:
    """Learner hyperparameters; defaults are Table 1 of the paper where it gives one.

    One actor-critic learner serves both algorithms: `num_critics`, `policy_noise`, `noise_clip`
    and `policy_delay` pick it, and their values for DDPG and TD3 are set only by
    experiments/algo/ddpg.yaml and td3.yaml (the defaults below are the paper's Algorithm 1).
    The scalars (learning rates, tau, gamma, noise scales, epsilon schedule) become traced values
    in the learner (agents/hyperparams.py), so a new value does not recompile and a batch of
    values can be vmapped; the sizes and switches are static.
    """

    algo: str = "ddpg"
    """Name of the algorithm the fields below make ('ddpg' or 'td3'): labels runs and reports."""
    num_critics: int = 1
    """Critics in the ensemble; the target takes their minimum (TD3's clipped double Q: 2)."""
    actor_hidden_sizes: tuple[int, ...] = (128, 128)
    """Actor MLP widths (the paper: 3 x 64 in sec. 4.2, 128 everywhere in sec. 4.4)."""
    critic_hidden_sizes: tuple[int, ...] = (128, 128)
    """Critic MLP widths."""
    actor_lr: float = 1e-4
    """Table 1."""
    critic_lr: float = 1e-3
    """Table 1."""
    tau: float = 0.125
    """Table 1: soft target update rate."""
    gamma: float = 0.98
    """Table 1: discount."""
    policy_noise: float = 0.0
    """Std of the target policy smoothing noise on mu'(s') (normalised actions); 0 = none."""
    noise_clip: float = 0.5
    """Clip of the target smoothing noise."""
    policy_delay: int = 1
    """Critic updates per actor and target update."""
    max_grad_norm: float = 0.0
    """Global-norm gradient clipping; 0 disables it."""
    critic_layer_norm: bool = False
    """LayerNorm after each hidden layer of the critic (not in the paper)."""
    exploration: str = "ou"
    """'ou' (the paper's Ornstein-Uhlenbeck noise) or 'gaussian' (TD3's default)."""
    ou_theta: float = 0.6
    """OU mean reversion (the text's 'decay rate')."""
    ou_sigma: float = 0.3
    """OU volatility (the text's 'rho')."""
    ou_mu: float = 0.0
    """OU mean (the text's 'sigma = 0')."""
    gaussian_std: float = 0.1
    """Std of Gaussian exploration noise (normalised actions)."""
    epsilon_start: float = 1.0
    """Scale of the exploration noise at step 0 (section 3.4)."""
    epsilon_decay: float = 1e-5
    """Linear fall of the noise scale per tick of `epsilon_clock` (Table 1's 1e-5 per step)."""
    epsilon_clock: str = "env_steps"
    """What one tick of epsilon's clock is: 'transitions' (one transition of any env: epsilon
    falls with the data collected, as in the paper's one-env run) or 'env_steps' (one control
    step of every env at once: each env follows the one-env schedule, so with 64 envs epsilon
    is still 0.97 after 200k transitions). With one env (preset=paper) the two are the same."""
    epsilon_min: float = 0.0
    """Floor of the noise scale."""

    def __post_init__(self) -> None:
        _check_types(self, "agent.")
        _choice("agent.algo", self.algo, ALGO_CHOICES)
        _choice("agent.exploration", self.exploration, EXPLORATION_CHOICES)
        _choice("agent.epsilon_clock", self.epsilon_clock, EPSILON_CLOCK_CHOICES)
        for name in ("actor_lr", "critic_lr", "tau", "gamma"):
            _positive(f"agent.{name}", getattr(self, name))
        for name in ("actor_lr", "critic_lr"):
            _learning_rate(f"agent.{name}", getattr(self, name))
        if self.tau > 1 or self.gamma >= 1:
            raise ConfigError(f"agent.tau={self.tau} must be <= 1 and agent.gamma={self.gamma} < 1")
        for name in (
            "policy_noise",
            "noise_clip",
            "max_grad_norm",
            "ou_theta",
            "ou_sigma",
            "gaussian_std",
            "epsilon_start",
            "epsilon_decay",
            "epsilon_min",
        ):
            _at_least_zero(f"agent.{name}", getattr(self, name))
        if self.epsilon_min > self.epsilon_start:
            raise ConfigError(
                f"agent.epsilon_min={self.epsilon_min} must not exceed "
                f"agent.epsilon_start={self.epsilon_start}"
            )
        for name in ("actor_hidden_sizes", "critic_hidden_sizes"):
            if not getattr(self, name) or min(getattr(self, name)) <= 0:
                raise ConfigError(
                    f"agent.{name}={list(getattr(self, name))} must be positive widths, "
                    f"e.g. agent.{name}=[128,128]"
                )
        for name in ("policy_delay", "num_critics"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ConfigError(f"agent.{name}={value!r} must be an int >= 1")


PID_INIT_CHOICES = ("pid1", "pid2")
"""Paper gains (section 4.3) a PID tuning may start from."""
GRADIENT_PHYSICS_CHOICES = PHYSICS_CHOICES
"""Backends analytic policy gradients may backpropagate through (both contact-free in flight)."""


def _positive_ints(section: str, config: Any, names: Sequence[str]) -> None:
    for name in names:
        value = getattr(config, name)
        if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
            raise ConfigError(f"{section}.{name}={value!r} must be a positive int")


@dataclasses.dataclass(frozen=True)
class TunePIDConfig:
    """`quadnav_jax.differentiable.tune_pid`: the paper's PID gains fitted by Adam through the rollout."""

    init: str = "pid2"
    """Gains the tuning starts from: 'pid1' or 'pid2' (section 4.3)."""
    episodes: int = 16
    """Noisy episodes per Adam step (fresh ones every step)."""
    horizon: int = 90
    """Control steps of each tuning episode."""
    iterations: int = 40
    """Adam steps."""
    lr: float = 0.1
    """Adam learning rate on the log-gains."""
    miss_penalty: float = 10.0
    """Battery units per metre left to the goal at the horizon."""
    eval_episodes: int = 100
    """Held-out real-env episodes (seeded by eval_seed) comparing the initial and the tuned gains."""

    def __post_init__(self) -> None:
        _check_types(self, "tune_pid.")
        _choice("tune_pid.init", self.init, PID_INIT_CHOICES)
        _positive_ints("tune_pid", self, ("episodes", "horizon", "eval_episodes"))
        if not isinstance(self.iterations, int) or self.iterations < 0:
            raise ConfigError(f"tune_pid.iterations={self.iterations!r} must be an int >= 0")
        _learning_rate("tune_pid.lr", self.lr)
        _positive("tune_pid.miss_penalty", self.miss_penalty)


@dataclasses.dataclass(frozen=True)
class LowerBoundConfig:
    """`quadnav_jax.differentiable.lower_bound`: the least-battery open-loop plan to the goal."""

    iterations: int = 300
    """Adam steps on the plan."""
    lr: float = 0.05
    """Adam learning rate on the raw (pre-tanh) commands."""
    steps: int = 0
    """Plan length in control steps; 0 means the straight line's duration plus 8 (take-off, braking)."""
    margin: float = 0.1
    """Arrival is asked within goal_radius - margin (m), so the plan also arrives by the hard rule."""
    miss_penalty: float = 20.0
    """Battery units per metre left to the goal at the horizon."""
    temperature_start: float = 0.1
    """Width (m) of the smooth arrival at the first step; annealed geometrically to temperature_end."""
    temperature_end: float = 0.02
    """Width (m) of the smooth arrival at the last step."""

    def __post_init__(self) -> None:
        _check_types(self, "lower_bound.")
        if not isinstance(self.iterations, int) or self.iterations < 0:
            raise ConfigError(f"lower_bound.iterations={self.iterations!r} must be an int >= 0")
        if not isinstance(self.steps, int) or self.steps < 0:
            raise ConfigError(
                f"lower_bound.steps={self.steps!r} must be an int >= 0 (0: automatic)"
            )
        for name in ("lr", "miss_penalty", "temperature_start", "temperature_end"):
            _positive(f"lower_bound.{name}", getattr(self, name))
        _learning_rate("lower_bound.lr", self.lr)
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ConfigError(f"lower_bound.margin={self.margin!r} must be a finite number >= 0")


@dataclasses.dataclass(frozen=True)
class GradientHealthConfig:
    """`quadnav_jax.differentiable.gradient_health`: gradient norms of the rollout cost by horizon."""

    horizons: tuple[int, ...] = (1, 2, 5, 10, 20, 40, 60, 80)
    """Horizons (control steps) of the table; one compiled rollout of the longest serves them all."""
    episodes: int = 4
    """Noisy episodes of the PID-gain gradient."""

    def __post_init__(self) -> None:
        _check_types(self, "gradient_health.")
        _positive_ints("gradient_health", self, ("episodes",))
        horizons = tuple(self.horizons)
        if not horizons or not all(
            isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in horizons
        ):
            raise ConfigError(f"gradient_health.horizons={self.horizons!r} must be positive ints")
        object.__setattr__(self, "horizons", tuple(sorted(set(horizons))))


@dataclasses.dataclass(frozen=True)
class APGConfig:
    """`quadnav_jax.differentiable.apg`: analytic policy gradients through short rollout segments."""

    iterations: int = 400
    """Budget: segments trained on (one Adam step each)."""
    max_seconds: float = 0.0
    """Budget: stop at the first evaluation after this wall time since process start; 0: none."""
    horizon: int = 16
    """Control steps per iteration's segment (backpropagated through, then continued from)."""
    truncation: int = 0
    """Cut the gradient every this many steps inside a segment; 0 means once per segment."""
    num_envs: int = 64
    """Noisy episodes flown in parallel."""
    lr: float = 1e-3
    """Adam learning rate."""
    max_grad_norm: float = 10.0
    """Global-norm clip of the gradient before Adam."""
    progress_cost: float = 10.0
    """Battery units per metre of distance to the goal (~ eq. 3 drain per metre at the limit)."""
    reach_temperature: float = 0.1
    """Width (m) of the sigmoid that makes arrival within goal_radius smooth."""
    reset_alive: float = 0.05
    """An episode whose smooth not-arrived weight falls below this is reset (it has arrived)."""
    eval_every: int = 25
    """Iterations between evaluations in the real env."""
    eval_episodes: int = 20
    """Held-out real-env episodes per evaluation."""
    gradient_physics: str = "rigid"
    """Backend the gradients go through (contact-free); evaluations fly env.physics."""
    stop_on_solve: bool = False
    """Stop at the first evaluation at or above solved_success."""

    def __post_init__(self) -> None:
        _check_types(self, "apg.")
        _positive_ints(
            "apg", self, ("iterations", "horizon", "num_envs", "eval_every", "eval_episodes")
        )
        if not isinstance(self.truncation, int) or self.truncation < 0:
            raise ConfigError(f"apg.truncation={self.truncation!r} must be an int >= 0")
        for name in ("lr", "max_grad_norm", "progress_cost", "reach_temperature"):
            _positive(f"apg.{name}", getattr(self, name))
        _learning_rate("apg.lr", self.lr)
        if not (math.isfinite(self.max_seconds) and self.max_seconds >= 0):
            raise ConfigError(f"apg.max_seconds={self.max_seconds!r} must be a finite number >= 0")
        if not 0 <= self.reset_alive < 1:
            raise ConfigError(f"apg.reset_alive={self.reset_alive!r} must be in [0, 1)")
        _choice("apg.gradient_physics", self.gradient_physics, GRADIENT_PHYSICS_CHOICES)


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """One training or evaluation run: experiment, env, agent, and the loop's sizes and budgets."""

    name: str = "goalA"
    """Experiment name (set by the file experiments/experiment/<name>.yaml)."""
    seed: int = 0
    """Seed of the whole run (env resets, networks, noise, replay sampling)."""
    num_seeds: int = 1
    """Seeds trained at once with jax.vmap (seed, seed+1, ...)."""
    run_dir: str = ""
    """Output folder; empty means runs/<name>-<algo>-s<seed>."""
    resume: bool = False
    """Continue from the latest checkpoint in run_dir."""
    num_envs: int = 64
    """Parallel envs during training."""
    env_steps_per_iteration: int = 4
    """Control steps each env takes per jitted training iteration."""
    updates_per_iteration: int = 64
    """Gradient updates per training iteration."""
    batch_size: int = 256
    """Replay minibatch size (Table 1: 32)."""
    buffer_size: int = 200_000
    """Replay capacity in transitions (Table 1: 5000)."""
    learning_starts: int = 2_000
    """Transitions collected before the first update."""
    total_env_steps: int = 200_000
    """Training budget in transitions (all envs); 0 means use total_episodes."""
    total_episodes: int = 0
    """Alternative budget: stop after this many finished episodes (paper: 2500)."""
    eval_every_episodes: int = 0
    """Freeze and evaluate the policy every this many finished training episodes (paper: 50);
    0: by physics (EVAL_GRID_BY_PHYSICS)."""
    eval_episodes: int = 0
    """Episodes per periodic evaluation (paper: 10); 0: by physics (EVAL_GRID_BY_PHYSICS)."""
    final_eval_episodes: int = 100
    """Episodes of the final evaluation of the best model (paper: 100)."""
    eval_seed: int = 12345
    """Seed of the evaluation episodes (identical for every controller)."""
    solved_success: float = 0.99
    """A periodic evaluation at or above this success rate counts as solved (time to solve)."""
    target_success: float = 1.0
    """Stop early once a periodic evaluation reaches this success rate (1.0: never before budget)."""
    her_relabel_prob: float = 0.0
    """Probability of HER 'future' relabelling of a sampled transition; 0 disables HER."""
    checkpoint_every_iterations: int = 200
    """Save the latest checkpoint this often (and on Ctrl-C / SIGTERM)."""
    progress_bar: bool = True
    """Show a tqdm bar with episodes, success rate and env steps/s."""
    compilation_cache_dir: str = "~/.cache/quadnav_jax/xla"
    """JAX's persistent compilation cache: a rerun loads its compiled functions; empty disables."""
    overwrite: bool = False
    """Replace an earlier run in run_dir (its files deleted); without it such a folder is refused."""
    checkpoint_every_seconds: float = 60.0
    """Also save the latest checkpoint when this many seconds passed since the last save."""
    controllers: tuple[str, ...] = ("pid1", "pid2", "straight_line")
    """evaluate: controllers to compare on identical episodes."""
    agent_run: str = ""
    """evaluate: run directory of a trained agent (controller 'agent')."""
    nobattery_run: str = ""
    """evaluate: run directory of a trained no-battery agent (controller 'nobattery')."""
    out: str = ""
    """Output: evaluate's folder (eval.json, ...), a differentiable tool's JSON file or apg's run dir."""
    pid_tuned_path: str = ""
    """evaluate: JSON gains of controller 'pid_tuned'; empty means results/pid_tuned_<name>.json."""
    env: EnvConfig = dataclasses.field(default_factory=EnvConfig)
    """The task."""
    agent: AgentConfig = dataclasses.field(default_factory=AgentConfig)
    """The learner."""
    tune_pid: TunePIDConfig = dataclasses.field(default_factory=TunePIDConfig)
    """quadnav_jax.differentiable.tune_pid."""
    lower_bound: LowerBoundConfig = dataclasses.field(default_factory=LowerBoundConfig)
    """quadnav_jax.differentiable.lower_bound."""
    gradient_health: GradientHealthConfig = dataclasses.field(default_factory=GradientHealthConfig)
    """quadnav_jax.differentiable.gradient_health."""
    apg: APGConfig = dataclasses.field(default_factory=APGConfig)
    """quadnav_jax.differentiable.apg."""
    video: VideoConfig = dataclasses.field(default_factory=lambda: VideoConfig())
    """video: which episode, and how it is drawn."""
    report: ReportConfig = dataclasses.field(default_factory=lambda: ReportConfig())
    """report: where the runs are, where the tables and figures go."""
    brax: BraxConfig = dataclasses.field(default_factory=lambda: BraxConfig())
    """brax's PPO or SAC instead of the learner (algo=brax_ppo | brax_sac); off by default."""

    def __post_init__(self) -> None:
        _check_types(self, "")
        if not NAME_PATTERN.fullmatch(self.name):
            raise ConfigError(
                f"name={self.name!r} must be a plain identifier (letters, digits, '_' "
                f"and '-', starting with a letter or digit): it names folders and files"
            )
        for name in ("seed", "eval_seed"):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name}={getattr(self, name)} must be an int >= 0")
        for name in (
            "num_envs",
            "env_steps_per_iteration",
            "batch_size",
            "buffer_size",
            "final_eval_episodes",
            "num_seeds",
            "checkpoint_every_iterations",
        ):
            value = getattr(self, name)
            if not isinstance(value, int) or value <= 0:
                raise ConfigError(f"{name}={value!r} must be a positive int")
        for name in (
            "eval_every_episodes",
            "eval_episodes",
            "updates_per_iteration",
            "learning_starts",
            "total_env_steps",
            "total_episodes",
        ):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise ConfigError(f"{name}={value!r} must be an int >= 0")
        if self.total_env_steps == 0 and self.total_episodes == 0:
            raise ConfigError("set a budget: total_env_steps or total_episodes must be positive")
        _positive("checkpoint_every_seconds", self.checkpoint_every_seconds)
        for name in ("her_relabel_prob", "solved_success", "target_success"):
            _probability(name, getattr(self, name))
        self._check_replay_sizes()

    @property
    def eval_grid(self) -> EvalGrid:
        """The periodic evaluations this run makes: eval_every_episodes and eval_episodes, each
        0 replaced by its physics' value in EVAL_GRID_BY_PHYSICS."""
        every, episodes = EVAL_GRID_BY_PHYSICS[self.env.physics]
        return EvalGrid(self.eval_every_episodes or every, self.eval_episodes or episodes)

    def _check_replay_sizes(self) -> None:
        """Buffer, batch and learning-start sizes the replay buffer (training/replay.py) can hold."""
        least = REPLAY_MIN_STEPS_PER_ENV * self.num_envs
        if self.buffer_size < least:
            raise ConfigError(
                f"buffer_size={self.buffer_size} must be at least {REPLAY_MIN_STEPS_PER_ENV} * "
                f"num_envs = {least}: the replay buffer keeps buffer_size // num_envs steps per env "
                f"and needs {REPLAY_MIN_STEPS_PER_ENV}"
            )
        if self.batch_size > self.buffer_size:
            raise ConfigError(
                f"batch_size={self.batch_size} exceeds buffer_size={self.buffer_size}"
            )
        if self.learning_starts > self.buffer_size:
            raise ConfigError(
                f"learning_starts={self.learning_starts} exceeds buffer_size={self.buffer_size}: "
                f"the first update would wait for more transitions than the buffer holds"
            )


VIDEO_FORMATS = ("gif", "mp4")


@dataclasses.dataclass(frozen=True)
class VideoConfig:
    """`python -m quadnav_jax.video`: one evaluation episode per controller as a GIF or MP4."""

    episode: int = 0
    """Episode index of the evaluation (eval_seed, final_eval_episodes) to film."""
    fps: int = 16
    """Frames per second (poses are interpolated between control steps)."""
    format: str = "gif"
    """gif (pillow) or mp4 (needs an ffmpeg executable)."""
    width: int = 480
    """Frame width in pixels."""
    height: int = 360
    """Frame height in pixels."""

    def __post_init__(self) -> None:
        _check_types(self, "video.")
        _choice("video.format", self.format, VIDEO_FORMATS)
        for name in ("fps", "width", "height"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) <= 0:
                raise ConfigError(f"video.{name}={getattr(self, name)!r} must be a positive int")
        if not isinstance(self.episode, int) or self.episode < 0:
            raise ConfigError(f"video.episode={self.episode!r} must be an int >= 0")


@dataclasses.dataclass(frozen=True)
class ReportConfig:
    """`python -m quadnav_jax.report`: the paper's table and figures rebuilt from run folders."""

    runs: str = ""
    """Folder holding the training run folders (searched recursively); required."""
    out: str = "results"
    """Output folder of results_table.md, results.json and the figures."""
    extras: str = "results"
    """Folder of the differentiable tools' JSON (lower_bound_<exp>.json, pid_tuned_<exp>.json)."""
    figures: bool = True
    """Draw the figures (false: tables only)."""
    results_md: str = ""
    """Markdown file (RESULTS.md) whose energy section, between its marker comments, is
    rewritten; '' leaves every file outside `out` alone."""

    def __post_init__(self) -> None:
        _check_types(self, "report.")


BRAX_ALGORITHM_CHOICES = ("", "ppo", "sac")


@dataclasses.dataclass(frozen=True)
class BraxConfig:
    """brax's own trainers as baselines (quadnav_jax.apps.train_brax): their arguments, by name.

    Set by experiments/algo/brax_ppo.yaml and brax_sac.yaml; `RunConfig.num_envs`, `seed`,
    `eval_episodes` (brax's `num_eval_envs`: its evaluator runs one episode per env),
    `final_eval_episodes`, `eval_seed` and `solved_success` apply as to the project's learner.
    """

    algorithm: str = ""
    """'' (not a brax run), 'ppo' (brax.training.agents.ppo) or 'sac' (brax.training.agents.sac)."""
    num_timesteps: int = 400_000
    """brax's training budget in env steps (the project learner's is `total_env_steps`)."""
    num_evals: int = 21
    """Periodic evaluations over the budget (the first one before training)."""
    episode_length: int = 0
    """Env steps per episode under brax's wrappers; 0 means env.max_episode_steps."""
    action_repeat: int = 1
    """Env steps per policy action."""
    learning_rate: float = 3e-4
    """Adam step size (policy and value or critic)."""
    discounting: float = 0.97
    """Discount per policy step."""
    reward_scaling: float = 1.0
    """Factor on rewards inside the loss."""
    normalize_observations: bool = True
    """Running mean/std normalisation of observations."""
    batch_size: int = 64
    """PPO: unrolls per minibatch; SAC: transitions per gradient step."""
    unroll_length: int = 10
    """PPO: env steps per unroll."""
    num_minibatches: int = 4
    """PPO: minibatches per epoch."""
    num_updates_per_batch: int = 4
    """PPO: epochs over each collected batch."""
    entropy_cost: float = 1e-2
    """PPO: weight of the entropy bonus."""
    grad_updates_per_step: int = 8
    """SAC: gradient steps per vectorised env step."""
    min_replay_size: int = 2048
    """SAC: transitions collected before learning."""
    max_replay_size: int = 200_000
    """SAC: replay capacity."""

    def __post_init__(self) -> None:
        _check_types(self, "brax.")
        _choice("brax.algorithm", self.algorithm, BRAX_ALGORITHM_CHOICES)
        for name in (
            "num_timesteps",
            "num_evals",
            "action_repeat",
            "batch_size",
            "unroll_length",
            "num_minibatches",
            "num_updates_per_batch",
            "grad_updates_per_step",
            "min_replay_size",
            "max_replay_size",
        ):
            value = getattr(self, name)
            if not isinstance(value, int) or value <= 0:
                raise ConfigError(f"brax.{name}={value!r} must be a positive int")
        if not isinstance(self.episode_length, int) or self.episode_length < 0:
            raise ConfigError(f"brax.episode_length={self.episode_length!r} must be an int >= 0")
        for name in ("learning_rate", "discounting", "reward_scaling"):
            _positive(f"brax.{name}", getattr(self, name))
        if self.entropy_cost < 0 or self.discounting > 1:
            raise ConfigError("brax.entropy_cost must be >= 0 and brax.discounting <= 1")


def _build(cls: type, values: Any, where: str) -> Any:
    """Build dataclass `cls` from a plain mapping, rejecting unknown keys with the valid ones."""
    if isinstance(values, cls):
        return values
    if not isinstance(values, dict):
        raise ConfigError(f"{where or 'config'} must be a mapping, got {values!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(
            f"unknown key(s) {unknown} in {where or 'the run config'}; valid keys: {sorted(fields)}"
        )
    kwargs = {}
    for name, value in values.items():
        default = (
            fields[name].default_factory()
            if fields[name].default_factory is not dataclasses.MISSING
            else fields[name].default
        )  # type: ignore[misc]
        if dataclasses.is_dataclass(default):
            value = _build(type(default), value, f"{where}{name}.")
        elif isinstance(value, list):
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        elif isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        kwargs[name] = value
    return cls(**kwargs)


def run_config_from_dict(values: dict[str, Any]) -> RunConfig:
    """Validated RunConfig from a plain nested dict (as hydra composes it)."""
    return _build(RunConfig, values, "")


def to_dict(config: Any) -> dict[str, Any]:
    """Plain nested dict (tuples as lists) of a config, for YAML/JSON."""

    def plain(value: Any) -> Any:
        if isinstance(value, (tuple, list)):
            return [plain(v) for v in value]
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        return value

    return plain(dataclasses.asdict(config))
