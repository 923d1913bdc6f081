"""A hyperparameter sweep in one compiled program: `jax.jit(jax.vmap(train))(keys, hparams)`.

    python -m benchmarks.hparam_sweep --key agent.tau --values 0.005,0.01,0.02,0.05,0.1,0.125,0.2,0.5 \
        [train overrides, e.g. env.physics=rigid total_env_steps=200000]

The learner's scalars (learning rates, tau, gamma, noise scales, epsilon schedule: the fields of
`quadnav_jax.agents.Hyperparams`) are traced values in the training state, so `make_train(config)`
trains one value per vmapped lane, every lane with the same seed: the values differ, nothing
else does. Per value it prints the final and best (by return, the selection rule of training)
periodic evaluation's success, return and battery, the transitions at the first evaluation at or
above `solved_success`, and the number of compiles of the train program (counted from JAX's
backend-compile events while it is compiled and run: 1).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

import jax
import jax.numpy as jnp

from benchmarks import record
from quadnav_jax.agents import Hyperparams
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import ConfigError, replace
from quadnav_jax.training.loop import make_train
from quadnav_jax.training.selection import best_evaluation_index

COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"


def parse_args(argv: Sequence[str]) -> tuple[argparse.Namespace, list[str]]:
    """(--key, --values, --seed) and the remaining `key=value` train overrides."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument(
        "--key", default="agent.tau", help="agent.<field> of quadnav_jax.agents.Hyperparams"
    )
    parser.add_argument("--values", default="0.005,0.01,0.02,0.05,0.1,0.125,0.2,0.5")
    parser.add_argument(
        "--seed", type=int, default=None, help="seed of every lane (default: the config's)"
    )
    record.add_results_option(parser)
    return parser.parse_known_args(list(argv))


def summarise(curve: dict, index: int, solved_success: float, best_actor_by: str) -> dict:
    """Final and best periodic evaluation of lane `index` (the best by the run's rule), and the
    transitions when first solved."""
    ret, success = curve["eval_return"][index], curve["eval_success"][index]
    battery, transitions = curve["eval_battery"][index], curve["transitions"][index]
    best = best_evaluation_index(
        best_actor_by, dict(eval_return=ret, eval_success=success, eval_battery=battery)
    )
    solved = [int(t) for t, s in zip(transitions, success) if s >= solved_success]
    return dict(
        final_success=float(success[-1]),
        final_return=float(ret[-1]),
        final_battery=float(battery[-1]),
        best_success=float(success[best]),
        best_return=float(ret[best]),
        best_battery=float(battery[best]),
        first_solved_transitions=solved[0] if solved else None,
    )


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Train every value of `--key` at once, print one table row per value, return the rows."""
    args, overrides = parse_args(sys.argv[1:] if argv is None else argv)
    config = compose_run_config(overrides)
    section, _, name = args.key.partition(".")
    if section != "agent" or name not in Hyperparams.names():
        raise ConfigError(
            f"--key {args.key!r} is not traced; valid keys: "
            f"{['agent.' + n for n in Hyperparams.names()]}"
        )
    values = [float(v) for v in args.values.split(",")]
    for value in values:  # each value validated as the command line would be
        replace(config.agent, **{name: value})
    seed = config.seed if args.seed is None else args.seed
    hparams = Hyperparams.sweep(config.agent, name, values)
    keys = jnp.stack([jax.random.PRNGKey(seed)] * len(values))

    compiles = []
    jax.monitoring.register_event_duration_secs_listener(
        lambda event, duration, **_: compiles.append(duration) if event == COMPILE_EVENT else None
    )
    train = jax.jit(jax.vmap(make_train(config)))
    started = time.time()
    before = len(compiles)
    compiled = train.lower(keys, hparams).compile()
    compile_s = time.time() - started
    started = time.time()
    out = jax.device_get(jax.block_until_ready(compiled(keys, hparams)))
    train_s = time.time() - started
    train_compiles = len(compiles) - before

    print(
        f"{config.name}, {config.agent.algo}, physics={config.env.physics}, seed {seed}, "
        f"{int(out['curve']['transitions'][0][-1])} transitions per value, {len(values)} values of {args.key}; "
        f"devices {jax.devices()}"
    )
    rows = [
        dict(
            key=args.key,
            value=value,
            **summarise(out["curve"], i, config.solved_success, config.best_actor_by),
            train_compiles=train_compiles,
            compile_s=compile_s,
            train_s=train_s,
        )
        for i, value in enumerate(values)
    ]
    columns = (
        "value",
        "final_success",
        "final_return",
        "final_battery",
        "best_success",
        "best_return",
        "best_battery",
        "first_solved_transitions",
    )
    print(" | ".join(columns))
    for row in rows:
        print(
            " | ".join(
                "-"
                if row[c] is None
                else f"{row[c]:.4g}"
                if isinstance(row[c], float)
                else str(row[c])
                for c in columns
            )
        )
    print(
        f"compiles of the train program: {train_compiles}; compile {compile_s:.1f} s, "
        f"train {train_s:.1f} s for all {len(values)} values; solved = success >= {config.solved_success}"
    )
    record.write_rows("hparam_sweep", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
