"""Sections of the other tools: the video, the report, and brax's trainers as baselines."""

from __future__ import annotations

import dataclasses

from quadnav_jax.config.validation import ConfigError, check_choice, check_positive, check_types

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
        check_types(self, "video.")
        check_choice("video.format", self.format, VIDEO_FORMATS)
        for name in ("fps", "width", "height"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) <= 0:
                raise ConfigError(f"video.{name}={getattr(self, name)!r} must be a positive int")
        if not isinstance(self.episode, int) or self.episode < 0:
            raise ConfigError(f"video.episode={self.episode!r} must be an int >= 0")


@dataclasses.dataclass(frozen=True)
class ReportConfig:
    """`python -m quadnav_jax.report`: the paper's table and figures rebuilt from run folders."""

    runs: str = ""
    """Folder holding the training run folders (searched recursively); required, except beside
    `results_md` alone, which then gets only its seed-reliability section."""
    out: str = "results"
    """Output folder of results_table.md, results.json and the figures."""
    extras: str = "results"
    """Folder of the differentiable tools' JSON (lower_bound_<exp>.json, pid_tuned_<exp>.json)."""
    figures: bool = True
    """Draw the figures (false: tables only)."""
    results_md: str = ""
    """Markdown file (RESULTS.md) whose energy and seed-reliability sections, each between its
    marker comments, are rewritten; '' leaves every file outside `out` alone."""
    reliability: str = "results/benchmarks/seed_reliability"
    """Folder of benchmarks/seed_reliability.py's <YYYYMMDD>_<device>.json files: the rows at
    each experiment's current defaults become `results_md`'s seed-reliability section ('': no
    such section)."""

    def __post_init__(self) -> None:
        check_types(self, "report.")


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
        check_types(self, "brax.")
        check_choice("brax.algorithm", self.algorithm, BRAX_ALGORITHM_CHOICES)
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
            check_positive(f"brax.{name}", getattr(self, name))
        if self.entropy_cost < 0 or self.discounting > 1:
            raise ConfigError("brax.entropy_cost must be >= 0 and brax.discounting <= 1")
