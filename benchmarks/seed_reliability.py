"""How reliably does each experiment solve its task across seeds, with the best and the final actor?

For each experiment (`--experiments`, default every experiment config but the energy ones) and
each configuration (`--runs`, quoted strings of `python -m quadnav_jax.train` overrides), trains
`--num-seeds` seeds at once with `jax.jit(jax.vmap(make_train(config)))` (the code path of
`train ... num_seeds=N`), then flies every seed's best actor (best periodic evaluation) and final
actor (the end of training) on the same held-out episodes (`final_eval_episodes` of `eval_seed`)
and prints, per configuration and for each of the two actors: seeds solved (success at or above
the config's `solved_success`), mean success with a 95% bootstrap interval over seeds, battery of
the solving seeds; for a fixed set of several goals, every seed's success per goal (and the goals
a seed never reaches); the seeds whose final actor lost what the best one solved; transitions at
each seed's first periodic evaluation at or above `solved_success`, and how many of its later
periodic evaluations fell below it again (a learner that flips across the goal, seen while it
trains rather than only at the end); compile and train wall time.

    python -m benchmarks.seed_reliability --num-seeds 16 --runs "" "env.physics=rigid"
    python -m benchmarks.seed_reliability --num-seeds 2 --experiments goalA --runs "preset=tiny"

A seed run this way is the same learner as the Python loop of `train` (same iteration function);
only the evaluation grid differs (a fixed iteration interval, see training/loop.py).
"""

from __future__ import annotations

import json
import shlex
import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import record
from quadnav_jax.cli import compose_run_config, config_groups
from quadnav_jax.config import RunConfig, replace
from quadnav_jax.evaluation.metrics import bootstrap_ci
from quadnav_jax.report.reliability import recorded_config
from quadnav_jax.training.loop import make_train, make_train_fns

PAPER_ORDER = ("goalA", "goalB", "goalA_nobattery", "multigoal4", "anygoal")
"""The experiments of the paper (and anygoal) first; the others follow by name."""
ACTORS = {"best": "best_actor_params", "final": "final_actor_params"}
"""The two actors of every seed, by make_train's output key; "best" rows keep the unprefixed keys."""


def default_experiments() -> list[str]:
    """Every experiment config of the package but the energy ones (energy_*), paper's first."""
    names = {n for n in config_groups()["experiment"] if not n.startswith("energy_")}
    return [n for n in PAPER_ORDER if n in names] + sorted(names - set(PAPER_ORDER))


def goal_label(goal) -> str:
    """'[x, y, z]' of a goal, as the report labels it."""
    return "[" + ", ".join(f"{g:g}" for g in goal) + "]"


def actor_figures(config: RunConfig, episodes: dict, seeds: list[int], goals: list | None) -> dict:
    """Success per seed, seeds solved, mean [95% CI], battery; per goal where `goals` is given.
    `episodes` holds one actor's test episodes, [seeds, episodes] arrays (goal: [..., 3])."""
    success_per_episode = np.asarray(episodes["success"], float)
    success = success_per_episode.mean(axis=1)
    reached = success_per_episode.sum(axis=1)
    battery_used = np.asarray(episodes["battery_used"], float)
    battery = (battery_used * success_per_episode).sum(axis=1) / np.maximum(reached, 1.0)
    solved = success >= config.solved_success
    _, low, high = bootstrap_ci(success)
    figures = dict(
        seeds_solved=int(solved.sum()),
        success_mean=float(success.mean()),
        success_ci95=[float(low), float(high)],
        success_per_seed=success.tolist(),
        battery_per_seed=[float(b) if r else None for b, r in zip(battery, reached)],
        battery_solved_mean=float(battery[solved].mean()) if solved.any() else None,
    )
    if goals:
        goal_of = np.asarray(episodes["goal"], float)  # [seeds, episodes, 3]
        distance = np.linalg.norm(goal_of[:, :, None, :] - np.asarray(goals)[None, None], axis=-1)
        index = np.argmin(distance, axis=-1)  # [seeds, episodes]: which goal each episode had
        per_goal = [
            [
                float(success_per_episode[s][index[s] == g].mean())
                if np.any(index[s] == g)
                else None
                for g in range(len(goals))
            ]
            for s in range(len(seeds))
        ]
        figures["success_per_goal"] = per_goal  # [seed][goal]
        figures["goals_never_reached"] = {
            str(seed): [goal_label(goals[g]) for g, v in enumerate(row) if v == 0.0]
            for seed, row in zip(seeds, per_goal)
        }
    return figures


