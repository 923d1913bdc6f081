"""Twin critics as two Dense stacks (the layout the learner had before its vmapped ensemble) against one stack of both critics'
parameters applied with `jax.vmap` (batched matmuls, half the ops). Times the gradient of a
critic regression loss at the `fast` preset's batch and widths, 64 gradient steps per call.

    python -m benchmarks.twin_critic_matmul [--batch-sizes 256,4096]

The question it answers (BENCHMARKS.md, "Findings"): would batching the two critics speed up
the learner update?
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp

from benchmarks import record
from benchmarks.benchlib import parse_ints, print_table, system_header, time_loop
from quadnav_jax.agents.networks import Critic
from quadnav_jax.config import AgentConfig, EnvConfig, RunConfig
from quadnav_jax.envs import QuadNavEnv

LEARNING_RATE = 1e-6  # plain SGD: the values only need to change from step to step


class TwinCritic(nn.Module):
    """Two critics as separate submodules critic_0 / critic_1 (no shared stacked parameters)."""

    hidden_sizes: tuple[int, ...]

    @nn.compact
    def __call__(self, obs, action):
        return (
            Critic(self.hidden_sizes, name="critic_0")(obs, action),
            Critic(self.hidden_sizes, name="critic_1")(obs, action),
        )


def gradient_loops(batch: int, hidden: tuple[int, ...], obs_dim: int, action_dim: int):
    """(two-stack loop, stacked-params loop, their states): each runs n plain SGD steps."""
    keys = jax.random.split(jax.random.PRNGKey(0), 3)
    obs = jax.random.normal(keys[0], (batch, obs_dim))
    action = jax.random.uniform(keys[1], (batch, action_dim), minval=-1.0, maxval=1.0)
    target = jax.random.normal(keys[2], (batch,))
    twin = TwinCritic(hidden)
    params = twin.init(keys[0], obs, action)
    single = Critic(hidden)
    stacked = jax.tree.map(
        lambda a, b: jnp.stack([a, b]),
        {"params": params["params"]["critic_0"]},
        {"params": params["params"]["critic_1"]},
    )

    def loss_two(p):
        q1, q2 = twin.apply(p, obs, action)
        return jnp.mean((q1 - target) ** 2) + jnp.mean((q2 - target) ** 2)

    def loss_stacked(p):
        q = jax.vmap(lambda one: single.apply(one, obs, action))(p)
        return jnp.sum(jnp.mean((q - target) ** 2, axis=-1))

    # Same function, two layouts: checked before anything is timed.
    assert abs(float(loss_two(params)) - float(loss_stacked(stacked))) < 1e-5 * (
        1 + float(loss_two(params))
    )

    def sgd_loop(loss):
        def loop(p, n):
            def step(_, p):
                return jax.tree.map(lambda x, g: x - LEARNING_RATE * g, p, jax.grad(loss)(p))

            return jax.lax.fori_loop(0, n, step, p)

        return loop

    return (sgd_loop(loss_two), params), (sgd_loop(loss_stacked), stacked)


def main(argv: list[str] | None = None) -> list[dict]:
    """Time both layouts at every batch size; print the table, write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument("--batch-sizes", default=str(RunConfig().batch_size))
    parser.add_argument("--target-seconds", type=float, default=0.3)
    parser.add_argument("--repeats", type=int, default=5)
    args, argv = record.parse_benchmark_args(parser, argv)
    hidden = tuple(AgentConfig().critic_hidden_sizes)
    env = QuadNavEnv(EnvConfig())  # the default task's observation (eq. 1) and action sizes
    print(system_header(f"twin critic: two stacks vs vmapped stacked params, hidden {hidden}"))
    rows, table = [], []
    for batch in parse_ints(args.batch_sizes):
        (two, p_two), (stacked, p_stacked) = gradient_loops(
            batch, hidden, env.observation_size, env.action_size
        )
        t_two = time_loop(two, p_two, target_seconds=args.target_seconds, repeats=args.repeats)
        t_stacked = time_loop(
            stacked, p_stacked, target_seconds=args.target_seconds, repeats=args.repeats
        )
        per_two, per_stacked = t_two.median / t_two.steps, t_stacked.median / t_stacked.steps
        rows.append(
            dict(
                batch=batch,
                hidden=list(hidden),
                two_stacks_s_per_grad=per_two,
                stacked_s_per_grad=per_stacked,
                speed_up=per_two / per_stacked,
            )
        )
        table.append(
            [
                batch,
                f"{per_two * 1e3:.3f}",
                f"{per_stacked * 1e3:.3f}",
                f"{per_two / per_stacked:.2f}",
            ]
        )
    print_table(["batch", "two stacks ms/grad", "stacked (vmap) ms/grad", "speed-up"], table)
    record.write_rows("twin_critic_matmul", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
