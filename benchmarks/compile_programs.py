"""What each program of a training run costs to compile, and how big it is.

For each configuration (train overrides), builds the programs the one-seed driver compiles
(`training/programs.py`) before and during its first iterations (init, the block of iterations
with its finiteness check, the periodic evaluation), each with the options the driver gives it,
and prints per program:
the CPU seconds of its lowering and of XLA's compile (each of `--repeats` compiles after
`jax.clear_caches()`, with the persistent cache off, so every one is cold; CPU seconds of this
process, which other processes' load changes less than wall time), its StableHLO size (ops,
`while` loops, and how many of those are Threefry hash functions: JAX lowers the hash on the CPU
to a rolled 5-iteration loop, one function per shape of random bits), and XLA's optimised module
(fusions, `while` loops: every call of a hash function is inlined into a loop of its own, copies).
The sizes are deterministic; the seconds are not.

Each configuration is measured with JAX's rolled Threefry loop, then with the hash unrolled
(`runtime.unroll_threefry_on_cpu`, as `train` runs it; the same bits), each program compiled with
the options the driver gives it under that lowering.

    python -m benchmarks.compile_programs --overrides "experiment=goalA env.physics=rigid"
    python -m benchmarks.compile_programs --repeats 3 --threefry rolled
"""

from __future__ import annotations

import re
import resource
import shlex

import jax
import jax.numpy as jnp

from benchmarks import record
from benchmarks.benchlib import system_header
from quadnav_jax.agents import Hyperparams
from quadnav_jax.cli import compose_run_config
from quadnav_jax.runtime import fast_compile_options, unroll_threefry_on_cpu
from quadnav_jax.training.loop import make_train_fns, split_seed_key
from quadnav_jax.training.programs import with_finiteness_check


def cpu_seconds() -> float:
    """User + system CPU seconds of this process so far (all its threads)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def sizes(stablehlo: str, optimised: str) -> dict:
    """Op counts of a program's StableHLO and of XLA's optimised HLO module."""
    ops = re.findall(r"= (?:\"?)(stablehlo\.\w+|func\.call)", stablehlo)
    return dict(
        stablehlo_ops=len(ops),
        stablehlo_whiles=stablehlo.count("stablehlo.while"),
        threefry_loops=len(re.findall(r"func\.func private @threefry2x32", stablehlo)),
        # " op(" is an instruction's opcode (results may be tuples, whose types hold spaces).
        hlo_fusions=optimised.count(" fusion("),
        hlo_whiles=optimised.count(" while("),
        hlo_copies=optimised.count(" copy("),
        hlo_lines=optimised.count("\n"),
    )


def programs(overrides: list[str]) -> dict:
    """name -> (function, arguments, compile options) as the driver compiles them."""
    config = compose_run_config(overrides)
    fns = make_train_fns(config)
    key, eval_key = split_seed_key(jax.random.PRNGKey(config.seed))
    hparams = Hyperparams.from_config(config.agent)
    carry = jax.eval_shape(fns.init, key, hparams)
    fast = jax.device_count() == 1 and config.env.physics == "rigid"
    quick = (fast_compile_options(jax.default_backend()) or None) if fast else None
    count = jax.ShapeDtypeStruct((), jnp.int32)
    return {
        "init": (fns.init, (key, hparams), quick, {}),
        "block": (with_finiteness_check(fns.run_iterations), (carry, count), None, {"donate": 0}),
        "evaluate": (fns.evaluate, (carry.learner.actor_params, eval_key), None, {}),
    }


def measure(overrides: list[str], repeats: int) -> list[dict]:
    """One row per program: compile CPU seconds of every repeat, and its sizes."""
    rows = []
    for name, (fn, args, options, how) in programs(overrides).items():
        lowering, compiling = [], []
        for _ in range(repeats):
            jax.clear_caches()
            jitted = jax.jit(fn, donate_argnums=how.get("donate", ()))
            started = cpu_seconds()
            lowered = jitted.lower(*args)
            lowered_at = cpu_seconds()
            compiled = lowered.compile(options)
            lowering.append(lowered_at - started)
            compiling.append(cpu_seconds() - lowered_at)
        row = dict(
            overrides=" ".join(overrides),
            program=name,
            options=options or {},
            lowering_cpu_s=min(lowering),
            compile_cpu_s=min(compiling),
            compile_cpu_s_all=compiling,
            **sizes(lowered.as_text(), compiled.as_text()),
        )
        rows.append(row)
        print(
            f"{name} | lower {row['lowering_cpu_s']:.2f} | compile {row['compile_cpu_s']:.2f} "
            f"({' '.join(f'{t:.2f}' for t in compiling)}) | StableHLO ops "
            f"{row['stablehlo_ops']}, whiles {row['stablehlo_whiles']} "
            f"(Threefry {row['threefry_loops']}) | HLO fusions {row['hlo_fusions']}, whiles "
            f"{row['hlo_whiles']}, copies {row['hlo_copies']}",
            flush=True,
        )
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    """Measure every configuration's programs; print them, write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument(
        "--overrides",
        nargs="*",
        default=["experiment=goalA env.physics=rigid"],
        help="quoted train override strings, one per case",
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--threefry",
        nargs="+",
        choices=("rolled", "unrolled"),
        default=["rolled", "unrolled"],
        help="the Threefry lowerings to measure, in this order (JAX's rolled CPU loop; "
        "runtime.unroll_threefry_on_cpu, which cannot be undone in the process, so last)",
    )
    args, argv = record.parse_benchmark_args(parser, argv)
    if args.threefry[-1:] != ["unrolled"] and "unrolled" in args.threefry:
        parser.error("--threefry: unrolled can only come last (it cannot be undone)")
    jax.config.update("jax_enable_compilation_cache", False)  # every compile cold
    print(system_header("compile_programs"), flush=True)
    rows = []
    for threefry in args.threefry:
        if threefry == "unrolled":
            unroll_threefry_on_cpu()
        for spec in args.overrides:
            print(
                f"\n== {spec or '(defaults)'}, {threefry} Threefry: program | CPU seconds "
                f"(min of {args.repeats}) | sizes"
            )
            rows += [
                dict(row, threefry=threefry) for row in measure(shlex.split(spec), args.repeats)
            ]
    record.write_rows("compile_programs", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
