"""Where the time of a training iteration goes: FLOPs and bytes against the device's ceilings.

For one configuration (train overrides), compiles and times, each on its own:
  * one env step of all envs (the vmapped AutoResetWrapper(QuadNavEnv).step, 25 physics substeps),
  * one learner update (a TD3/DDPG step on one replay minibatch, the sampling included),
  * one whole training iteration (env steps + replay add + updates, as `train` runs it),
and prints for each XLA's cost analysis (FLOPs, bytes accessed), the measured time, the achieved
FLOP/s and bytes/s, and the fraction of the device's ceilings, which are measured in the same run
(a large f32 matmul for FLOP/s, a large elementwise op for memory bandwidth). Arithmetic intensity
(FLOPs / byte) against the ceilings' ratio says which bound a kernel could hit; a fraction far
below both says the time goes to launch latency and small kernels instead.

Then the memory a run takes (replay buffer, env states, learner) from the shapes alone, for a grid
of env counts and buffer sizes, and optionally a `jax.profiler` trace of a few iterations
(`--trace [DIR]`, default runs/profile_trace, git-ignored like all of runs/; open it with
TensorBoard's profile plugin or Perfetto).

    python -m benchmarks.profile_iteration --overrides "" "env.physics=rigid" --trace
"""

from __future__ import annotations

import shlex

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks import record
from benchmarks.benchlib import parse_ints, system_header, time_call
from quadnav_jax.agents import actor_critic
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import replace
from quadnav_jax.envs import AutoResetWrapper
from quadnav_jax.training.loop import make_train_fns

DEFAULT_TRACE_DIR = "runs/profile_trace"  # under runs/, which git ignores


def timed(fn, *args, repeats: int = 5) -> float:
    """Median wall seconds of fn(*args) (compiled beforehand), benchlib's method."""
    return time_call(lambda: fn(*args), repeats=repeats).median


def cost(compiled) -> tuple[float, float]:
    """(FLOPs, bytes accessed) of a compiled function from XLA's cost analysis."""
    analysis = compiled.cost_analysis()
    if isinstance(analysis, (list, tuple)):  # older jax returns one dict per computation
        analysis = analysis[0] if analysis else {}
    return float(analysis.get("flops", 0.0)), float(analysis.get("bytes accessed", 0.0))


def ceilings(matmul_size: int, stream_bytes: int) -> dict:
    """Measured FLOP/s of an f32 matmul and bytes/s of a streaming elementwise op."""
    a = jnp.ones((matmul_size, matmul_size), jnp.float32)
    matmul = jax.jit(lambda x: x @ x)
    flops = 2.0 * matmul_size**3 / timed(matmul, a)
    n = stream_bytes // 4
    x = jnp.ones((n,), jnp.float32)
    stream = jax.jit(lambda v: v * 1.5 + 0.5)
    bandwidth = 2.0 * n * 4 / timed(stream, x)  # one read, one write
    return dict(matmul_flops_per_s=flops, stream_bytes_per_s=bandwidth)


def tree_bytes(tree) -> int:
    """Bytes of every array leaf of `tree` (shapes and dtypes only)."""
    return int(
        sum(np.prod(leaf.shape) * leaf.dtype.itemsize for leaf in jax.tree_util.tree_leaves(tree))
    )


