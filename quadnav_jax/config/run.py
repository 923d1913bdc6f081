"""`RunConfig`: one run's experiment, sections, loop sizes and budgets, and its evaluation grid."""

from __future__ import annotations

import dataclasses
import re
from typing import NamedTuple

from quadnav_jax.config.agent import AgentConfig
from quadnav_jax.config.differentiable import (
    APGConfig,
    GradientHealthConfig,
    LowerBoundConfig,
    TunePIDConfig,
)
from quadnav_jax.config.env import EnvConfig
from quadnav_jax.config.tools import BraxConfig, ReportConfig, VideoConfig
from quadnav_jax.config.validation import (
    ConfigError,
    check_at_least_zero,
    check_choice,
    check_positive,
    check_probability,
    check_types,
)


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

BEST_ACTOR_RULES = ("success_battery", "return")
"""success_battery: the highest success rate, then the least battery used by the episodes that
reached the goal, then the highest return. The task's figures of merit are success and battery
(section 4), and the return ranks them poorly: its progress term varies by up to 0.5 with where a
flight ends inside the goal sphere, while 5 battery units of eq. 4's penalty are worth 0.05.
return: the highest mean return, our reading of the paper's "best model" (the default, and what
preset=paper sets whatever the experiment chose). Goal A's experiment file chooses success_battery
(BENCHMARKS.md, "Findings": measured there; the other experiments' seeds ran with the return)."""

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
"""An experiment name is a plain identifier: it becomes part of folder and file names."""
REPLAY_MIN_STEPS_PER_ENV = 2
"""The replay buffer holds buffer_size // num_envs steps per env and needs at least 2 of them
(training/replay.py: flashbax's time axis is never shorter than the sampled length plus one)."""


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
    """Stop early once a periodic evaluation reaches this success rate (0: never before budget)."""
    target_battery: float = 0.0
    """With target_success, stop early only at an evaluation whose episodes that reached the goal
    used at most this much battery on average (0: success alone decides)."""
    best_actor_by: str = "return"
    """Which periodic evaluation's actor is kept as the best: return (the highest mean return, our
    reading of the paper) or success_battery (the highest success, then the least battery; goal A
    sets it). BEST_ACTOR_RULES; training/selection.py."""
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
    video: VideoConfig = dataclasses.field(default_factory=VideoConfig)
    """video: which episode, and how it is drawn."""
    report: ReportConfig = dataclasses.field(default_factory=ReportConfig)
    """report: where the runs are, where the tables and figures go."""
    brax: BraxConfig = dataclasses.field(default_factory=BraxConfig)
    """brax's PPO or SAC instead of the learner (algo=brax_ppo | brax_sac); off by default."""

    def __post_init__(self) -> None:
        check_types(self, "")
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
        check_positive("checkpoint_every_seconds", self.checkpoint_every_seconds)
        for name in ("her_relabel_prob", "solved_success", "target_success"):
            check_probability(name, getattr(self, name))
        check_at_least_zero("target_battery", self.target_battery)
        check_choice("best_actor_by", self.best_actor_by, BEST_ACTOR_RULES)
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
