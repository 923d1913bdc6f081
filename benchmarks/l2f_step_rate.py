"""Step rate of Learning to Fly's quadrotor simulator (the `l2f` package of RLtools, Eschmann et
al., "Learning to Fly in Seconds", arXiv:2311.13081) from Python: its vectorised `step` on a batch
of envs, one call per step, the state copied back as its own example does. The reference that
`train_time_to_solve --l2f` times beside our runs; L2F's own training loop (C++) is not run here.

`l2f` builds from source (a C++ compile of minutes): install it outside the project's
environment, e.g. `pip install --target /some/dir l2f`, and point `PYTHONPATH` there.

    python -m benchmarks.l2f_step_rate --envs 8192
"""

from __future__ import annotations

import os
import time

import numpy as np

from benchmarks import record


def measure_l2f(envs: int = 8192, seconds: float = 2.0) -> dict:
    """One row: L2F simulator steps/s on `envs` envs over about `seconds`, or why it could not
    be timed (`error`)."""
    row: dict = dict(reference="l2f", envs=envs, omp_num_threads=os.environ.get("OMP_NUM_THREADS"))
    try:
        import l2f  # not a dependency of the project: see the module docstring
    except ImportError as err:
        return dict(row, error=f"l2f not installed ({err})")
    vector = getattr(l2f, f"vector{envs}", None)
    if vector is None:
        return dict(row, error=f"l2f has no vector{envs} (batches: powers of two to 8192)")
    device, rng = l2f.Device(), vector.VectorRng()
    env, params = vector.VectorEnvironment(), vector.VectorParameters()
    state, next_state = vector.VectorState(), vector.VectorState()
    vector.initialize_rng(device, rng, 0)
    vector.initialize_environment(device, env)
    vector.sample_initial_parameters(device, env, params, rng)
    vector.sample_initial_state(device, env, params, state, rng)
    action = np.zeros((envs, env.ACTION_DIM), dtype=np.float32)  # mid thrust on every motor

    def run(steps: int) -> float:
        started = time.perf_counter()
        for _ in range(steps):
            vector.step(device, env, params, state, action, next_state, rng)
            state.assign(next_state)
            vector.sample_initial_state_if_truncated(device, env, params, state, rng)
        return time.perf_counter() - started

    run(3)  # warm-up
    steps = max(3, int(3 / max(run(3), 1e-9) * seconds))
    timings = sorted(run(steps) for _ in range(3))
    return dict(
        row,
        version=getattr(l2f, "__version__", None),
        steps=steps,
        seconds_median=timings[1],
        steps_per_s=envs * steps / timings[1],
    )


def main(argv: list[str] | None = None) -> list[dict]:
    """Time the L2F step at each batch; print the rates and write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument("--envs", default="8192", help="comma-separated batch sizes")
    parser.add_argument("--seconds", type=float, default=2.0, help="per timed repeat")
    args, argv = record.parse_benchmark_args(parser, argv)
    rows = [measure_l2f(int(n), args.seconds) for n in args.envs.split(",")]
    for row in rows:
        rate = f"{row['steps_per_s']:,.0f} steps/s" if "steps_per_s" in row else row["error"]
        print(f"l2f, {row['envs']} envs: {rate}")
    record.write_rows("l2f_step_rate", rows, argv, root=args.results_dir)
    return rows


if __name__ == "__main__":
    main()
