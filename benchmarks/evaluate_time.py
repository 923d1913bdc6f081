"""`python -m benchmarks.evaluate_time`: the evaluate CLI's rollout, fixed-length vs until-done.

Times `evaluation.evaluate_controllers` (the call `python -m quadnav_jax.evaluate` makes: the
default controllers pid1, pid2, straight_line on `final_eval_episodes` identical goal-A episodes)
two ways, on each physics backend, in one run, so before and after print side by side:

  * `fixed_length`: the rollout as it was before the early stop: every episode vmapped over a
    `lax.scan` of the whole time limit (150 control steps), finished episodes frozen but stepped.
  * `until_done`: today's `evaluation.rollout.rollout`, a `lax.while_loop` that stops once the
    batch's last episode has ended.

Compile time is excluded (one warm-up call first); the figure is the median wall time of
`--repeats` calls, with `jax.block_until_ready`. `steps_run` is the control steps the loop ran;
`steps_alive` the control steps that belonged to an episode, summed over episodes and controllers.
"""

from __future__ import annotations

import datetime
import functools
import statistics
import time
from collections.abc import Sequence

import jax
import jax.numpy as jnp

from benchmarks import record
from quadnav_jax.cli import compose_run_config
from quadnav_jax.controller_registry import build_controllers
from quadnav_jax.envs.quadnav_env import QuadNavEnv
from quadnav_jax.evaluation.rollout import episode_keys, evaluate_controllers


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


def _median_call_time(call, repeats: int) -> tuple[float, list[float]]:
    jax.block_until_ready(call())  # compile and warm up: not counted
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(call())
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def time_backend(physics: str, num_episodes: int, repeats: int, seed: int) -> list[dict]:
    """Rows for one physics backend: the two rollouts, same controllers, same episodes."""
    config = compose_run_config(["experiment=goalA", f"env.physics={physics}"])
    env = QuadNavEnv(config.env)
    controllers = build_controllers(config.controllers, config, env)
    key = jax.random.PRNGKey(seed)
    num_steps = config.env.max_episode_steps
    static = tuple((name, c._replace(params=None)) for name, c in controllers.items())
    params = tuple(c.params for c in controllers.values())
    fixed = jax.jit(_fixed_length_evaluate, static_argnums=(0, 1, 4, 5))
    paths = {
        "fixed_length": lambda: fixed(env, static, params, key, num_episodes, num_steps),
        "until_done": lambda: evaluate_controllers(
            env, controllers, key, num_episodes=num_episodes
        ),
    }
    new = jax.device_get(paths["until_done"]())
    old = jax.device_get(paths["fixed_length"]())
    steps_alive = int(sum(int(batch.length.sum()) for batch in new.values()))
    # Same episodes, same outcomes: the early stop only skips steps of ended episodes.
    agree = all(
        abs(float(old[n][0].sum()) - float(new[n].battery_used.sum())) < 1e-2 * num_episodes
        for n in controllers
    )
    longest = max(int(batch.length.max()) for batch in new.values())
    rows = []
    for path, call in paths.items():
        median, times = _median_call_time(call, repeats)
        steps_run = num_steps if path == "fixed_length" else longest
        rows.append(
            {
                "physics": physics,
                "path": path,
                "episodes": num_episodes,
                "controllers": list(controllers),
                "median_s": median,
                "times_s": times,
                "steps_run": steps_run,
                "steps_stepped": steps_run * num_episodes * len(controllers),
                "steps_alive": steps_alive,
                "outcomes_agree": agree,
            }
        )
    return rows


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
    args, argv = record.parse_benchmark_args(parser, argv)
    device = jax.devices()[0]
    print(
        f"# evaluate_time: {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC, "
        f"{device.platform}: {device.device_kind}, jax {jax.__version__}"
    )
    rows = []
    for physics in args.physics.split(","):
        rows += time_backend(physics.strip(), args.episodes, args.repeats, args.seed)
    header = f"{'physics':8} {'path':13} {'median s':>9} {'steps run':>9} {'stepped':>8} {'alive':>7}  agree"
    print(header)
    for row in rows:
        print(
            f"{row['physics']:8} {row['path']:13} {row['median_s']:9.3f} {row['steps_run']:9d} "
            f"{row['steps_stepped']:8d} {row['steps_alive']:7d}  {row['outcomes_agree']}"
        )
    record.write_rows("evaluate_time", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
