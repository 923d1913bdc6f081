"""Where an env step's time goes, layer by layer: why the full env runs below its bare physics.

For one backend and each batch size, times one control step (`env.substeps` physics substeps) of
all envs built up in layers (method: benchmarks/benchlib.py), each layer its own compiled loop:
  1. bare physics: `env.substeps` physics steps at hover thrust (env_throughput's "bare");
  2. + controller: the cascaded velocity controller before every substep, zero velocity command
     (physics_throughput's "rigid+ctrl" for the rigid backend; XLA folds the constant command);
  3. the env's substep loop (`QuadNavEnv._fly`: 2 with the env loops' command, which changes
     every control step as a policy's does, plus the per-substep bookkeeping of speed, height
     and tilt, in one `lax.scan`);
  4. the env step: `QuadNavEnv.step` (3, then once per control step battery eq. 3, reward eq. 4,
     terminations, observation and metrics), no reset;
  5. reset alone: `QuadNavEnv.reset` of every env (the fresh episode auto-reset draws each step);
  6. the training env: `AutoResetWrapper(QuadNavEnv).step` (4 + 5 + selecting where done).
Each row's increment over the one before is what that layer costs.

    python -m benchmarks.env_step_breakdown --backend rigid --batch-sizes 1000,10000
"""

from __future__ import annotations

import functools

import jax

from benchmarks import record
from benchmarks.benchlib import parse_ints, print_table, system_header, time_loop
from benchmarks.env_throughput import (
    bare_physics_loop,
    command_phases,
    command_wave,
    controller_physics_loop,
    full_env_loop,
)
from quadnav_jax.config import EnvConfig
from quadnav_jax.envs import QuadNavEnv


def first_states(env: QuadNavEnv, batch: int):
    """The `QuadState` of `batch` freshly reset episodes (seed 0)."""
    return jax.jit(jax.vmap(env.reset))(
        jax.random.split(jax.random.PRNGKey(0), batch)
    ).pipeline_state


def substep_loop(env: QuadNavEnv, batch: int):
    """(loop, state): n vmapped `_fly` calls (one control step of substeps each), the env loops'
    varying command."""
    quad = first_states(env, batch)
    phases = command_phases(jax.random.PRNGKey(1), batch)
    fly = jax.vmap(env._fly)  # noqa: SLF001 - the env's own substep loop, timed on its own

    def loop(quad, n):
        def body(i, quad):
            physics, integral, *_ = fly(quad, command_wave(i, phases) * env.velocity_limit)
            return quad.replace(physics=physics, controller_integral=integral)

        return jax.lax.fori_loop(0, n, body, quad)

    return loop, quad


def reset_loop(env: QuadNavEnv, batch: int):
    """(loop, quad): n vmapped resets, each from the key the previous one left (as auto-reset).

    The loop carries the whole reset state, not just its key: a loop of keys alone lets XLA drop
    every draw but the key split (it measured the split, a fifth of the reset, before 2026-12-15).
    """
    reset = jax.vmap(env.reset)
    return (
        lambda quad, n: jax.lax.fori_loop(0, n, lambda i, q: reset(q.rng).pipeline_state, quad),
        first_states(env, batch),
    )


def main(argv: list[str] | None = None) -> list[dict]:
    """Time the layers at every batch size; print the table, write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument("--backend", default="rigid", choices=("rigid", "mjx"))
    parser.add_argument("--batch-sizes", default="1000,10000")
    parser.add_argument("--target-seconds", type=float, default=0.5)
    parser.add_argument("--repeats", type=int, default=5)
    args, argv = record.parse_benchmark_args(parser, argv)
    env = QuadNavEnv(EnvConfig(physics=args.backend))
    substeps = env.substeps
    print(
        system_header(f"env_step_breakdown: one control step ({substeps} substeps), {args.backend}")
    )
    # name, builder, loop iterations per control step, whether it adds to the last stacked layer
    # (the reset alone is timed beside the stack: 6's increment is over 4).
    layers = (
        ("1. bare physics", bare_physics_loop, substeps, True),
        ("2. + controller", controller_physics_loop, substeps, True),
        ("3. env substep loop", substep_loop, 1, True),
        ("4. env step (no reset)", functools.partial(full_env_loop, auto_reset=False), 1, True),
        ("5. reset alone", reset_loop, 1, False),
        ("6. auto-reset env step", full_env_loop, 1, True),
    )
    rows, table = [], []
    for batch in parse_ints(args.batch_sizes):
        previous = None
        for name, build, per_control_step, stacked in layers:
            loop, state = build(env, batch)
            timing = time_loop(
                loop,
                state,
                target_seconds=args.target_seconds,
                repeats=args.repeats,
                first_steps=per_control_step,
            )
            ms = timing.median / timing.steps * per_control_step * 1e3
            increment = f"{ms - previous:+.2f}" if stacked and previous is not None else ""
            rows.append(
                dict(
                    batch=batch,
                    layer=name,
                    ms_per_control_step=ms,
                    stacked=stacked,
                    cpu_over_wall=timing.cpu_median / timing.median,
                )
            )
            table.append(
                [batch, name, f"{ms:.3f}", increment, f"{timing.cpu_median / timing.median:.2f}"]
            )
            if stacked:
                previous = ms
        bare, full = rows[-len(layers)]["ms_per_control_step"], rows[-1]["ms_per_control_step"]
        table.append([batch, "env / bare (rate)", f"{bare / full:.2f}", "", ""])
    print_table(
        ["batch", "layer", "ms per control step", "over the layer above", "cpu/wall"], table
    )
    print("(the increment of 6 is over 4: the reset and the select where done)")
    record.write_rows("env_step_breakdown", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
