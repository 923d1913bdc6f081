"""Lower bound of the energy family: the least-battery open-loop plan through the differentiable
simulator under `env.energy_model=rotor_power` (docs/energy.md, "The study").

The lower_bound command line plans from the straight line at the velocity limit with eq. 3's
scales (its miss penalty of 20 battery units per metre dwarfs the rotor-power battery's ~0.02 per
metre, and its plan length leaves no time to reach 85 m). Here Adam starts twice, from the
straight line at the limit and from the straight line at the closed-form least-energy speed, with
a miss penalty of 1 unit per metre and 40 control steps, and the cheaper plan that reaches the
goal (before any other ending of the env: a plan that passes through an 'unstable' tilt or a crash
in the flight model is not kept) is replayed in the real env; `flight_model_steps` is its length
by the env's rules, which the replay's `steps` matches on the rigid backend.

    python -m benchmarks.energy_lower_bound                          # rigid, 300 iterations
    python -m benchmarks.energy_lower_bound --physics mjx --out results/energy/lower_bound.json
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from benchmarks import record


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Optimise from both starts, replay the best, print and return one row per start and the best."""
    parser = record.benchmark_parser(__doc__, first_line_only=True)
    parser.add_argument("--physics", default="rigid", choices=("rigid", "mjx"))
    parser.add_argument("--experiment", default="energy_long")
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--steps", type=int, default=40, help="plan length (control steps)")
    parser.add_argument(
        "--miss-penalty", type=float, default=1.0, help="battery units per metre missed"
    )
    parser.add_argument("--out", default="", help="JSON file for the rows")
    args, argv = record.parse_benchmark_args(parser, argv)

    import jax  # after configure_xla: XLA reads its flags when the backend starts

    from quadnav_jax.cli import compose_run_config
    from quadnav_jax.config import LowerBoundConfig
    from quadnav_jax.differentiable.flight import batched_reset, flight_env, nominal_config
    from quadnav_jax.differentiable.lower_bound import (
        optimise_open_loop,
        replay_in_real_env,
        straight_line_plan,
    )
    from quadnav_jax.envs.terminations import TERMINATION_NAMES
    from quadnav_jax.physics import quadrotor_spec
    from quadnav_jax.physics.aerodynamics import aero_params
    from quadnav_jax.physics.level_flight import least_energy_speed

    config = nominal_config(
        compose_run_config([f"experiment={args.experiment}", f"env.physics={args.physics}"]).env
    )
    spec = quadrotor_spec(config.model_path)
    v_star, _ = least_energy_speed(aero_params(config.model_path), spec.mass, spec.gravity)
    start, goal, limit = (
        np.asarray(x, float) for x in (config.start, config.goals[0], config.velocity_limit)
    )
    # The straight-line plan puts its fastest axis at scale x its limit; this scale makes the
    # horizontal speed v_star.
    per_limit = np.abs(goal - start) / limit
    fastest = int(np.argmax(per_limit))
    horizontal_share = abs(goal[fastest] - start[fastest]) / np.linalg.norm((goal - start)[:2])
    least_energy_scale = float(v_star * horizontal_share / limit[fastest])

    env = flight_env(config)
    states = batched_reset(env)(jax.random.split(jax.random.PRNGKey(0), 1))
    rows, best = [], None
    for name, scale in (("from_limit", 0.95), ("from_least_energy_speed", least_energy_scale)):
        plan = straight_line_plan(config, goal, args.steps, scale)
        try:
            settings = LowerBoundConfig(
                iterations=args.iterations, steps=args.steps, miss_penalty=args.miss_penalty
            )
            result = optimise_open_loop(
                env, states, plan, settings, log_every=args.iterations // 10
            )
        except RuntimeError as err:  # no plan of this start reached the goal
            rows.append({"start": name, "scale": scale, "error": str(err)})
            continue
        speed = (
            np.linalg.norm(np.diff(result.position[:, :2], axis=0), axis=-1) / config.control_period
        )
        rows.append(
            {
                "start": name,
                "scale": scale,
                "flight_model_battery": result.battery_used,
                "steps_to_goal": result.steps_to_goal,
                "flight_model_steps": result.env_steps,
                "peak_speed_mps": float(speed.max()),
                "speed_profile_mps": speed.round(2).tolist(),
            }
        )
        if best is None or result.battery_used < best[1].battery_used:
            best = (name, result)
    if best is not None:
        real = replay_in_real_env(config, best[1].plan)
        rows.append(
            {
                "start": "best",
                "from": best[0],
                "analytic_least_energy_speed_mps": v_star,
                "flight_model_steps": best[1].env_steps,
                **{
                    f"real_env_{k}": {
                        **{kk: v[kk] for kk in ("battery_used", "steps", "success")},
                        "ending": TERMINATION_NAMES[v["termination"]],
                    }
                    for k, v in real.items()
                },
            }
        )
    for row in rows:
        print({k: v for k, v in row.items() if k != "speed_profile_mps"})
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(rows, indent=1))
    record.write_rows(
        "energy_lower_bound",
        rows,
        argv,
        root=args.results_dir,
    )
    return rows


if __name__ == "__main__":
    main()
