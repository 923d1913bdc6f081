"""Env fuzz at scale: NaN, +-inf, +-1e9 and random actions into vmapped `AutoResetWrapper(QuadNavEnv)`
envs of both physics backends (1e7 fuzzed env steps by default, for a GPU).

Every other env gets bad actions (a quarter of its action entries replaced); beside it runs a
twin batch of the same envs given the clean actions. Per step, in the compiled program: whether
any float of either batch's state, obs or reward is non-finite, and whether an env that never
got a bad action differs (bitwise) from its twin. A pass is 0 and 0 for every backend.

    python -m benchmarks.env_fuzz                                   # GPU: 2 x 8192 envs x 611 steps
    python -m benchmarks.env_fuzz --num-envs 256 --steps 200        # a quick CPU check
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import record
from benchmarks.benchlib import print_table, system_header
from quadnav_jax.config import EnvConfig
from quadnav_jax.envs import AutoResetWrapper, QuadNavEnv

BAD_VALUES = (np.nan, np.inf, -np.inf, 1e9, -1e9, 1e30, -3.0, 7.5)


def _all_finite(tree) -> jax.Array:
    leaves = [x for x in jax.tree_util.tree_leaves(tree) if jnp.issubdtype(x.dtype, jnp.floating)]
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in leaves]))


def make_chunk(env: AutoResetWrapper, num_envs: int, steps: int):
    """Jitted (fuzzed states, clean states, key) -> (states, states, key, non-finite steps,
    mismatching steps) over `steps` control steps."""
    fuzzed = jnp.arange(num_envs) % 2 == 0
    step = jax.vmap(env.step)

    def one(carry, _):
        dirty, clean, key, nonfinite, mismatch = carry
        key, action_key, where_key, which_key = jax.random.split(key, 4)
        action = jax.random.uniform(action_key, (num_envs, 3), minval=-1.5, maxval=1.5)
        bad = (jax.random.uniform(where_key, action.shape) < 0.25) & fuzzed[:, None]
        values = jnp.asarray(BAD_VALUES, jnp.float32)[
            jax.random.randint(which_key, action.shape, 0, len(BAD_VALUES))
        ]
        dirty, clean = step(dirty, jnp.where(bad, values, action)), step(clean, action)
        finite = _all_finite(dirty) & _all_finite(clean)
        same = jnp.all(jnp.where(fuzzed[:, None], True, dirty.obs == clean.obs)) & jnp.all(
            jnp.where(fuzzed, True, dirty.reward == clean.reward)
        )
        return (dirty, clean, key, nonfinite + ~finite, mismatch + ~same), None

    def chunk(dirty, clean, key):
        zero = jnp.zeros((), jnp.int32)
        return jax.lax.scan(one, (dirty, clean, key, zero, zero), None, length=steps)[0]

    return jax.jit(chunk, donate_argnums=(0, 1))


def fuzz_backend(physics: str, num_envs: int, steps: int, chunk_steps: int, seed: int) -> dict:
    """One backend's row: env steps, seconds, and the two failure counts."""
    env = AutoResetWrapper(QuadNavEnv(EnvConfig(physics=physics, max_episode_steps=60)))
    reset = jax.jit(jax.vmap(env.reset))
    keys = jax.random.split(jax.random.PRNGKey(seed), num_envs)
    dirty, clean = reset(keys), reset(keys)
    key = jax.random.PRNGKey(seed + 1)
    nonfinite = mismatch = 0
    compile_started = time.perf_counter()
    chunk = make_chunk(env, num_envs, chunk_steps)
    compiled = chunk.lower(dirty, clean, key).compile()
    compile_s = time.perf_counter() - compile_started
    started, done = time.perf_counter(), 0
    while done < steps:  # whole chunks: `steps` rounded up to a multiple of chunk_steps
        dirty, clean, key, bad, differ = compiled(dirty, clean, key)
        nonfinite, mismatch = nonfinite + int(bad), mismatch + int(differ)
        done += chunk_steps
    seconds = time.perf_counter() - started
    return dict(
        backend=physics,
        num_envs=num_envs,
        steps=done,
        fuzzed_env_steps=num_envs * done,
        seconds=seconds,
        compile_s=compile_s,
        nonfinite_steps=nonfinite,
        mismatching_steps=mismatch,
        passed=nonfinite == 0 and mismatch == 0,
    )


def main(argv: list[str] | None = None) -> list[dict]:
    """Fuzz every backend; print the table, write the rows."""
    parser = record.benchmark_parser(__doc__, first_line_only=True)
    parser.add_argument("--backends", default="mjx,rigid")
    parser.add_argument("--num-envs", type=int, default=8192)
    parser.add_argument("--steps", type=int, default=611, help="control steps per backend")
    parser.add_argument("--chunk-steps", type=int, default=47, help="steps per compiled call")
    parser.add_argument("--seed", type=int, default=0)
    args, argv = record.parse_benchmark_args(parser, argv)
    print(
        system_header("env_fuzz: NaN/inf/1e9 actions, finiteness and isolation between envs"),
        flush=True,
    )
    chunk_steps = min(args.chunk_steps, args.steps)
    rows = [
        fuzz_backend(name, args.num_envs, args.steps, chunk_steps, args.seed)
        for name in args.backends.split(",")
    ]
    headers = list(rows[0])
    print_table(headers, [[row[h] for h in headers] for row in rows])
    record.write_rows("env_fuzz", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