def first_solved_evaluation(curve: np.ndarray, solved: float) -> int | None:
    """Index of the first periodic evaluation of one seed's `curve` at or above `solved`."""
    reached = np.flatnonzero(np.asarray(curve) >= solved)
    return int(reached[0]) if reached.size else None


def evaluations_lost_after_solving(curve_success: np.ndarray, solved: float) -> list[int]:
    """Per seed (rows of `curve_success`, [seeds, evaluations]), the periodic evaluations below
    `solved` after that seed's first one at or above it; 0 for a seed that never solved."""
    lost = []
    for curve in np.asarray(curve_success):
        first = first_solved_evaluation(curve, solved)
        lost.append(0 if first is None else int(np.sum(curve[first + 1 :] < solved)))
    return lost


def run_config(
    overrides: list[str], num_seeds: int, first_seed: int, experiment: str | None = None
) -> dict:
    """Train `num_seeds` seeds of one configuration at once, test each seed's best and final
    actor on the same held-out episodes; one row of figures."""
    config = compose_run_config(([f"experiment={experiment}"] if experiment else []) + overrides)
    seeds = list(range(first_seed, first_seed + num_seeds))
    keys = jnp.stack([jax.random.PRNGKey(s) for s in seeds])
    train = jax.jit(jax.vmap(make_train(config)))
    started = time.time()
    compiled = train.lower(keys).compile()
    compile_s = time.time() - started
    started = time.time()
    out = jax.block_until_ready(compiled(keys))
    train_s = time.time() - started

    # The final test: every seed's best and final actor on the same episodes (eval_seed), no noise.
    test = make_train_fns(replace(config, eval_episodes=config.final_eval_episodes))
    test_key = jax.random.PRNGKey(config.eval_seed)
    fly = jax.jit(jax.vmap(test.evaluate_episodes, in_axes=(0, None)))
    started = time.time()
    episodes = {actor: jax.device_get(fly(out[key], test_key)) for actor, key in ACTORS.items()}
    eval_s = time.time() - started
    out = jax.device_get(out)

    env = config.env
    goals = [list(g) for g in env.goals] if env.goal_sampling == "fixed" else []
    goals = goals if len(goals) > 1 else None
    figures = {actor: actor_figures(config, episodes[actor], seeds, goals) for actor in ACTORS}
    curve_success = np.asarray(out["curve"]["eval_success"])  # [seeds, evals]
    transitions = np.asarray(out["curve"]["transitions"])
    firsts = [first_solved_evaluation(curve, config.solved_success) for curve in curve_success]
    first_solve = [
        None if first is None else int(transitions[i][first]) for i, first in enumerate(firsts)
    ]
    solving = [f for f in first_solve if f is not None]
    best, final = figures["best"], figures["final"]
    row = dict(
        overrides=" ".join(overrides),
        physics=config.env.physics,
        experiment=config.name,
        device=getattr(jax.devices()[0], "device_kind", jax.devices()[0].platform),
        seeds=seeds,
        num_seeds=num_seeds,
        solved_success=config.solved_success,
        test_episodes=config.final_eval_episodes,
        goals=[goal_label(g) for g in goals] if goals else None,
        **best,
        **{f"final_{key}": value for key, value in final.items()},
        # Solved by the best actor, not by the final one: what best-model selection hides.
        collapsed_seeds=[
            seed
            for seed, b, f in zip(seeds, best["success_per_seed"], final["success_per_seed"])
            if b >= config.solved_success > f
        ],
        first_solve_transitions=first_solve,
        first_solve_median=float(np.median(solving)) if solving else None,
        evaluations_lost_after_solving=evaluations_lost_after_solving(
            curve_success, config.solved_success
        ),
        # Every seed's periodic evaluations: the learning curves behind the two figures above.
        eval_transitions=[int(t) for t in transitions[0]],
        eval_success_per_seed=[[round(float(v), 3) for v in curve] for curve in curve_success],
        total_transitions=int(transitions[0][-1]),
        compile_s=compile_s,
        train_s=train_s,
        final_eval_s=eval_s,
        # The whole config it learned with, so that the report can tell a row of older defaults
        # from one of today's even where both ran the same overrides.
        config=recorded_config(config),
    )
    return row


