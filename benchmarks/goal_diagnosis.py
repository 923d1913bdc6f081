"""Why does a seed fail a goal? Per-goal learning curves of one training run.

Trains one seed of a fixed-goal configuration (a quoted string of `python -m quadnav_jax.train`
overrides) with the iteration function of `train`, and after every block of `--block` transitions
prints one row per goal of the goal set:

  eval       success of the current (not best) actor on `--eval-episodes` episodes of that goal
  explore    of the training episodes of that goal ended in this block: the fractions that
             reached the goal, that failed (crash, instability, empty battery, out of bounds) and
             that left through the arena's walls or ceiling, and the closest any step came (m)
  q0 / ret   the critic's Q(s0, mu(s0)) at the noise-free start of that goal beside the return the
             actor collects there: a critic far above the return is over-estimating, one far below
             never saw the goal's bonus
  td         mean squared TD error of the block's transitions of that goal under the current critic
  flight     the current actor, without noise, from the noise-free start: how its flight ended,
             after how many steps, the closest it came (m) and when, the battery it used, and
             its commands per axis (mean and spread over the flight, as fractions of the limit;
             a spread near 0 is an actor holding one heading, open-loop)

    python -m benchmarks.goal_diagnosis --runs "experiment=multigoal4 env.physics=rigid seed=0"
"""

from __future__ import annotations

import shlex
import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import record
from quadnav_jax.agents import actor_critic
from quadnav_jax.agents.policy import make_policy_controller
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import OBS_GOAL, OBS_POSITION, RunConfig, replace
from quadnav_jax.envs.terminations import OUT_OF_BOUNDS, TERMINATION_NAMES, is_failure
from quadnav_jax.evaluation.rollout import rollout
from quadnav_jax.training.loop import make_train_fns, split_seed_key


def _block_slice(tree, start: int, stop: int, length: int):
    """The time-axis entries [start, stop) of a flashbax buffer of `length` steps (wrapping)."""
    index = np.arange(start, stop) % length
    return jax.tree_util.tree_map(lambda x: np.asarray(x)[:, index], tree)


FLIGHT_RECORD = ("distance", "commanded_velocity")


def make_nominal_flight(env, agent_config, steps: int):
    """A jitted `fly(actor_params)`: one episode of `env` (build it noise-free) from the reset of
    `key(0)` under the deterministic actor trained on `agent_config`, at most `steps` control
    steps: the evaluation's own rollout, recording the distance to the goal and the command."""
    controller = make_policy_controller(None, agent_config, env)
    keys = jax.random.split(jax.random.key(0), 1)

    def fly(actor_params):
        states = jax.vmap(env.reset)(keys)
        return rollout(env, controller, actor_params, states, keys, steps, record=FLIGHT_RECORD)

    return jax.jit(fly)


def flight_summary(flight, velocity_limit) -> dict:
    """The one episode of `make_nominal_flight`'s rollout, up to its end (all of it if none):
    commands as fractions of `velocity_limit`."""
    flown = int(flight.length[0])
    distance = np.asarray(flight.records["distance"][0, 1 : flown + 1])  # row 0: the start
    command = np.asarray(flight.records["commanded_velocity"][0, :flown])
    command = command / np.asarray(velocity_limit)
    closest = int(np.argmin(distance))
    return dict(
        flight_end=TERMINATION_NAMES[int(flight.termination[0])],
        flight_steps=flown,
        flight_min_distance=float(distance[closest]),
        flight_closest_step=closest + 1,
        flight_battery_used=float(flight.battery_used[0]),
        flight_action_mean=[round(float(v), 3) for v in command.mean(axis=0)],
        flight_action_std=[round(float(v), 3) for v in command.std(axis=0)],
    )


def goal_rows(config: RunConfig, carry, new, evaluators, start_obs, flights=()) -> list[dict]:
    """One row per goal: evaluation, exploration, critic at the start, TD error of the block."""
    learner = carry.learner
    scale = np.asarray(config.env.observation_scale())
    rows = []
    for index, goal in enumerate(config.env.goals):
        goal_arr = np.asarray(goal, np.float32)
        mine = np.all(np.isclose(new.obs[..., OBS_GOAL], goal_arr), axis=-1)
        ended = mine & (new.episode_end > 0)
        distance = np.linalg.norm(new.next_obs[..., OBS_POSITION] - goal_arr, axis=-1)
        reached = ended & (new.terminal > 0) & (distance < config.env.goal_radius)
        summary = jax.device_get(evaluators[index](learner.actor_params, jax.random.key(7)))
        obs0 = jnp.asarray(start_obs[index] / scale)[None]
        q0 = actor_critic.critic_values(
            learner.structure,
            learner.critic_params,
            obs0,
            actor_critic.policy_apply(learner.actor_params, obs0),
        )
        row = dict(
            goal=list(goal),
            eval_success=float(summary["eval_success"]),
            eval_return=float(summary["eval_return"]),
            episodes=int(ended.sum()),
            explore_success=float(reached.sum() / max(ended.sum(), 1)),
            explore_failed=float((ended & new.failed).sum() / max(ended.sum(), 1)),
            explore_left_arena=float((ended & new.left_arena).sum() / max(ended.sum(), 1)),
            explore_min_distance=float(distance[mine].min()) if mine.any() else None,
            q0=float(jnp.min(q0)),
        )
        if mine.any():
            obs = jnp.asarray(new.obs[mine] / scale)
            next_obs = jnp.asarray(new.next_obs[mine] / scale)
            q = actor_critic.critic_values(
                learner.structure, learner.critic_params, obs, jnp.asarray(new.action[mine])
            )[0]
            next_q = jnp.min(
                actor_critic.critic_values(
                    learner.structure,
                    learner.critic_target_params,
                    next_obs,
                    actor_critic.policy_apply(learner.actor_target_params, next_obs),
                ),
                axis=0,
            )
            target = actor_critic.td_target(
                jnp.asarray(new.reward[mine]),
                jnp.asarray(new.terminal[mine]),
                next_q,
                learner.hparams.gamma,
            )
            row["td_mse"] = float(jnp.mean(jnp.square(q - target)))
        if flights:
            flight = jax.device_get(flights[index](learner.actor_params))
            row.update(flight_summary(flight, config.env.velocity_limit))
        rows.append(row)
    return rows


