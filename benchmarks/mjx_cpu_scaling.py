"""Does one vmapped `mjx.step` cost more per env as the batch grows? (BENCHMARKS.md, "CPU flags")

For each batch size, separately: compile time; the XLA buffer sizes of the step (arguments, outputs,
temporaries: the working set); one step's wall and *process CPU* time; the same inside a jitted
`fori_loop`; and a `fori_loop` over `chunked_vmap` (a `lax.map` over vmapped chunks). Wall time
on a shared machine includes time the process waits for a core; CPU time does not. The load
average is printed before and after, so a run can be judged.

    python -m benchmarks.mjx_cpu_scaling                              # 512 .. 8192
    XLA_FLAGS=--xla_cpu_multi_thread_eigen=false python -m benchmarks.mjx_cpu_scaling

`configure_xla()` adds the CPU fusion flag to a user's XLA_FLAGS unless they name
`ynn_fusion_type` themselves (BENCHMARKS.md, "CPU flags").
"""

from __future__ import annotations

import os
import statistics
import time

import jax
import jax.numpy as jnp
from mujoco import mjx

from benchmarks import record
from benchmarks.benchlib import parse_ints, print_table, system_header
from quadnav_jax.physics import load_mj_model


def chunked_vmap(fn, chunk: int):
    """vmap `fn` over the leading axis, `chunk` envs at a time (a `lax.map` over vmapped chunks).

    Written out rather than `lax.map(fn, xs, batch_size=)`
    because that one fails on mjx.Data (jax 0.10.2: ZeroDivisionError on its size-0 leaves).
    The batch must be a multiple of `chunk`; a smaller batch is vmapped whole.
    """
    batched = jax.vmap(fn)

    def run(tree):
        batch = jax.tree_util.tree_leaves(tree)[0].shape[0]
        if batch <= chunk:
            return batched(tree)
        if batch % chunk:
            raise ValueError(f"batch {batch} is not a multiple of chunk {chunk}")
        split = jax.tree_util.tree_map(
            lambda x: x.reshape((batch // chunk, chunk) + x.shape[1:]), tree
        )
        out = jax.lax.map(batched, split)
        return jax.tree_util.tree_map(lambda x: x.reshape((batch,) + x.shape[2:]), out)

    return run


def timed(call, repeats: int) -> tuple[float, float, float]:
    """(median wall, min wall, median CPU) seconds of `call()` after one warm-up."""
    jax.block_until_ready(call())
    walls, cpus = [], []
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        jax.block_until_ready(call())
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls), min(walls), statistics.median(cpus)


def main(argv: list[str] | None = None) -> list[dict]:
    """Measure every batch size; print the table, write the rows."""
    parser = record.benchmark_parser(__doc__, first_line_only=True)
    parser.add_argument("--batch-sizes", default="512,1024,2048,4096,8192")
    parser.add_argument("--loop-steps", type=int, default=20)
    parser.add_argument("--chunk", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=7)
    args, argv = record.parse_benchmark_args(parser, argv)
    print(system_header("mjx_cpu_scaling: per-env cost of a vmapped mjx.step vs batch"), flush=True)

    model = mjx.put_model(load_mj_model())
    blank = mjx.make_data(model)
    blank = blank.replace(qpos=blank.qpos.at[2].set(1.0))  # in the air: no active contact
    step = jax.vmap(lambda d: mjx.step(model, d))
    n = args.loop_steps
    rows, table = [], []
    for batch in parse_ints(args.batch_sizes):
        data = jax.jit(
            lambda d: jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (batch,) + x.shape), d)
        )(blank)
        start = time.perf_counter()
        one = jax.jit(step).lower(data).compile()
        compile_s = time.perf_counter() - start
        memory = one.memory_analysis()
        working_set = (
            memory.argument_size_in_bytes + memory.output_size_in_bytes + memory.temp_size_in_bytes
        )
        single = timed(lambda: one(data), args.repeats)
        looped = jax.jit(lambda d: jax.lax.fori_loop(0, n, lambda i, x: step(x), d))
        loop = timed(lambda: looped(data), max(2, args.repeats // 3))
        if batch > args.chunk and batch % args.chunk == 0:
            chunk_step = chunked_vmap(lambda d: mjx.step(model, d), args.chunk)
            chunked_step = jax.jit(lambda d: jax.lax.fori_loop(0, n, lambda i, x: chunk_step(x), d))
            chunked = timed(lambda: chunked_step(data), max(2, args.repeats // 3))
        else:
            chunked = None
        us = lambda seconds, steps=1: f"{seconds / steps / batch * 1e6:.2f}"  # noqa: E731
        rows.append(
            dict(
                batch=batch,
                compile_s=compile_s,
                working_set_bytes=working_set,
                step_wall_median_s=single[0],
                step_wall_min_s=single[1],
                step_cpu_median_s=single[2],
                loop_steps=n,
                loop_wall_s=loop[0],
                loop_cpu_s=loop[2],
                chunk=args.chunk,
                chunked_loop_wall_s=chunked[0] if chunked else None,
                chunked_loop_cpu_s=chunked[2] if chunked else None,
            )
        )
        table.append(
            [
                batch,
                f"{compile_s:.1f}",
                f"{working_set / 1e6:.1f}",
                f"{working_set / batch / 1e3:.1f}",
                f"{single[0] * 1e3:.1f}",
                f"{single[1] * 1e3:.1f}",
                us(single[0]),
                us(single[2]),
                us(loop[0], n),
                us(loop[2], n),
                us(chunked[0], n) if chunked else "-",
                us(chunked[2], n) if chunked else "-",
            ]
        )
        print(f"  batch {batch} done", flush=True)
    print()
    print_table(
        [
            "batch",
            "compile s",
            "working set MB",
            "kB/env",
            "step wall ms (median)",
            "step wall ms (min)",
            "us/env wall",
            "us/env CPU",
            "loop us/env wall",
            "loop us/env CPU",
            f"map({args.chunk}) us/env wall",
            f"map({args.chunk}) us/env CPU",
        ],
        table,
    )
    load = os.getloadavg()
    print(
        f"\nload average at the end: {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} "
        f"on {os.cpu_count()} CPUs; loop = jitted fori_loop of {n} steps"
    )
    record.write_rows("mjx_cpu_scaling", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
