"""Env throughput: bare physics step vs the full QuadNavEnv step, for the MJX and rigid backends.

For each batch size and backend, two figures from one run (method: benchmarks/benchlib.py):
  (a) bare physics: a vmapped physics step (`mjx.step` of the MJCF, or `RigidPhysics.step`) with
      hover thrust, from level flight at 1 m, `n` steps in a jitted `lax.fori_loop`;
  (b) the full env: `AutoResetWrapper(QuadNavEnv)` step, vmapped: controller + physics for each of
      `env.substeps` substeps, battery (eq. 3), reward (eq. 4), terminations and auto-reset, with
      time-varying velocity commands so that episodes end and reset as in training.
The env is counted in physics substeps/s = env steps/s * env.substeps, so that the ratio
full-env / bare says what fraction of the raw physics rate survives the env around it.

    python -m benchmarks.env_throughput                                  # CPU: 64,256,1024
    python -m benchmarks.env_throughput --batch-sizes 4096,65536,1M      # GPU
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from mujoco import mjx

from benchmarks import benchlib, record
from benchmarks.benchlib import (
    Budget,
    parse_ints,
    print_table,
    short_error,
    system_header,
    time_loop,
)
from benchmarks.formatting import format_rate
from quadnav_jax.config import EnvConfig
from quadnav_jax.envs import AutoResetWrapper, QuadNavEnv
from quadnav_jax.physics.base import VehicleParams

HOVER_HEIGHT = 1.0  # m: bare physics starts in level flight, the state of most of an episode


def _batched(tree, batch: int):
    """`batch` materialised copies of every leaf (a real [batch, ...] buffer, not a broadcast)."""
    return jax.jit(
        lambda t: jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (batch,) + jnp.shape(x)), t)
    )(tree)


def bare_physics_loop(env: QuadNavEnv, batch: int):
    """(loop, state): n vmapped bare physics steps at hover thrust."""
    physics, spec = env.physics, env.spec
    hover = jnp.full(4, spec.hover_thrust_per_rotor, jnp.float32)
    single = physics.init_state(
        jnp.array([0.0, 0.0, HOVER_HEIGHT]), jnp.array([1.0, 0.0, 0.0, 0.0]), jnp.zeros(3)
    )
    if env.backend == "mjx":
        model = physics.mjx_model
        state = _batched(single.replace(ctrl=hover.astype(single.ctrl.dtype)), batch)
        step = jax.vmap(lambda d: mjx.step(model, d))  # literally mjx.step of the MJCF
    else:
        nominal = VehicleParams.nominal()
        state = _batched(single, batch)
        step = jax.vmap(lambda s: physics.step(s, hover, nominal))

    def loop(state, n):
        return jax.lax.fori_loop(0, n, lambda i, s: step(s), state)

    return loop, state


def command_wave(control_step, phases):
    """The commands of the env loops: in [-1, 1] per axis and env, changing every control step
    (climbs, turns, crashes, auto-resets)."""
    return jnp.sin(0.3 * control_step + phases)


def command_phases(key: jax.Array, batch: int):
    """Per-env phases of `command_wave`."""
    return jax.random.uniform(key, (batch, 3), maxval=2 * jnp.pi)


def controller_physics_loop(env: QuadNavEnv, batch: int):
    """(loop, state): n vmapped substeps of the env's velocity controller + physics step, hover
    command (zero velocity, a constant XLA folds into the controller), from bare_physics_loop's
    state."""
    physics, controller = env.physics, env.controller
    state = bare_physics_loop(env, batch)[1]
    nominal = VehicleParams.nominal()
    command = jnp.zeros(3)

    def substep(physics_state, integral):
        thrusts, integral = controller(physics.kinematics(physics_state), command, integral)
        return physics.step(physics_state, thrusts, nominal), integral

    step = jax.vmap(substep)

    def loop(carry, n):
        return jax.lax.fori_loop(0, n, lambda i, c: step(*c), carry)

    return loop, (state, jnp.zeros((batch, 3)))


def full_env_loop(env: QuadNavEnv, batch: int, seed: int = 0, auto_reset: bool = True):
    """(loop, state): n vmapped AutoResetWrapper(QuadNavEnv) steps with varying commands
    (`auto_reset=False`: the bare QuadNavEnv step, episodes never restart)."""
    wrapped = AutoResetWrapper(env) if auto_reset else env
    key_reset, key_phase = jax.random.split(jax.random.PRNGKey(seed))
    states = jax.jit(jax.vmap(wrapped.reset))(jax.random.split(key_reset, batch))
    phases = command_phases(key_phase, batch)
    step = jax.vmap(wrapped.step)

    def loop(carry, n):
        def body(i, carry):
            states, phases = carry
            return step(states, command_wave(i, phases)), phases

        return jax.lax.fori_loop(0, n, body, carry)

    return loop, (states, phases)


def main(argv: list[str] | None = None) -> list[dict]:
    """Time every backend at every batch size; print the table, write the rows."""
    parser = record.benchmark_parser(__doc__, first_line_only=True)
    parser.add_argument(
        "--batch-sizes",
        default="64,256,1024",
        help="comma list; k/M suffixes allowed (GPU: 4096,65536,1M)",
    )
    parser.add_argument("--backends", default="mjx,rigid")
    parser.add_argument(
        "--target-seconds",
        type=float,
        default=1.0,
        help="aim of each timed call (the step count is calibrated to it)",
    )
    parser.add_argument("--repeats", type=int, default=5)
    benchlib.add_budget_options(parser)
    args, argv = record.parse_benchmark_args(parser, argv)

    print(system_header("env_throughput: bare physics step vs full QuadNavEnv step"), flush=True)
    budget = Budget(args.time_budget)
    envs = {name: QuadNavEnv(EnvConfig(physics=name)) for name in args.backends.split(",")}
    rows = []
    for batch in sorted(parse_ints(args.batch_sizes), reverse=args.largest_first):
        for name, env in envs.items():
            row = dict(backend=name, batch=batch, substeps=env.substeps)
            # Calibration starts at 8 bare steps or 1 env step (= env.substeps physics steps).
            for kind, build, first in (("bare", bare_physics_loop, 8), ("env", full_env_loop, 1)):
                if budget.spent():
                    row[kind] = "skipped (time budget)"
                    continue
                try:
                    loop, state = build(env, batch)
                    timing = time_loop(
                        loop,
                        state,
                        target_seconds=args.target_seconds,
                        repeats=args.repeats,
                        first_steps=first,
                    )
                    row[kind] = dict(
                        rate=timing.rate(batch),
                        steps=timing.steps,
                        median_s=timing.median,
                        min_s=timing.minimum,
                        cpu_over_wall=timing.cpu_median / timing.median,
                        compile_s=timing.compile_seconds,
                    )
                except Exception as error:  # noqa: BLE001 - report (e.g. OOM) and carry on
                    row[kind] = short_error(error)
                del state
            rows.append(row)
            print(f"  done {name} batch={batch}: {_summary(row)}", flush=True)

    print()
    print_table(
        [
            "backend",
            "batch",
            "bare steps/s",
            "env steps/s",
            "env substeps/s",
            "env/bare",
            "compile s (bare, env)",
            "cpu/wall (bare, env)",
        ],
        [_table_row(row) for row in sorted(rows, key=lambda r: (r["batch"], r["backend"]))],
    )
    print(
        "\nenv substeps/s = env steps/s x substeps ("
        + ", ".join(f"{n}: {e.substeps}" for n, e in envs.items())
        + "); env/bare = env substeps/s / bare steps/s"
    )
    record.write_rows("env_throughput", rows, argv, root=args.results_dir)
    return rows


def _summary(row: dict) -> str:
    parts = []
    for kind in ("bare", "env"):
        value = row.get(kind)
        parts.append(
            f"{kind} {format_rate(value['rate'])}/s"
            if isinstance(value, dict)
            else f"{kind} {value}"
        )
    return ", ".join(parts)


def _table_row(row: dict) -> list:
    bare, env = row.get("bare"), row.get("env")
    bare_rate = bare["rate"] if isinstance(bare, dict) else None
    env_rate = env["rate"] if isinstance(env, dict) else None
    substep_rate = env_rate * row["substeps"] if env_rate else None
    ratio = f"{substep_rate / bare_rate:.2f}" if bare_rate and substep_rate else "-"
    text = lambda v, key, fmt: fmt % v[key] if isinstance(v, dict) else str(v)  # noqa: E731
    return [
        row["backend"],
        row["batch"],
        format_rate(bare_rate) if bare_rate else str(bare),
        format_rate(env_rate) if env_rate else str(env),
        format_rate(substep_rate),
        ratio,
        f"{text(bare, 'compile_s', '%.1f')}, {text(env, 'compile_s', '%.1f')}",
        f"{text(bare, 'cpu_over_wall', '%.2f')}, {text(env, 'cpu_over_wall', '%.2f')}",
    ]


if __name__ == "__main__":
    main()
