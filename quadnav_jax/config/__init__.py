"""Immutable, validated configuration: the one place every default of quadnav_jax is written.

The YAML files under experiments/ only override these defaults; hydra is given these dataclasses as
its schema, so an unknown key or a value of the wrong type is rejected before anything runs.

Its modules, one job each (every name below is importable from `quadnav_jax.config`):
    validation      ConfigError and the type, range and choice checks every section runs
    observation     the observation's layout (eq. 1, then the goal-relative entries)
    vehicle         ControllerConfig and EnergyConfig, the vehicle's sections of `env`
    env             EnvConfig, its choices and the paper's goals
    agent           AgentConfig and the learner's choices
    differentiable  the differentiable tools' sections (tune_pid, lower_bound, gradient_health, apg)
    tools           the video's, the report's and brax's sections
    run             RunConfig and its evaluation grid
    build           RunConfig from hydra's dict, a config to a plain dict, validated copies
"""

from __future__ import annotations

from quadnav_jax.config.agent import (
    ALGO_CHOICES,
    EPSILON_CLOCK_CHOICES,
    EXPLORATION_CHOICES,
    AgentConfig,
)
from quadnav_jax.config.build import replace, run_config_from_dict, to_dict
from quadnav_jax.config.differentiable import (
    GRADIENT_PHYSICS_CHOICES,
    PID_INIT_CHOICES,
    APGConfig,
    GradientHealthConfig,
    LowerBoundConfig,
    TunePIDConfig,
)
from quadnav_jax.config.env import (
    BATTERY_VELOCITY_CHOICES,
    ENERGY_MODEL_CHOICES,
    GOAL_A,
    GOAL_B,
    GOAL_SAMPLING_CHOICES,
    NO_NOISE,
    OBSERVATION_CHOICES,
    PHYSICS_CHOICES,
    REWARD_CHOICES,
    START_NOISE_STDS,
    EnvConfig,
)
from quadnav_jax.config.observation import (
    GOAL_DIRECTION_FEATURES,
    GOAL_FEATURES,
    GOAL_OFFSET_FEATURES,
    OBS_BATTERY,
    OBS_GOAL,
    OBS_POSITION,
    OBSERVATION_FEATURES,
)
from quadnav_jax.config.run import (
    EVAL_GRID_BY_PHYSICS,
    NAME_PATTERN,
    REPLAY_MIN_STEPS_PER_ENV,
    EvalGrid,
    RunConfig,
)
from quadnav_jax.config.tools import (
    BRAX_ALGORITHM_CHOICES,
    VIDEO_FORMATS,
    BraxConfig,
    ReportConfig,
    VideoConfig,
)
from quadnav_jax.config.validation import (
    LEARNING_RATE_MAX,
    ConfigError,
    Vec3,
    check_value_type,
    field_types,
)
from quadnav_jax.config.vehicle import ControllerConfig, EnergyConfig

__all__ = [
    "ALGO_CHOICES",
    "BATTERY_VELOCITY_CHOICES",
    "BRAX_ALGORITHM_CHOICES",
    "ENERGY_MODEL_CHOICES",
    "EPSILON_CLOCK_CHOICES",
    "EVAL_GRID_BY_PHYSICS",
    "EXPLORATION_CHOICES",
    "GOAL_A",
    "GOAL_B",
    "GOAL_DIRECTION_FEATURES",
    "GOAL_FEATURES",
    "GOAL_OFFSET_FEATURES",
    "GOAL_SAMPLING_CHOICES",
    "GRADIENT_PHYSICS_CHOICES",
    "LEARNING_RATE_MAX",
    "NAME_PATTERN",
    "NO_NOISE",
    "OBSERVATION_CHOICES",
    "OBSERVATION_FEATURES",
    "OBS_BATTERY",
    "OBS_GOAL",
    "OBS_POSITION",
    "PHYSICS_CHOICES",
    "PID_INIT_CHOICES",
    "REPLAY_MIN_STEPS_PER_ENV",
    "REWARD_CHOICES",
    "START_NOISE_STDS",
    "VIDEO_FORMATS",
    "APGConfig",
    "AgentConfig",
    "BraxConfig",
    "ConfigError",
    "ControllerConfig",
    "EnergyConfig",
    "EnvConfig",
    "EvalGrid",
    "GradientHealthConfig",
    "LowerBoundConfig",
    "ReportConfig",
    "RunConfig",
    "TunePIDConfig",
    "Vec3",
    "VideoConfig",
    "check_value_type",
    "field_types",
    "replace",
    "run_config_from_dict",
    "to_dict",
]
