"""`python -m benchmarks.evaluate_time`: the evaluate CLI's rollout, three ways, compile and run.

Times `evaluation.evaluate_controllers` (the call `python -m quadnav_jax.evaluate` makes, and the
final comparison of `python -m quadnav_jax.train`: the default controllers pid1, pid2,
straight_line on `final_eval_episodes` identical goal-A episodes) three ways, on each physics
backend, in one run, so before and after print side by side:

  * `fixed_length`: the rollout as it was before the early stop: every episode vmapped over a
    `lax.scan` of the whole time limit (150 control steps), finished episodes frozen but stepped.
  * `per_controller`: one `evaluation.rollout.rollout` per controller in one jitted call, as it
    was before the controllers shared a rollout: the env step is compiled once per controller.
  * `until_done`: today's `evaluate_controllers`, one `rollout` (a `lax.while_loop` that stops
    once the batch's last episode has ended) of every controller's episodes at once.

`compile_s` is `lower().compile()` of the jitted call (what a cold process pays once);
`median_s` the median wall time of `--repeats` calls after a warm-up, with
`jax.block_until_ready`. `agree`: fixed_length and until_done against each other (battery used
within 0.01 per episode); per_controller against until_done bit for bit, and where not, the
largest difference of an episode's battery used and whether every success is the same.
`steps_run` is the control steps the loops ran; `steps_alive` the
control steps that belonged to an episode, summed over episodes and controllers. `--agents N`
adds N randomly initialised actors of goal A's networks, as the final comparison adds the best
and the final actor.
"""

from __future__ import annotations

import datetime
import functools
import statistics
import time
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import record
from quadnav_jax.agents import Actor
from quadnav_jax.agents.policy import make_policy_controller
from quadnav_jax.cli import compose_run_config
from quadnav_jax.controller_registry import build_controllers
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.evaluation.evaluator import (
    EVALUATION_RECORD,
    episode_batch,
    evaluation_program,
    program_arguments,
)
from quadnav_jax.evaluation.rollout import episode_keys, rollout


def _fixed_length_evaluate(env, controllers, params, key, num_episodes: int, num_steps: int):
    """The pre-early-stop evaluator: vmap over episodes of a full-length scan (for comparison)."""
    keys = episode_keys(key, num_episodes)
    states = jax.vmap(env.reset)(keys.reset)

    def episode(controller, controller_params, state, act_key):
        def body(carry, step_key):
            env_state, controller_state, done = carry
            action, next_state = controller.act(
                controller_params, env_state.obs, controller_state, step_key
            )
            stepped = env.step(env_state, action)
            keep = lambda new, old: jnp.where(done, old, new)  # noqa: E731 - freeze finished episodes
            env_state = jax.tree_util.tree_map(keep, stepped, env_state)
            controller_state = jax.tree_util.tree_map(keep, next_state, controller_state)
            record = (1.0 - done, jnp.where(done, 0.0, stepped.reward), env_state.info["position"])
            return (env_state, controller_state, done | (stepped.done > 0)), record

        init = (state, controller.init_state(state.obs), jnp.zeros((), bool))
        (final, _, _), (alive, reward, position) = jax.lax.scan(
            body, init, jax.random.split(act_key, num_steps)
        )
        return final.info["battery_used"], jnp.sum(alive), jnp.sum(reward), position

    results = {}
    for (name, controller), controller_params in zip(controllers, params):
        results[name] = jax.vmap(functools.partial(episode, controller, controller_params))(
            states, keys.act
        )
    return results


def _per_controller_evaluate(env, controllers, params, key, num_episodes: int, num_steps: int):
    """The evaluator before the controllers shared a rollout: one rollout per controller."""
    keys = episode_keys(key, num_episodes)
    states = jax.vmap(env.reset)(keys.reset)
    return {
        name: episode_batch(
            rollout(env, controller, p, states, keys.act, num_steps, EVALUATION_RECORD)
        )
        for (name, controller), p in zip(controllers, params)
    }


def _compile_and_time(jitted, args, repeats: int) -> tuple[float, float, list[float], object]:
    """(compile s, median run s, run times, the first call's output) of `jitted(*args)`, whose
    arguments 0, 1, 4 and 5 are static (the compiled program takes the other two)."""
    start = time.perf_counter()
    compiled = jitted.lower(*args).compile()
    compile_s = time.perf_counter() - start
    traced = (args[2], args[3])  # the controllers' params and the key
    out = jax.device_get(jax.block_until_ready(compiled(*traced)))  # warm-up: not counted
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(compiled(*traced))
        times.append(time.perf_counter() - start)
    return compile_s, statistics.median(times), times, out


def _controllers(config, env, agents: int) -> dict:
    controllers = build_controllers(config.controllers, config, env)
    for seed in range(agents):
        actor = Actor(hidden_sizes=config.agent.actor_hidden_sizes, action_dim=3)
        params = actor.init(jax.random.PRNGKey(seed), jnp.zeros(env.observation_size))
        controllers[f"agent{seed}"] = make_policy_controller(params, config.env, env)
    return controllers


