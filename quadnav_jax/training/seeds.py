"""The driver of several seeds at once: `train_seeds` vmaps `training.loop.make_train` (the
in-graph loop with its evaluations) over the seeds in one program, then writes each seed's run
folder (config, best and final actors, test curve) as a one-seed run has them."""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from quadnav_jax.agents import Hyperparams
from quadnav_jax.config import RunConfig, replace
from quadnav_jax.training import checkpoint
from quadnav_jax.training.loop import in_graph_schedule, make_train
from quadnav_jax.training.selection import NO_EVALUATION


def train_seeds(config: RunConfig, run_dir: Path) -> dict[str, Any]:
    """Train `num_seeds` seeds at once: jax.jit(jax.vmap(make_train(config)))(keys)."""
    seeds = [config.seed + i for i in range(config.num_seeds)]
    keys = jnp.stack([jax.random.PRNGKey(s) for s in seeds])
    print(f"training seeds {seeds} together (vmapped, in-graph evaluation)")
    per_iteration = config.num_envs * config.env_steps_per_iteration
    interval, num_evals = in_graph_schedule(config, per_iteration)
    total = interval * num_evals * per_iteration  # what make_train runs, per seed
    bar = tqdm(
        total=total,
        unit=" steps/seed",
        disable=not config.progress_bar,
        dynamic_ncols=True,
        file=sys.stdout,
        mininterval=1.0 if sys.stdout.isatty() else 15.0,
    )

    def progress(transitions, success):  # called from the device after each in-graph evaluation
        done = int(np.max(transitions))
        bar.update(max(0, done - bar.n))
        bar.set_postfix(
            eval_success=" ".join(f"{v:.2f}" for v in np.atleast_1d(success)), refresh=False
        )

    started = time.time()
    try:
        # The hyperparameters as an argument shared by the seeds: a new tau reuses the program.
        train = jax.jit(jax.vmap(make_train(config, progress), in_axes=(0, None)))
        out = jax.block_until_ready(train(keys, Hyperparams.from_config(config.agent)))
    finally:
        bar.close()
    wall = time.time() - started
    out = jax.device_get(out)
    for index, seed in enumerate(seeds):
        seed_dir = run_dir / f"seed{seed}"
        checkpoint.save_run_config(
            seed_dir, replace(config, seed=seed, num_seeds=1, run_dir=str(seed_dir))
        )
        params = jax.tree_util.tree_map(lambda x, i=index: x[i], out["best_actor_params"])
        best_info = {name: float(out[f"best_{name}"][index]) for name in NO_EVALUATION}
        checkpoint.save_best(seed_dir, 0, params, best_info)
        curve = {k: np.asarray(v[index]) for k, v in out["curve"].items()}
        # The actor at the end of training: the curve's last evaluation flew this very actor.
        final = jax.tree_util.tree_map(lambda x, i=index: x[i], out["final_actor_params"])
        checkpoint.save_final(
            seed_dir,
            interval * num_evals,
            final,
            dict(
                episodes=int(curve["episodes"][-1]),
                transitions=int(curve["transitions"][-1]),
                **{k: float(curve[k][-1]) for k in ("eval_return", "eval_success", "eval_battery")},
            ),
        )
        with (seed_dir / "test_curve.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(
                [
                    "episodes",
                    "transitions",
                    "return_mean",
                    "success_rate",
                    "battery_used_mean",
                    "seed",
                ]
            )
            for row in zip(
                curve["episodes"],
                curve["transitions"],
                curve["eval_return"],
                curve["eval_success"],
                curve["eval_battery"],
            ):
                writer.writerow(
                    [int(row[0]), int(row[1]), float(row[2]), float(row[3]), float(row[4]), seed]
                )
    return dict(
        status="finished",
        seeds=seeds,
        train_wall_s=wall,
        episodes=[int(e) for e in out["episodes"]],
    )