def _interval(row: dict, prefix: str) -> str:
    low, high = row[f"{prefix}success_ci95"]
    return f"{row[f'{prefix}success_mean']:.2f} [{low:.2f}, {high:.2f}]"


def print_table(rows: list[dict]) -> None:
    """The rows as a plain-text table, then the per-goal lines of the multi-goal ones."""
    print(
        "\nexperiment | configuration | solved best / final | success best [95% CI] "
        "| success final [95% CI] | collapsed seeds | battery best (solved) "
        "| median first solved (transitions) | evaluations lost after solving, per seed "
        "| compile s | train s"
    )
    for r in rows:
        firsts = [f for f in r["first_solve_transitions"] if f is not None]
        median = "-" if r["first_solve_median"] is None else f"{int(r['first_solve_median'])}"
        battery = "-" if r["battery_solved_mean"] is None else f"{r['battery_solved_mean']:.1f}"
        print(
            f"{r['experiment']} | {r['overrides'] or '(defaults)'} | "
            f"{r['seeds_solved']}/{r['num_seeds']} / {r['final_seeds_solved']}/{r['num_seeds']} | "
            f"{_interval(r, '')} | {_interval(r, 'final_')} | {r['collapsed_seeds'] or '-'} | "
            f"{battery} | {median} ({len(firsts)} seeds) | {r['evaluations_lost_after_solving']} | "
            f"{r['compile_s']:.0f} | {r['train_s']:.0f}"
        )
    for r in rows:
        if not r["goals"]:
            continue
        print(f"\n{r['experiment']} {r['overrides'] or '(defaults)'}: success per goal")
        print("seed | actor | " + " | ".join(r["goals"]))
        for i, seed in enumerate(r["seeds"]):
            for actor, prefix in (("best", ""), ("final", "final_")):
                cells = [
                    "-" if v is None else f"{v:.2f}" for v in r[f"{prefix}success_per_goal"][i]
                ]
                print(f"{seed} | {actor} | " + " | ".join(cells))


def row_key(row: dict) -> tuple:
    """What a rerun replaces in --merge: a row of the same experiment, overrides and seeds."""
    return (row.get("experiment"), row.get("overrides"), tuple(row.get("seeds") or ()))


def main(argv: list[str] | None = None) -> list[dict]:
    """Run every experiment and configuration; print one JSON line each and the table, write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument(
        "--runs", nargs="+", default=[""], help="one quoted override string per configuration"
    )
    parser.add_argument(
        "--experiments",
        nargs="+",
        default=None,
        help="experiment configs to train each configuration on "
        f"(default: every one but energy_*: {' '.join(default_experiments())})",
    )
    parser.add_argument("--num-seeds", type=int, default=8)
    parser.add_argument("--first-seed", type=int, default=0)
    record.add_merge_option(parser)
    args, argv = record.parse_benchmark_args(parser, argv)
    experiments = args.experiments or default_experiments()
    print(
        f"jax {jax.__version__}, devices {jax.devices()}, {time.strftime('%Y-%m-%d %H:%M')}; "
        f"experiments {' '.join(experiments)}",
        flush=True,
    )
    command = record.command_line("seed_reliability", argv)
    # Per row, since --merge puts rows of several calls (and commits) into one day's file.
    commit = record.git_commit()
    rows = []
    for experiment in experiments:
        for spec in args.runs:
            row = run_config(shlex.split(spec), args.num_seeds, args.first_seed, experiment)
            row["command"], row["git_commit"] = command, commit
            rows.append(row)
            print(json.dumps(row), flush=True)
    print_table(rows)
    notes = None
    if args.merge:
        rows, notes = record.merge_with_todays_file(
            "seed_reliability", rows, args.results_dir, row_key
        )
    record.write_rows("seed_reliability", rows, argv, root=args.results_dir, notes=notes)
    return rows


if __name__ == "__main__":
    main()
