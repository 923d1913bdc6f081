"""`AgentConfig`: the learner's hyperparameters (Table 1) and its algorithm and noise choices."""

from __future__ import annotations

import dataclasses

from quadnav_jax.config.validation import (
    ConfigError,
    check_at_least_zero,
    check_choice,
    check_learning_rate,
    check_positive,
    check_types,
)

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
    actor_lr_final_fraction: float = 1.0
    """The actor's learning rate falls linearly with the training budget spent, from actor_lr
    at the start to this fraction of it at the end (training/loop.py): late updates then move a
    solving actor less. 1: constant, Table 1's."""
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
    preactivation_penalty: float = 0.0
    """Weight of the mean squared pre-tanh action (summed over its 3 components) added to the
    actor's loss, as in the HER paper's DDPG; it keeps the actor out of tanh's flat tails. 0: none
    (the paper's Algorithm 1)."""

    def __post_init__(self) -> None:
        check_types(self, "agent.")
        check_choice("agent.algo", self.algo, ALGO_CHOICES)
        check_choice("agent.exploration", self.exploration, EXPLORATION_CHOICES)
        check_choice("agent.epsilon_clock", self.epsilon_clock, EPSILON_CLOCK_CHOICES)
        for name in ("actor_lr", "critic_lr", "tau", "gamma"):
            check_positive(f"agent.{name}", getattr(self, name))
        for name in ("actor_lr", "critic_lr"):
            check_learning_rate(f"agent.{name}", getattr(self, name))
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
            "preactivation_penalty",
            "actor_lr_final_fraction",
        ):
            check_at_least_zero(f"agent.{name}", getattr(self, name))
        if self.actor_lr_final_fraction > 1:
            raise ConfigError(
                f"agent.actor_lr_final_fraction={self.actor_lr_final_fraction} must be in [0, 1]: "
                "the fraction of actor_lr left at the end of the budget"
            )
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
