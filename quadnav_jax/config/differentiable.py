"""Sections of the differentiable tools: tune_pid, lower_bound, gradient_health and apg."""

from __future__ import annotations

import dataclasses
import math

from quadnav_jax.config.env import PHYSICS_CHOICES
from quadnav_jax.config.validation import (
    ConfigError,
    check_choice,
    check_learning_rate,
    check_positive,
    check_positive_ints,
    check_types,
)

PID_INIT_CHOICES = ("pid1", "pid2")
"""Paper gains (section 4.3) a PID tuning may start from."""
GRADIENT_PHYSICS_CHOICES = PHYSICS_CHOICES
"""Backends analytic policy gradients may backpropagate through (both contact-free in flight)."""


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
        check_types(self, "tune_pid.")
        check_choice("tune_pid.init", self.init, PID_INIT_CHOICES)
        check_positive_ints("tune_pid", self, ("episodes", "horizon", "eval_episodes"))
        if not isinstance(self.iterations, int) or self.iterations < 0:
            raise ConfigError(f"tune_pid.iterations={self.iterations!r} must be an int >= 0")
        check_learning_rate("tune_pid.lr", self.lr)
        check_positive("tune_pid.miss_penalty", self.miss_penalty)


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
        check_types(self, "lower_bound.")
        if not isinstance(self.iterations, int) or self.iterations < 0:
            raise ConfigError(f"lower_bound.iterations={self.iterations!r} must be an int >= 0")
        if not isinstance(self.steps, int) or self.steps < 0:
            raise ConfigError(
                f"lower_bound.steps={self.steps!r} must be an int >= 0 (0: automatic)"
            )
        for name in ("lr", "miss_penalty", "temperature_start", "temperature_end"):
            check_positive(f"lower_bound.{name}", getattr(self, name))
        check_learning_rate("lower_bound.lr", self.lr)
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
        check_types(self, "gradient_health.")
        check_positive_ints("gradient_health", self, ("episodes",))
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
        check_types(self, "apg.")
        check_positive_ints(
            "apg", self, ("iterations", "horizon", "num_envs", "eval_every", "eval_episodes")
        )
        if not isinstance(self.truncation, int) or self.truncation < 0:
            raise ConfigError(f"apg.truncation={self.truncation!r} must be an int >= 0")
        for name in ("lr", "max_grad_norm", "progress_cost", "reach_temperature"):
            check_positive(f"apg.{name}", getattr(self, name))
        check_learning_rate("apg.lr", self.lr)
        if not (math.isfinite(self.max_seconds) and self.max_seconds >= 0):
            raise ConfigError(f"apg.max_seconds={self.max_seconds!r} must be a finite number >= 0")
        if not 0 <= self.reset_alive < 1:
            raise ConfigError(f"apg.reset_alive={self.reset_alive!r} must be in [0, 1)")
        check_choice("apg.gradient_physics", self.gradient_physics, GRADIENT_PHYSICS_CHOICES)
