"""Stable-Baselines3's TD3 on goal A through the gymnasium adapter: success and wall time.

An example for gymnasium users, not run in CI (torch is heavy). Install Stable-Baselines3 and
a CPU torch into a venv of its own, beside the package with its `[gym]` extra:

    python -m venv .venv-sb3
    .venv-sb3/bin/pip install -e ".[gym]" stable-baselines3 torch \\
        --extra-index-url https://download.pytorch.org/whl/cpu
    .venv-sb3/bin/python -m benchmarks.sb3_td3_goal_a --timesteps 100000

It trains SB3's TD3 on `QuadNavGymEnv("goalA", physics=...)` (actions in m/s, episodes end as
`terminated` or, at the time limit, `truncated`, which SB3 bootstraps through), then flies the
deterministic policy for `--episodes` episodes and prints success rate, battery used on the
successful ones, and the wall time of training. Returns the row.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks import record


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Train, evaluate, print the row and return it."""
    parser = record.benchmark_parser(__doc__, first_line_only=True)
    parser.add_argument("--timesteps", type=int, default=100_000)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--physics", default="rigid", choices=("rigid", "mjx"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        from stable_baselines3 import TD3
        from stable_baselines3.common.noise import NormalActionNoise
    except ImportError as err:
        raise SystemExit(
            f"{err}: install stable-baselines3 and torch as this module's docstring says"
        ) from None
    from quadnav_jax.envs.gymnasium_adapter import QuadNavGymEnv

    env = QuadNavGymEnv("goalA", physics=args.physics)
    limit = env.action_space.high
    noise = NormalActionNoise(mean=np.zeros(3), sigma=0.2 * limit)
    model = TD3(
        "MlpPolicy",
        env,
        action_noise=noise,
        learning_starts=2_000,
        gamma=0.98,
        policy_kwargs={"net_arch": [128, 128]},
        seed=args.seed,
        verbose=0,
    )
    started = time.time()
    model.learn(total_timesteps=args.timesteps)
    train_wall = time.time() - started
    successes, batteries = 0, []
    for episode in range(args.episodes):
        obs, _ = env.reset(seed=10_000 + episode)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        if info["is_success"]:
            successes += 1
            batteries.append(float(info["battery_used"]))
    row = {
        "trainer": "sb3_td3",
        "physics": args.physics,
        "timesteps": args.timesteps,
        "train_wall_s": train_wall,
        "success_rate": successes / args.episodes,
        "battery_used_mean": float(np.mean(batteries)) if batteries else None,
    }
    print(
        f"SB3 TD3, goalA ({args.physics}): {args.timesteps} steps in {train_wall:.0f} s; "
        f"success {100 * row['success_rate']:.0f}% of {args.episodes}, battery "
        f"{row['battery_used_mean'] if batteries else '-'}"
    )
    return [row]


if __name__ == "__main__":
    main()
