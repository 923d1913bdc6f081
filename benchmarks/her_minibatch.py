"""What does HER relabel with? Statistics of the relabelled minibatches of one training run.

Trains one seed of a configuration with HER on (a quoted string of `python -m quadnav_jax.train`
overrides, `her_relabel_prob > 0`) with the iteration function of `train`, and after every block
of `--block` transitions samples `--batches` minibatches the way the learner does and prints:

  eval       success of the current actor on the periodic-evaluation episodes
  episodes   training episodes finished so far, and how they ended (success, crash-like, out of
             bounds, time limit)
  relabel    fraction of minibatch rows whose goal was relabelled, and of those the fraction that
             are successes (the relabelled goal within the goal radius of the row's next position:
             reward with the goal bonus, terminal)
  window     mean last index of the "future" window (the segment's first episode end, else its
             last step) and the fraction of segments with an episode end inside
  goal dist  distance from the row's position to its relabelled goal (median, 90th pct, max): how
             far the goals HER teaches are
  closest    the closest any stored step came to its own episode's goal (m)

    python -m benchmarks.her_minibatch --runs "experiment=goalA_sparse env.physics=rigid"
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import record
from quadnav_jax.agents.her import last_in_episode
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import OBS_GOAL, OBS_POSITION, RunConfig
from quadnav_jax.envs.terminations import CRASH_REASONS, OUT_OF_BOUNDS, SUCCESS, TIME_LIMIT
from quadnav_jax.runtime import configure_xla
from quadnav_jax.training.loop import HER_SEGMENT_LENGTH, make_train_fns, split_seed_key
from quadnav_jax.training.replay import her_minibatch, make_replay_buffer


def minibatch_figures(config: RunConfig, fns, segments, key: jax.Array) -> dict:
    """Relabelling statistics of the learner's minibatch built from sampled `segments` [B, T]."""
    batch = jax.device_get(
        her_minibatch(
            segments,
            key,
            config.her_relabel_prob,
            fns.env.goal_conditioned_reward,
            fns.env.with_goal,
        )
    )
    segments = jax.device_get(segments)
    stored_goal = segments.obs[:, 0, OBS_GOAL]
    relabelled = ~np.all(batch.obs[:, OBS_GOAL] == stored_goal, axis=1)
    goal = batch.obs[relabelled, OBS_GOAL]
    reached = np.linalg.norm(goal - batch.next_obs[relabelled, OBS_POSITION], axis=1)
    distance = np.linalg.norm(goal - batch.obs[relabelled, OBS_POSITION], axis=1)
    success = reached < config.env.goal_radius
    assert np.all(batch.terminal[relabelled][success] == 1.0), "a relabelled success is terminal"
    return dict(
        relabelled=float(relabelled.mean()),
        relabelled_success=float(success.mean()) if success.size else 0.0,
        window_last=float(np.mean(np.asarray(last_in_episode(jnp.asarray(segments.episode_end))))),
        segments_with_end=float(np.mean(segments.episode_end.sum(axis=1) > 0)),
        goal_distance=np.percentile(distance, [50, 90, 100]).tolist() if distance.size else [],
    )


def endings(buffer_state) -> dict:
    """How the stored episodes ended, and the closest any stored step came to its goal."""
    stored = jax.device_get(buffer_state.experience)
    steps = int(buffer_state.current_index) if not bool(buffer_state.is_full) else None
    term = stored.termination[:, :steps]
    goal, position = stored.obs[:, :steps, OBS_GOAL], stored.next_obs[:, :steps, OBS_POSITION]
    return dict(
        ended_success=int(np.sum(term == SUCCESS)),
        ended_crash=int(np.sum(np.isin(term, CRASH_REASONS))),
        ended_out_of_bounds=int(np.sum(term == OUT_OF_BOUNDS)),
        ended_time_limit=int(np.sum(term == TIME_LIMIT)),
        closest_m=float(np.min(np.linalg.norm(goal - position, axis=-1))),
    )


def diagnose(overrides: list[str], block: int, total: int, batches: int) -> list[dict]:
    """One row per block of training: evaluation, endings and minibatch statistics."""
    config = compose_run_config(overrides)
    if config.her_relabel_prob <= 0:
        raise SystemExit("her_minibatch needs her_relabel_prob > 0")
    fns = make_train_fns(config)
    # The learner's own buffer layout: its sample gives the segments sample_batch relabels.
    buffer = make_replay_buffer(
        config.num_envs,
        config.buffer_size,
        config.batch_size,
        HER_SEGMENT_LENGTH,
        max(config.learning_starts, config.batch_size),
    )
    init_key, eval_key = split_seed_key(jax.random.PRNGKey(config.seed))
    carry = jax.jit(fns.init)(init_key)
    run, evaluate = jax.jit(fns.run_iterations), jax.jit(fns.evaluate)
    sample = jax.jit(lambda state, key: buffer.sample(state, key).experience)
    per_block = max(1, block // fns.transitions_per_iteration)
    rows, started, key = [], time.time(), jax.random.PRNGKey(config.seed + 1)
    for _ in range(max(1, total // (per_block * fns.transitions_per_iteration))):
        carry, _ = run(carry, per_block)
        summary = jax.device_get(evaluate(carry.learner.actor_params, eval_key))
        stats = []
        for _ in range(batches):
            key, sample_key, her_key = jax.random.split(key, 3)
            stats.append(minibatch_figures(config, fns, sample(carry.buffer, sample_key), her_key))
        row = dict(
            transitions=int(carry.vector_steps) * config.num_envs,
            eval_success=float(summary["eval_success"]),
            episodes=int(carry.episodes),
            **endings(carry.buffer),
            **{k: float(np.mean([s[k] for s in stats])) for k in stats[0] if k != "goal_distance"},
            goal_distance_m=np.mean([s["goal_distance"] for s in stats], axis=0).round(2).tolist(),
            wall_s=round(time.time() - started, 1),
        )
        print(row, flush=True)
        rows.append(dict(overrides=shlex.join(overrides), **row))
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    """Diagnose each configuration; print and write one row per block."""
    configure_xla()
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--runs", nargs="+", required=True, help="quoted override strings")
    parser.add_argument("--block", type=int, default=25_600, help="transitions per row")
    parser.add_argument("--total", type=int, default=102_400, help="transitions per run")
    parser.add_argument("--batches", type=int, default=4, help="minibatches sampled per row")
    record.add_results_option(parser)
    args = parser.parse_args(argv)
    rows = []
    for spec in args.runs:
        rows += diagnose(shlex.split(spec), args.block, args.total, args.batches)
    record.write_rows("her_minibatch", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
