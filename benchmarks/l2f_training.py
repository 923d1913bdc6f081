"""Learning to Fly's own TD3 quadrotor training (Eschmann et al., "Learning to Fly in Seconds",
arXiv:2311.13081), built and timed on this machine: the external reference that
`train_time_to_solve --l2f-training SRC` runs in the same call as our time to solve, so that the
two share the CPU and the hour.

SRC is a checkout of https://github.com/arplaboratory/learning-to-fly with its `external/rl_tools`
submodule (`git clone --recursive`). Its `src/training.cpp` is compiled as the repository's
`training_benchmark` target is (`LEARNING_TO_FLY_IN_SECONDS_BENCHMARK`: no logging, UI or
checkpoints; a fixed budget of 300k steps, no early stop) with one g++ call, and run; the row keeps
the time the program prints for its training ("Training took"), the process's wall time and the
compile's. With `--mkl PREFIX` (a prefix holding MKL's `include/` and `lib/`, for example a venv
after `pip install mkl mkl-include`) RLtools uses MKL for its matrix products, single-threaded as
the L2F README runs it; without it RLtools' generic C++ products, which on the 2-core AMD EPYC
took 835 s against MKL's 49 s (2026-12-17): time L2F with a BLAS.

    python -m benchmarks.l2f_training --source ~/learning_to_fly --mkl ~/mklenv --repeats 3
"""

from __future__ import annotations

import os
import re
import statistics
import subprocess
import time
from pathlib import Path

from benchmarks import record

FLAGS = ("-std=c++17", "-O3", "-ffast-math", "-march=native", "-DNDEBUG")
"""Release flags (the L2F README builds with CMAKE_BUILD_TYPE=Release); -march=native as a
from-source build for the machine it runs on."""

TRAINING_TOOK = re.compile(r"Training took: ([0-9.]+)s")


def _commit(folder: Path) -> str | None:
    """The git commit of `folder` if it is a checkout (a submodule included), else None."""
    proc = subprocess.run(
        ["git", "-C", str(folder), "rev-parse", "HEAD"], capture_output=True, text=True
    )
    if proc.returncode != 0:
        return None
    return proc.stdout.strip() or None


def build(source: Path, out: Path, mkl: Path | None = None) -> dict:
    """Compile SRC's training benchmark into `out`/l2f_training; what was built, and how long the
    compile took. Raises with the compiler's message when it fails."""
    source = source.resolve()
    if not (source / "src" / "training.cpp").is_file():
        raise FileNotFoundError(f"{source} is not a learning-to-fly checkout (no src/training.cpp)")
    rl_tools = source / "external" / "rl_tools"
    if not (rl_tools / "include" / "rl_tools").is_dir():
        raise FileNotFoundError(
            f"{rl_tools} is empty: clone with --recursive (or `git submodule update --init`)"
        )
    out.mkdir(parents=True, exist_ok=True)
    binary = out / "l2f_training"
    command = ["g++", *FLAGS, "-DLEARNING_TO_FLY_IN_SECONDS_BENCHMARK"]
    command += ["-I", str(source / "include"), "-I", str(rl_tools / "include")]
    command += ["-I", str(source / "src"), str(source / "src" / "training.cpp"), "-o", str(binary)]
    if mkl is not None:
        mkl = mkl.resolve()
        libraries = sorted((mkl / "lib").glob("libmkl_rt.so*"))
        if not (mkl / "include" / "mkl.h").is_file() or not libraries:
            raise FileNotFoundError(f"{mkl} has no include/mkl.h and lib/libmkl_rt.so*")
        command += ["-DRL_TOOLS_BACKEND_ENABLE_MKL", "-I", str(mkl / "include")]
        command += [str(libraries[0]), f"-Wl,-rpath,{mkl / 'lib'}"]
    started = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True)
    compile_s = time.perf_counter() - started
    if proc.returncode != 0:
        raise RuntimeError(f"the L2F build failed:\n{proc.stderr[-3000:]}")
    compiler = subprocess.run(["g++", "--version"], capture_output=True, text=True).stdout
    return dict(
        binary=str(binary),
        compile_s=compile_s,
        compiler=compiler.splitlines()[0] if compiler else None,
        flags=" ".join(FLAGS),
        backend="mkl" if mkl is not None else "generic",
        l2f_commit=_commit(source),
        rl_tools_commit=_commit(rl_tools),
    )


def run(built: dict, timeout: float = 3600) -> dict:
    """One L2F training: its printed training time and the process's wall time."""
    # MKL single-threaded and without OpenMP, as the L2F README runs its training.
    env = dict(os.environ, MKL_NUM_THREADS="1", MKL_THREADING_LAYER="SEQUENTIAL")
    started = time.perf_counter()
    proc = subprocess.run(
        [built["binary"]], capture_output=True, text=True, env=env, timeout=timeout
    )
    wall = time.perf_counter() - started
    found = TRAINING_TOOK.search(proc.stdout)
    if proc.returncode != 0 or found is None:
        raise RuntimeError(f"L2F training failed (rc {proc.returncode}):\n{proc.stdout[-1500:]}")
    return dict(training_s=float(found.group(1)), process_wall_s=wall)


REFERENCE = "l2f_training"
"""The `reference` field of its rows, which the time-to-solve table tells from our runs by."""


def training_rows(rows: list[dict]) -> list[dict]:
    """The rows of L2F's training among `rows` (a time-to-solve call's, ours beside them)."""
    return [r for r in rows if r.get("reference") == REFERENCE]


def median_training_s(rows: list[dict]) -> float | None:
    """The upper median (a time that was measured) of L2F's training among `rows`; None if no
    training ran: what our median time to solve is divided by, in the printout and the table."""
    times = [r["training_s"] for r in training_rows(rows)]
    return statistics.median_high(times) if times else None


def measure(
    source: Path, out: Path, mkl: Path | None = None, repeats: int = 1, built: dict | None = None
) -> list[dict]:
    """`repeats` rows of L2F's training on this machine (built once unless `built` is given)."""
    built = built or build(source, out, mkl)
    info = {k: v for k, v in built.items() if k != "binary"}
    return [dict(reference=REFERENCE, repeat=i, **info, **run(built)) for i in range(repeats)]


def main(argv: list[str] | None = None) -> list[dict]:
    """Build L2F's training, run it `--repeats` times; print the times and write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument("--source", required=True, help="a learning-to-fly checkout (recursive)")
    parser.add_argument("--mkl", default="", help="prefix with MKL's include/ and lib/")
    parser.add_argument("--out", default="/tmp/l2f_training", help="folder for the binary")
    parser.add_argument("--repeats", type=int, default=1)
    args, argv = record.parse_benchmark_args(parser, argv)
    rows = measure(
        Path(args.source), Path(args.out), Path(args.mkl) if args.mkl else None, args.repeats
    )
    print(f"L2F training ({rows[0]['backend']}): compile {rows[0]['compile_s']:.1f} s")
    for row in rows:
        print(f"  training {row['training_s']:.1f} s (process {row['process_wall_s']:.1f} s)")
    record.write_rows("l2f_training", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