def time_backend(
    physics: str, num_episodes: int, repeats: int, seed: int, agents: int = 0
) -> list[dict]:
    """Rows for one physics backend: the three rollouts, same controllers, same episodes."""
    config = compose_run_config(["experiment=goalA", f"env.physics={physics}"])
    env = QuadNavEnv(config.env)
    controllers = _controllers(config, env, agents)
    key = jax.random.PRNGKey(seed)
    num_steps = config.env.max_episode_steps
    static, params = program_arguments(controllers)
    args = (env, static, params, key, num_episodes, num_steps)
    jitted = {
        "fixed_length": jax.jit(_fixed_length_evaluate, static_argnums=(0, 1, 4, 5)),
        "per_controller": jax.jit(_per_controller_evaluate, static_argnums=(0, 1, 4, 5)),
        "until_done": evaluation_program,  # what evaluate_controllers calls
    }
    timed = {path: _compile_and_time(f, args, repeats) for path, f in jitted.items()}
    new, per_controller = timed["until_done"][3], timed["per_controller"][3]
    fixed = timed["fixed_length"][3]
    steps_alive = int(sum(int(batch.length.sum()) for batch in new.values()))
    longest = {n: int(batch.length.max()) for n, batch in new.items()}
    # Same episodes, same outcomes: the early stop only skips steps of ended episodes.
    early_stop_agrees = all(
        abs(float(fixed[n][0].sum()) - float(new[n].battery_used.sum())) < 1e-2 * num_episodes
        for n in controllers
    )
    agree = {"fixed_length": early_stop_agrees, "until_done": early_stop_agrees}
    # One rollout for all or one each: the same episodes. With rigid physics the same bits (NaN
    # where eq. 3 has no power); MJX's kernels may round differently at another batch size.
    agree["per_controller"] = all(
        np.array_equal(getattr(per_controller[n], f), getattr(new[n], f), equal_nan=True)
        for n in controllers
        for f in new[n].__dataclass_fields__
    )
    battery_difference = max(
        float(np.max(np.abs(per_controller[n].battery_used - new[n].battery_used)))
        for n in controllers
    )
    same_successes = all(
        np.array_equal(per_controller[n].success, new[n].success) for n in controllers
    )
    steps_run = {
        "fixed_length": num_steps * len(controllers),
        "per_controller": sum(longest.values()),
        "until_done": max(longest.values()) * len(controllers),
    }
    return [
        {
            "physics": physics,
            "path": path,
            "episodes": num_episodes,
            "controllers": list(controllers),
            "compile_s": compile_s,
            "median_s": median,
            "times_s": times,
            "steps_run": steps_run[path] // len(controllers),
            "steps_stepped": steps_run[path] * num_episodes,
            "steps_alive": steps_alive,
            "outcomes_agree": agree[path],
            # Against the one-rollout path (per_controller only): the largest difference of an
            # episode's battery used, and whether every episode's success is the same.
            **(
                {"battery_max_difference": battery_difference, "same_successes": same_successes}
                if path == "per_controller"
                else {}
            ),
        }
        for path, (compile_s, median, times, _) in timed.items()
    ]


def _difference(row: dict) -> str:
    """How far the per_controller row's episodes are from until_done's, where not bit for bit."""
    if "same_successes" not in row:
        return ""
    if row["outcomes_agree"]:
        return " (bit for bit)"
    return (
        f" (battery used within {row['battery_max_difference']:.1e} per episode, "
        f"same successes: {row['same_successes']})"
    )


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Time both rollouts on each backend; print a table and return its rows."""
    parser = record.benchmark_parser(
        __doc__, first_line_only=True, prog="python -m benchmarks.evaluate_time"
    )
    parser.add_argument(
        "--physics", default="rigid,mjx", help="comma-separated backends (default rigid,mjx)"
    )
    parser.add_argument(
        "--episodes", type=int, default=100, help="episodes per controller (the CLI's default)"
    )
    parser.add_argument(
        "--repeats", type=int, default=3, help="timed calls per figure, after a warm-up"
    )
    parser.add_argument(
        "--seed", type=int, default=12345, help="evaluation key (the CLI's eval_seed)"
    )
    parser.add_argument(
        "--agents", type=int, default=0, help="random actors added to the controllers (default 0)"
    )
    args, argv = record.parse_benchmark_args(parser, argv)
    device = jax.devices()[0]
    print(
        f"# evaluate_time: {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC, "
        f"{device.platform}: {device.device_kind}, jax {jax.__version__}"
    )
    rows = []
    for physics in args.physics.split(","):
        rows += time_backend(physics.strip(), args.episodes, args.repeats, args.seed, args.agents)
    print(f"controllers: {', '.join(rows[0]['controllers'])}")
    print(
        f"{'physics':8} {'path':14} {'compile s':>9} {'median s':>9} {'steps run':>9} "
        f"{'stepped':>8} {'alive':>7}  agree"
    )
    for row in rows:
        print(
            f"{row['physics']:8} {row['path']:14} {row['compile_s']:9.2f} {row['median_s']:9.3f} "
            f"{row['steps_run']:9d} {row['steps_stepped']:8d} {row['steps_alive']:7d}  "
            f"{row['outcomes_agree']}{_difference(row)}"
        )
    record.write_rows("evaluate_time", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
