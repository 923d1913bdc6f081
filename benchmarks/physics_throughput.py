"""Physics steps/s side by side: the MJX and rigid backends of quadnav_jax against crazyflow.

One run, the same method for every case (benchmarks/benchlib.py), batch sizes 1 .. 10,000 on CPU
(`--gpu`: 1 .. 1,000,000). Cases, each a vmapped / batched step inside one jitted call:

  ours   mjx step           `mjx.step` of assets/quadrotor.xml (contacts, constraint solver)
         rigid step         `RigidPhysics.step` (plain-JAX 6-DoF rigid body, crude ground)
         rigid+ctrl         our cascaded velocity controller + rigid step (one env substep)
         env (rigid)        AutoResetWrapper(QuadNavEnv) step, counted in physics substeps
  peer   cf fp rotor_vel    crazyflow Sim, first-principles dynamics, rotor-speed commands: the
                            bare dynamics pipeline (rotor dynamics, drag, Euler, floor clip)
         cf fp attitude     crazyflow Sim defaults: first principles + Mellinger attitude control
         cf so_rpy attitude crazyflow Sim, fitted so_rpy model (its cheapest dynamics)
         cf gym ReachPos    crazyflow's gymnasium VectorEnv `ReachPosEnv` (so_rpy), per sim step

crazyflow's steps are at its default 500 Hz, ours at the MJCF's 100 Hz: steps/s counts steps, not
simulated seconds. Its `Sim.step(n)` is a jitted `lax.scan` with static n (`sim._step`, timed
directly so that the same input is stepped at every repeat); we time ours with a traced n.

    python -m benchmarks.physics_throughput                 # CPU, 1..10k
    python -m benchmarks.physics_throughput --gpu           # GPU, 1..1M

The peer is installed apart (BENCHMARKS.md, "crazyflow install"): see PEER_INSTALL below.
"""

from __future__ import annotations

import os
import shlex
import time

# crazyflow requires SciPy's array API mode, which must be set before anything imports scipy.
os.environ.setdefault("SCIPY_ARRAY_API", "1")

import jax  # after SCIPY_ARRAY_API, as every import below
import jax.numpy as jnp

from benchmarks import benchlib, record
from benchmarks.benchlib import (
    Budget,
    parse_ints,
    print_table,
    short_error,
    system_header,
    time_loop,
    time_static,
)
from benchmarks.env_throughput import (
    bare_physics_loop,
    controller_physics_loop,
    full_env_loop,
)
from benchmarks.formatting import format_rate
from quadnav_jax.config import EnvConfig
from quadnav_jax.envs import QuadNavEnv

CPU_BATCHES = "1,10,100,1000,10000"
GPU_BATCHES = "1,100,10000,100000,1000000"
OURS = ("mjx step", "rigid step", "rigid+ctrl", "env (rigid)")
PEER = ("cf fp rotor_vel", "cf fp attitude", "cf so_rpy attitude", "cf gym ReachPos")
# crazyflow 0.4.0 pins jax!=0.10.2: installed with its dependencies, it would replace this jax.
PEER_INSTALL = (
    "pip install casadi gymnasium array-api-compat array-api-extra farama-notifications"
    " && pip install --no-deps crazyflow==0.4.0"
)


def import_crazyflow() -> object:
    """The crazyflow module; exits with the install command when it (or casadi) is missing."""
    try:
        import crazyflow
    except Exception as error:  # noqa: BLE001 - any failure: say what to install
        raise SystemExit(
            f"physics_throughput: the peer simulator cannot be imported ({type(error).__name__}: "
            f"{error}).\nInstall it with\n    {PEER_INSTALL}\nor time only our cases: "
            f"--cases {shlex.quote(','.join(OURS))}"
        ) from error
    return crazyflow


def our_cases(batch: int, envs: dict) -> dict:
    """name -> (builder returning (loop, state), physics steps per loop iteration, first n)."""
    rigid_env = envs["rigid"]

    return {
        "mjx step": (lambda: bare_physics_loop(envs["mjx"], batch), 1, 4),
        "rigid step": (lambda: bare_physics_loop(rigid_env, batch), 1, 8),
        "rigid+ctrl": (lambda: controller_physics_loop(rigid_env, batch), 1, 8),
        "env (rigid)": (lambda: full_env_loop(rigid_env, batch), rigid_env.substeps, 1),
    }


def crazyflow_sim_call(crazyflow, batch: int, dynamics: str, control: str, device: str):
    """make_call(n) for crazyflow's jitted step of n steps, from hover at 1 m, hover commands."""
    # The peer is optional: its modules are imported only where it is timed.
    from crazyflow.control.transform import motor_force2rotor_vel
    from crazyflow.dynamics import load_params

    # fused_mjx_model only merges the drone's visual meshes (render model); the step never reads it.
    sim = crazyflow.Sim(
        n_worlds=batch,
        n_drones=1,
        dynamics=dynamics,
        control=control,
        device=device,
        fused_mjx_model=True,
    )
    sim.reset()
    params = load_params(sim.dynamics, sim.drone)
    weight = float(params["mass"]) * 9.81
    states = sim.data.states
    sim.data = sim.data.replace(states=states.replace(pos=states.pos.at[..., 2].set(1.0)))
    if control == "rotor_vel":
        rpm = motor_force2rotor_vel(jnp.full((batch, 1, 4), weight / 4), params["rpm2thrust"])
        sim.rotor_vel_control(rpm)
    else:
        sim.attitude_control(jnp.zeros((batch, 1, 4)).at[..., 3].set(weight))
    data = sim.data
    return lambda n: lambda: sim._step(data, n_steps=n)


