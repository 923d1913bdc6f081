"""Validation of the energy model (docs/energy.md): hover power and the level-flight power curve.

The simulator flies the real env at each speed (quadnav_jax/envs/steady_flight.py: take-off,
then a constant velocity command held until the speed has settled, power measured over the last
2 s). Each point is compared with the closed form of the same model (quadnav_jax/physics/level_flight.py):
the hover power of momentum theory and the trimmed level-flight power at the measured speed.
The least energy per metre follows from both curves.

    python -m benchmarks.energy_validation                       # rigid backend
    python -m benchmarks.energy_validation --physics mjx --speeds 0,10,20
    python -m benchmarks.energy_validation --reference zeng2019        # a published model's curve
    python -m benchmarks.energy_validation --reference-csv curve.csv   # speed_mps,power_w rows
    python -m benchmarks.energy_validation --curve-json results/energy/validation.json

`--curve-json` writes the curve (closed form sampled densely, the flown points, the optima) that
the report's power-curve figure is drawn from; `--plot FILE` draws that figure directly.

`--reference zeng2019` compares the shape (power over hover power) point by point, at each flown
speed, with the published closed-form curve of benchmarks/published_power.py, and the speeds of
least power and least energy per metre with its own; `--reference-csv` does the same with a
published curve digitised into a CSV (speed_mps,power_w; the lowest speed taken as hover).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence

import numpy as np

from benchmarks import record
from benchmarks.published_power import ZENG2019, optima, zeng2019_power

DEFAULT_SPEEDS = "0,2,4,6,8,10,12,14,16,18,20,22"


def _csv_curve(path: str) -> list[tuple[float, float]]:
    """A digitised published curve: (speed_mps, power_w) rows of a CSV file."""
    with open(path, newline="") as handle:
        return [(float(r["speed_mps"]), float(r["power_w"])) for r in csv.DictReader(handle)]


def _reference_rows(
    rows: list[tuple[float, float]], hover: float, closed_form, source: str
) -> list[dict]:
    """Point-by-point shape comparison with a published curve, (speed_mps, power_w) rows."""
    reference_hover = min(rows, key=lambda r: r[0])[1]
    return [
        {
            "kind": "reference",
            "source": source,
            "speed_mps": v,
            "published_ratio": p / reference_hover,
            "model_ratio": float(closed_form(v)) / hover,
        }
        for v, p in rows
    ]


def validation_curve(
    rows: list[dict], closed_form, hover_closed: float, samples: int = 200
) -> dict:
    """The curve the report draws (quadnav_jax/report/energy_figures.py): the closed form sampled
    from 0 to the fastest flown speed, the flown points, hover power and the two optima."""
    flown = [r for r in rows if r["kind"] == "level_flight"]
    optimum = next(r for r in rows if r["kind"] == "optimum")
    speeds = np.linspace(0.0, max(r["speed_mps"] for r in flown), samples)
    return {
        "closed_form": {
            "speed_mps": speeds.tolist(),
            "power_w": [float(p) for p in np.asarray(closed_form(speeds))],
        },
        "simulator": {
            "commanded_mps": [r["commanded_mps"] for r in flown],
            "speed_mps": [r["speed_mps"] for r in flown],
            "power_w": [r["sim_power_w"] for r in flown],
        },
        "hover_power_w": hover_closed,
        **{k: optimum[k] for k in optimum if k != "kind"},
    }


def main(argv: Sequence[str] | None = None) -> list[dict]:
    """Print and return the validation rows (hover, curve, least-energy speed, reference)."""
    parser = record.benchmark_parser(__doc__, first_line_only=True)
    parser.add_argument("--physics", default="rigid", choices=("rigid", "mjx"))
    parser.add_argument("--speeds", default=DEFAULT_SPEEDS, help="commanded speeds, m/s")
    parser.add_argument("--reference-csv", default="", help="published curve: speed_mps,power_w")
    parser.add_argument(
        "--reference",
        default="",
        choices=("", "zeng2019"),
        help="a published closed-form curve (benchmarks/published_power.py)",
    )
    parser.add_argument(
        "--plot", default="", help="PNG of power and energy per metre against speed"
    )
    parser.add_argument(
        "--curve-json", default="", help="write the curve the report's figure is drawn from"
    )
    args, argv = record.parse_benchmark_args(parser, argv)

    from quadnav_jax.envs.steady_flight import fly_level, steady_flight_config  # imports JAX
    from quadnav_jax.evaluation.io import save_json
    from quadnav_jax.physics import quadrotor_spec
    from quadnav_jax.physics.aerodynamics import aero_params
    from quadnav_jax.physics.level_flight import (
        hover_power,
        least_energy_speed,
        least_power_speed,
        level_flight_power,
    )
    from quadnav_jax.report.energy_figures import plot_power_curve

    config = steady_flight_config(args.physics)
    params, spec = aero_params(config.model_path), quadrotor_spec(config.model_path)
    closed_form = lambda v: level_flight_power(params, spec.mass, spec.gravity, v)  # noqa: E731
    speeds = [float(v) for v in args.speeds.split(",")]
    sim = fly_level(speeds, args.physics)

    hover_closed = hover_power(params, spec.mass, spec.gravity)
    rows: list[dict] = []
    print(
        f"energy model validation ({args.physics} backend, mass {spec.mass} kg, "
        f"rotor radius {params.rotor_radius} m, drive efficiency {params.drive_efficiency:.3f}, "
        f"avionics {params.avionics_power} W)"
    )
    for i, commanded in enumerate(speeds):
        model = float(closed_form(sim["speed"][i]))
        row = {
            "kind": "level_flight",
            "commanded_mps": commanded,
            "speed_mps": float(sim["speed"][i]),
            "sim_power_w": float(sim["power"][i]),
            "closed_form_power_w": model,
            "relative_error": float(sim["power"][i]) / model - 1,
            # energy per metre is undefined at hover
            "sim_energy_per_metre_j": (
                float(sim["power"][i] / sim["speed"][i]) if sim["speed"][i] > 0.5 else float("nan")
            ),
            "height_drift_m": float(sim["height_drift"][i]),
            "termination": int(sim["termination"][i]),
        }
        rows.append(row)
    hover_rows = [r for r in rows if r["commanded_mps"] == 0.0]
    if hover_rows:
        rows.insert(
            0,
            {
                "kind": "hover",
                "sim_power_w": hover_rows[0]["sim_power_w"],
                "closed_form_power_w": hover_closed,
                "relative_error": hover_rows[0]["sim_power_w"] / hover_closed - 1,
            },
        )
    v_energy, j_per_m = least_energy_speed(params, spec.mass, spec.gravity)
    v_power, p_min = least_power_speed(params, spec.mass, spec.gravity)
    moving = [r for r in rows if r["kind"] == "level_flight" and r["speed_mps"] > 1.0]
    sim_best = min(moving, key=lambda r: r["sim_energy_per_metre_j"]) if moving else None
    rows.append(
        {
            "kind": "optimum",
            "least_power_speed_mps": v_power,
            "least_power_w": p_min,
            "least_energy_speed_mps": v_energy,
            "least_energy_j_per_m": j_per_m,
            "sim_least_energy_speed_mps": sim_best["speed_mps"] if sim_best else None,
            "sim_least_energy_j_per_m": sim_best["sim_energy_per_metre_j"] if sim_best else None,
        }
    )
    if args.reference_csv:
        curve = _csv_curve(args.reference_csv)
        rows.extend(_reference_rows(curve, hover_closed, closed_form, args.reference_csv))
    if args.reference == "zeng2019":
        # At each flown speed; the ratios need a hover point, added if no speed near 0 was flown.
        speeds = sorted(r["speed_mps"] for r in rows if r["kind"] == "level_flight")
        speeds = speeds if speeds and speeds[0] < 0.05 else [0.0, *speeds]
        curve = [(v, float(zeng2019_power(v))) for v in speeds]
        rows.extend(_reference_rows(curve, hover_closed, closed_form, ZENG2019["source"]))
        rows.append(
            {"kind": "reference_optimum", "source": ZENG2019["source"], **optima(zeng2019_power)}
        )

    for row in rows:
        if row["kind"] == "hover":
            print(
                f"hover: simulator {row['sim_power_w']:.2f} W, momentum theory "
                f"{row['closed_form_power_w']:.2f} W ({100 * row['relative_error']:+.2f}%)"
            )
    print(f"{'command':>8}{'speed':>8}{'sim W':>9}{'model W':>9}{'error':>8}{'J/m':>8}{'dz m':>7}")
    for row in rows:
        if row["kind"] == "level_flight":
            print(
                f"{row['commanded_mps']:>8.1f}{row['speed_mps']:>8.2f}{row['sim_power_w']:>9.1f}"
                f"{row['closed_form_power_w']:>9.1f}{100 * row['relative_error']:>+7.2f}%"
                f"{row['sim_energy_per_metre_j']:>8.1f}{row['height_drift_m']:>7.2f}"
            )
    optimum = next(r for r in rows if r["kind"] == "optimum")
    print(
        f"closed form: least power {optimum['least_power_w']:.1f} W at "
        f"{optimum['least_power_speed_mps']:.1f} m/s; least energy per metre "
        f"{optimum['least_energy_j_per_m']:.2f} J/m at {optimum['least_energy_speed_mps']:.2f} m/s"
    )
    if sim_best:
        print(
            f"simulator (sampled speeds): least energy per metre "
            f"{sim_best['sim_energy_per_metre_j']:.2f} J/m at {sim_best['speed_mps']:.2f} m/s"
        )
    if args.plot or args.curve_json:
        curve = validation_curve(rows, closed_form, hover_closed)
        curve["physics"] = args.physics
        if args.curve_json:
            save_json(args.curve_json, curve)
            print(f"wrote {args.curve_json}")
        if args.plot:
            print(f"wrote {plot_power_curve(curve, args.plot)}")
    for row in rows:
        if row["kind"] == "reference":
            print(
                f"reference {row['speed_mps']:6.1f} m/s: published P/P_hover "
                f"{row['published_ratio']:.3f}, model {row['model_ratio']:.3f}"
            )
        if row["kind"] == "reference_optimum":
            model_least_power = optimum["least_power_w"] / hover_closed
            print(
                f"published: least power {row['least_power_over_hover']:.3f} x hover at "
                f"{row['least_power_speed_mps']:.1f} m/s, least energy per metre at "
                f"{row['least_energy_speed_mps']:.1f} m/s; model: {model_least_power:.3f} x hover "
                f"at {optimum['least_power_speed_mps']:.1f} m/s, least energy per metre at "
                f"{optimum['least_energy_speed_mps']:.1f} m/s ({row['source']})"
            )
    record.write_rows(
        "energy_validation",
        rows,
        argv,
        root=args.results_dir,
    )
    return rows


if __name__ == "__main__":
    main()