def memory_grid(overrides: list[str], env_counts: list[int], buffer_sizes: list[int]) -> list[dict]:
    """Bytes of the training carry's parts from shapes only (jax.eval_shape allocates nothing)."""
    rows = []
    for num_envs in env_counts:
        for buffer_size in buffer_sizes:
            config = replace(
                compose_run_config(overrides),
                num_envs=num_envs,
                buffer_size=buffer_size,
                batch_size=min(256, buffer_size),
            )
            fns = make_train_fns(config)
            carry = jax.eval_shape(fns.init, jax.random.PRNGKey(0))
            rows.append(
                dict(
                    num_envs=num_envs,
                    buffer_size=buffer_size,
                    buffer_bytes=tree_bytes(carry.buffer),
                    env_bytes=tree_bytes(carry.env_state),
                    learner_bytes=tree_bytes(carry.learner),
                    total_bytes=tree_bytes(carry),
                )
            )
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    """Profile every configuration; print the tables, write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument(
        "--overrides", nargs="*", default=[""], help="quoted train override strings, one per case"
    )
    parser.add_argument("--matmul-size", type=int, default=8192)
    parser.add_argument("--stream-mib", type=int, default=1024)
    parser.add_argument("--memory-envs", default="64,1024,16384,131072")
    parser.add_argument("--memory-buffers", default="200000,2000000")
    parser.add_argument(
        "--trace",
        nargs="?",
        const=DEFAULT_TRACE_DIR,
        default="",
        metavar="DIR",
        help=f"write a jax.profiler trace of 3 iterations to DIR (default {DEFAULT_TRACE_DIR})",
    )
    args, argv = record.parse_benchmark_args(parser, argv)
    print(system_header("profile_iteration"), flush=True)
    limits = ceilings(args.matmul_size, args.stream_mib * 2**20)
    print(
        f"ceilings: f32 matmul {limits['matmul_flops_per_s'] / 1e12:.2f} TFLOP/s, "
        f"stream {limits['stream_bytes_per_s'] / 1e9:.0f} GB/s "
        f"(ridge {limits['matmul_flops_per_s'] / limits['stream_bytes_per_s']:.1f} FLOP/byte)",
        flush=True,
    )
    report = dict(ceilings=limits, cases=[])
    for spec in args.overrides:
        overrides = shlex.split(spec)
        config = compose_run_config(overrides)
        fns = make_train_fns(config)
        carry = jax.jit(fns.init)(jax.random.PRNGKey(0))
        iteration = jax.jit(fns.iteration)
        for _ in range(max(2, config.learning_starts // fns.transitions_per_iteration + 2)):
            carry, metrics = iteration(carry)  # fill the buffer past learning_starts: updates run
        assert float(metrics["updating"]) == 1.0
        env_step = jax.jit(jax.vmap(AutoResetWrapper(fns.env).step))
        action = jnp.zeros((config.num_envs, 3))
        key = jax.random.PRNGKey(1)
        sample = jax.jit(fns.sample_batch)
        batch = sample(carry.buffer, key)
        update = jax.jit(actor_critic.update)
        pieces = {
            "env step (all envs)": (env_step, (carry.env_state, action)),
            "replay sample (one minibatch)": (sample, (carry.buffer, key)),
            "learner update (one TD3/DDPG step)": (update, (carry.learner, batch, key)),
            "training iteration": (iteration, (carry,)),
        }
        case = dict(
            overrides=spec,
            num_envs=config.num_envs,
            batch_size=config.batch_size,
            env_steps_per_iteration=config.env_steps_per_iteration,
            updates_per_iteration=config.updates_per_iteration,
            pieces={},
        )
        print(
            f"\n== {spec or '(defaults)'}: {config.env.physics}, {config.num_envs} envs x "
            f"{config.env_steps_per_iteration} steps, "
            f"{config.updates_per_iteration} updates of batch "
            f"{config.batch_size}"
        )
        print(
            "piece | time | MFLOP | MB accessed | FLOP/byte | TFLOP/s (% of matmul) "
            "| GB/s (% of stream)"
        )
        counts = {
            "env step (all envs)": config.env_steps_per_iteration,
            "replay sample (one minibatch)": config.updates_per_iteration,
            "learner update (one TD3/DDPG step)": config.updates_per_iteration,
        }
        for name, (fn, fn_args) in pieces.items():
            compiled = fn.lower(*fn_args).compile()
            flops, nbytes = cost(compiled)
            if name == "env step (all envs)":
                # The physics substeps are a lax.scan, whose body XLA counts once: scale by the
                # substep count (slightly over: the reset and reward around the scan scale too).
                flops, nbytes = flops * fns.env.substeps, nbytes * fns.env.substeps
            if name == "training iteration":
                # XLA's cost analysis counts a loop body once, whatever its trip count: the
                # iteration's totals are its pieces times how often it runs them.
                flops = sum(case["pieces"][p]["flops"] * n for p, n in counts.items())
                nbytes = sum(case["pieces"][p]["bytes"] * n for p, n in counts.items())
            seconds = timed(fn, *fn_args)
            memory = compiled.memory_analysis()
            row = dict(
                seconds=seconds,
                flops=flops,
                bytes=nbytes,
                temp_bytes=getattr(memory, "temp_size_in_bytes", None),
                flops_per_s=flops / seconds,
                bytes_per_s=nbytes / seconds,
            )
            case["pieces"][name] = row
            print(
                f"{name} | {seconds * 1e3:.3f} ms | {flops / 1e6:.1f} | {nbytes / 1e6:.1f} | "
                f"{flops / max(nbytes, 1):.2f} | {row['flops_per_s'] / 1e12:.4f} "
                f"({100 * row['flops_per_s'] / limits['matmul_flops_per_s']:.2f}%) | "
                f"{row['bytes_per_s'] / 1e9:.1f} "
                f"({100 * row['bytes_per_s'] / limits['stream_bytes_per_s']:.2f}%)",
                flush=True,
            )
        it = case["pieces"]["training iteration"]["seconds"]
        parts = {p: case["pieces"][p]["seconds"] * n for p, n in counts.items()}
        print(
            f"iteration {it * 1e3:.2f} ms; its parts timed alone, times their counts: "
            + " + ".join(f"{p.split(' (')[0]} {v * 1e3:.2f} ms" for p, v in parts.items())
            + f" = {sum(parts.values()) * 1e3:.2f} ms"
            + " (a gather's 'bytes accessed' counts its whole operand)"
        )
        report["cases"].append(case)
        if args.trace and spec == args.overrides[0]:
            try:
                jax.profiler.start_trace(args.trace)
                for _ in range(3):
                    carry, metrics = iteration(carry)
                jax.block_until_ready(metrics)
                jax.profiler.stop_trace()
                print(f"trace of 3 iterations written to {args.trace}")
            except Exception as err:  # a profiler backend may be missing; the figures above stand
                print(f"no trace: {type(err).__name__}: {err}")
    envs, buffers = parse_ints(args.memory_envs), parse_ints(args.memory_buffers)
    grid = memory_grid(shlex.split(args.overrides[0]), envs, buffers)
    report["memory"] = grid
    print(
        "\nmemory of the training state (from shapes): envs | buffer transitions | replay MB "
        "| envs MB | learner MB | total MB"
    )
    for row in grid:
        print(
            f"{row['num_envs']} | {row['buffer_size']} | {row['buffer_bytes'] / 1e6:.1f} | "
            f"{row['env_bytes'] / 1e6:.1f} | {row['learner_bytes'] / 1e6:.2f} | "
            f"{row['total_bytes'] / 1e6:.1f}"
        )
    record.write_rows("profile_iteration", report_rows(report), argv, root=args.results_dir)
    return report_rows(report)


def report_rows(report: dict) -> list[dict]:
    """The report as flat rows, each tagged with its table: the ceilings, one row per (case,
    piece), one per memory grid point."""
    rows = [dict(table="ceilings", **report["ceilings"])]
    for case in report["cases"]:
        fields = {k: v for k, v in case.items() if k != "pieces"}
        rows += [
            dict(table="pieces", **fields, piece=name, **piece)
            for name, piece in case["pieces"].items()
        ]
    return rows + [dict(table="memory", **row) for row in report["memory"]]


if __name__ == "__main__":
    main()