def crazyflow_gym_call(crazyflow, batch: int, device: str):
    """make_call(n): n steps of crazyflow's ReachPosEnv (gymnasium VectorEnv) at hover thrust."""
    env = crazyflow.envs.ReachPosEnv(num_envs=batch, device=device)
    env.reset(seed=0)
    low, high = env.single_action_space.low, env.single_action_space.high
    action = jnp.broadcast_to(jnp.asarray((low + high) / 2), (batch, low.shape[0]))

    def make_call(n):
        def call():
            out = None
            for _ in range(n):
                out = env.step(action)
            return out

        return call

    return make_call, env.n_substeps


def main(argv: list[str] | None = None) -> list[dict]:
    """Time every case at every batch size; print the tables, write the rows."""
    parser = record.benchmark_parser(__doc__, first_line_only=True)
    parser.add_argument("--gpu", action="store_true", help=f"GPU batch sizes {GPU_BATCHES}")
    parser.add_argument("--batch-sizes", default="", help=f"comma list (default CPU {CPU_BATCHES})")
    parser.add_argument("--cases", default=",".join(OURS + PEER), help="comma list of case names")
    parser.add_argument("--target-seconds", type=float, default=0.5)
    parser.add_argument("--repeats", type=int, default=3)
    benchlib.add_budget_options(parser)
    args, argv = record.parse_benchmark_args(parser, argv)
    cases = [c.strip() for c in args.cases.split(",")]
    unknown = [c for c in cases if c not in OURS + PEER]
    if unknown:
        parser.error(f"unknown cases {unknown}; valid: {list(OURS + PEER)}")

    crazyflow = import_crazyflow() if any(c in PEER for c in cases) else None
    peer_note = f"crazyflow {crazyflow.__version__}" if crazyflow else "peer not timed"

    print(system_header("physics_throughput: quadnav_jax backends vs crazyflow"), flush=True)
    print(f"peer: {peer_note}", flush=True)
    batches = parse_ints(args.batch_sizes or (GPU_BATCHES if args.gpu else CPU_BATCHES))
    device = "gpu" if jax.default_backend() == "gpu" else "cpu"
    budget = Budget(args.time_budget)
    envs = {name: QuadNavEnv(EnvConfig(physics=name)) for name in ("mjx", "rigid")}
    results: dict[str, dict[int, object]] = {case: {} for case in cases}

    for batch in sorted(batches, reverse=args.largest_first):
        ours = our_cases(batch, envs)
        for case in cases:
            if budget.spent():
                results[case][batch] = "budget"
                continue
            start = time.perf_counter()
            try:
                if case in ours:
                    build, per_iteration, first = ours[case]
                    loop, state = build()
                    timing = time_loop(
                        loop,
                        state,
                        target_seconds=args.target_seconds,
                        repeats=args.repeats,
                        first_steps=first,
                    )
                else:
                    if case == "cf gym ReachPos":
                        make_call, per_iteration = crazyflow_gym_call(crazyflow, batch, device)
                    else:
                        dynamics, control = {
                            "cf fp rotor_vel": ("first_principles", "rotor_vel"),
                            "cf fp attitude": ("first_principles", "attitude"),
                            "cf so_rpy attitude": ("so_rpy", "attitude"),
                        }[case]
                        make_call = crazyflow_sim_call(crazyflow, batch, dynamics, control, device)
                        per_iteration = 1
                    timing = time_static(
                        make_call,
                        target_seconds=args.target_seconds,
                        repeats=args.repeats,
                        first_steps=2,
                    )
                results[case][batch] = timing.rate(batch) * per_iteration
            except Exception as error:  # noqa: BLE001 - report (OOM, unsupported) and carry on
                results[case][batch] = short_error(error)
            value = results[case][batch]
            shown = format_rate(value) if isinstance(value, float) else value
            print(
                f"  {case:>20} batch={batch:>8}: {shown} steps/s "
                f"({time.perf_counter() - start:.0f} s incl. compile)",
                flush=True,
            )

    show = lambda v: format_rate(v) if isinstance(v, float) else str(v)  # noqa: E731
    print("\nphysics steps/s (all envs together)")
    print_table(
        ["batch"] + cases, [[b] + [show(results[c].get(b)) for c in cases] for b in batches]
    )

    ratios = [
        ("rigid step", "cf fp rotor_vel"),
        ("rigid step", "cf so_rpy attitude"),
        ("rigid+ctrl", "cf fp attitude"),
        ("env (rigid)", "cf gym ReachPos"),
        ("mjx step", "cf fp rotor_vel"),
    ]
    ratios = [(a, b) for a, b in ratios if a in results and b in results]
    if ratios:

        def ratio(a, b, batch):
            x, y = results[a].get(batch), results[b].get(batch)
            return f"{x / y:.3g}x" if isinstance(x, float) and isinstance(y, float) else "-"

        print("\nratios (ours / crazyflow), > 1 means ours is faster")
        print_table(
            ["batch"] + [f"{a} / {b}" for a, b in ratios],
            [[b] + [ratio(x, y, b) for x, y in ratios] for b in batches],
        )
    rows = [
        dict(case=case, batch=batch, steps_per_s=value)
        if isinstance(value, float)
        else dict(case=case, batch=batch, steps_per_s=None, status=value)
        for case, by_batch in results.items()
        for batch, value in sorted(by_batch.items())
    ]
    record.write_rows("physics_throughput", rows, argv, root=args.results_dir, notes=peer_note)
    return rows


if __name__ == "__main__":
    main()