class _Block:
    """Numpy views of one block's stored transitions, with failure and out-of-bounds flags."""

    def __init__(self, stored):
        for name in ("obs", "action", "reward", "next_obs", "terminal", "episode_end"):
            setattr(self, name, np.asarray(getattr(stored, name)))
        # A failure end (crash, instability, empty battery, leaving the arena) by the stored
        # termination reason, and of those the ones that left the arena.
        termination = np.asarray(stored.termination)
        self.failed = np.asarray(is_failure(termination)) & (self.episode_end > 0)
        self.left_arena = self.failed & (termination == OUT_OF_BOUNDS)


def diagnose(
    overrides: list[str], block: int, eval_episodes: int, flight: bool = True
) -> list[dict]:
    """Train one run of `overrides`, returning the per-goal rows of every block (with the
    noise-free flight of the current actor unless `flight` is False)."""
    config = compose_run_config(overrides)
    if config.env.goal_sampling != "fixed":
        raise SystemExit("goal_diagnosis needs a fixed goal set (env.goal_sampling=fixed)")
    fns = make_train_fns(config)
    evaluators = [
        jax.jit(
            make_train_fns(
                replace(config, env=replace(config.env, goals=(goal,)), eval_episodes=eval_episodes)
            ).evaluate
        )
        for goal in config.env.goals
    ]
    nominal = config.env.without_noise()
    start_obs, flights = [], []
    for goal in config.env.goals:
        env = make_train_fns(replace(config, env=replace(nominal, goals=(goal,)))).env
        start_obs.append(np.asarray(env.reset(jax.random.key(0)).obs))
        if flight:
            flights.append(make_nominal_flight(env, config.env, config.env.max_episode_steps))
    init_key, _ = split_seed_key(jax.random.PRNGKey(config.seed))
    carry = jax.jit(fns.init)(init_key)
    run = jax.jit(fns.run_iterations, donate_argnums=0)
    iterations = max(1, block // fns.transitions_per_iteration)
    total = config.total_env_steps // fns.transitions_per_iteration
    length = carry.buffer.experience.reward.shape[1]
    done, rows, started = 0, [], time.time()
    while done < total:
        n = min(iterations, total - done)
        before = int(carry.buffer.current_index)
        carry, metrics = run(carry, n)
        done += n
        steps = n * config.env_steps_per_iteration
        new = _Block(_block_slice(carry.buffer.experience, before, before + steps, length))
        updating = max(float(metrics["updating"]), 1.0)
        for row in goal_rows(config, carry, new, evaluators, start_obs, flights):
            row.update(
                overrides=" ".join(overrides),
                transitions=done * fns.transitions_per_iteration,
                wall_s=round(time.time() - started, 1),
                critic_loss=float(metrics.get("critic_loss", 0.0)) / updating,
                q_mean=float(metrics.get("q_mean", 0.0)) / updating,
            )
            rows.append(row)
            print(
                f"{row['transitions']:>7} goal {row['goal']} eval {row['eval_success']:.2f} "
                f"ret {row['eval_return']:7.1f} q0 {row['q0']:7.1f} | explore ep "
                f"{row['episodes']:4d} succ {row['explore_success']:.2f} fail "
                f"{row['explore_failed']:.2f} out {row['explore_left_arena']:.2f} min_d {row['explore_min_distance'] or -1:5.2f}"
                f" td {row.get('td_mse', float('nan')):8.2f} | critic_loss "
                f"{row['critic_loss']:7.2f}",
                flush=True,
            )
            if flight:
                print(
                    f"{'':>7} flight: {row['flight_end']} after {row['flight_steps']} steps, "
                    f"closest {row['flight_min_distance']:.2f} m at step "
                    f"{row['flight_closest_step']}, battery {row['flight_battery_used']:.1f}, "
                    f"command mean {row['flight_action_mean']} spread {row['flight_action_std']}",
                    flush=True,
                )
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    """Diagnose every configuration; print per-goal rows per block, write them."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument("--runs", nargs="+", default=["experiment=multigoal4 env.physics=rigid"])
    parser.add_argument("--block", type=int, default=25_000, help="transitions per report")
    parser.add_argument("--eval-episodes", type=int, default=20, help="per goal, per report")
    parser.add_argument(
        "--no-flight", action="store_true", help="leave out the noise-free flight of each report"
    )
    args, argv = record.parse_benchmark_args(parser, argv)
    rows = []
    for spec in args.runs:
        rows += diagnose(shlex.split(spec), args.block, args.eval_episodes, not args.no_flight)
    record.write_rows("goal_diagnosis", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
