"""Which goals does each seed solve? Seed reliability broken down by the goals of a fixed goal set.

For each configuration (a quoted string of `python -m quadnav_jax.train` overrides), trains
`--num-seeds` seeds at once (`jax.jit(jax.vmap(make_train(config)))`, as
benchmarks/seed_reliability.py does), then flies every seed's best and final actors on
`final_eval_episodes` held-out episodes of each goal alone (eval_seed) and prints one line per
configuration: mean success of best and final actors, seeds whose every goal is at or above
`solved_success`, each goal's mean success and the seeds below 90% on it.

    python -m benchmarks.per_goal_reliability --num-seeds 16 \\
        --runs "experiment=multigoal4 env.physics=rigid" \\
               "experiment=multigoal4 env.physics=rigid env.observation=relative"
"""

from __future__ import annotations

import json
import shlex
import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import record
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import replace
from quadnav_jax.training.loop import make_train, make_train_fns

GOAL_FAILED = 0.9
"""A seed below this success on a goal is listed as failing that goal."""


def run_config(overrides: list[str], num_seeds: int, first_seed: int) -> dict:
    """Train `num_seeds` seeds of one configuration at once; per-goal success of each."""
    config = compose_run_config(overrides)
    if config.env.goal_sampling != "fixed":
        raise SystemExit("per_goal_reliability needs a fixed goal set (env.goal_sampling=fixed)")
    seeds = list(range(first_seed, first_seed + num_seeds))
    keys = jnp.stack([jax.random.PRNGKey(s) for s in seeds])
    started = time.time()
    out = jax.device_get(jax.block_until_ready(jax.jit(jax.vmap(make_train(config)))(keys)))
    train_s = time.time() - started
    test_key = jax.random.PRNGKey(config.eval_seed)
    success = {"best": [], "final": []}  # [goal][seed]
    for goal in config.env.goals:
        single = replace(
            config,
            env=replace(config.env, goals=(goal,)),
            eval_episodes=config.final_eval_episodes,
        )
        evaluate = jax.jit(jax.vmap(make_train_fns(single).evaluate, in_axes=(0, None)))
        for which in success:
            result = jax.device_get(evaluate(out[f"{which}_actor_params"], test_key))
            success[which].append(np.asarray(result["eval_success"], float).tolist())
    best = np.asarray(success["best"])  # [goals, seeds]
    final = np.asarray(success["final"])
    return dict(
        overrides=" ".join(overrides),
        experiment=config.name,
        physics=config.env.physics,
        seeds=seeds,
        goals=[list(g) for g in config.env.goals],
        total_transitions=int(np.asarray(out["curve"]["transitions"])[0][-1]),
        best_success_per_goal_seed=best.tolist(),
        final_success_per_goal_seed=final.tolist(),
        best_success_mean=float(best.mean()),
        final_success_mean=float(final.mean()),
        seeds_all_goals_solved=int(np.all(best >= config.solved_success, axis=0).sum()),
        seeds_failing_per_goal=[
            [s for s, v in zip(seeds, row) if v < GOAL_FAILED] for row in best.tolist()
        ],
        train_s=train_s,
    )


def main(argv: list[str] | None = None) -> list[dict]:
    """Run every configuration; print one JSON line each and a summary, write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument("--runs", nargs="+", default=["experiment=multigoal4 env.physics=rigid"])
    parser.add_argument("--num-seeds", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0)
    args, argv = record.parse_benchmark_args(parser, argv)
    print(f"jax {jax.__version__}, devices {jax.devices()}", flush=True)
    rows = []
    for spec in args.runs:
        row = run_config(shlex.split(spec), args.num_seeds, args.first_seed)
        rows.append(row)
        print(json.dumps(row), flush=True)
        per_goal = np.asarray(row["best_success_per_goal_seed"]).mean(axis=1)
        print(
            f"{row['overrides']}: best {row['best_success_mean']:.3f} final "
            f"{row['final_success_mean']:.3f}, all goals solved by "
            f"{row['seeds_all_goals_solved']}/{len(row['seeds'])} seeds; per goal "
            + ", ".join(f"{v:.2f}" for v in per_goal)
            + f"; failing seeds per goal {row['seeds_failing_per_goal']}; train "
            f"{row['train_s']:.0f} s",
            flush=True,
        )
    record.write_rows("per_goal_reliability", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
