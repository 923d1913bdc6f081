"""Time to solve goal A with the trainers a user could pick: TD3 (ours), brax's PPO, brax's SAC.

    python -m benchmarks.clients_time_to_solve                  # all three, rigid physics
    python -m benchmarks.clients_time_to_solve --trainers td3 brax_ppo --physics mjx

Each trainer runs in a fresh process on the same env (`experiment=goalA`, its `algo` YAML's
settings, seed 0, an empty compilation cache): `python -m quadnav_jax.train` for TD3 (stopping at
the first solve) and `python -m quadnav_jax.apps.train_brax algo=brax_ppo | brax_sac` for brax's
trainers (running their whole budget). Time to solve is counted from process start, compilation
included, to the first periodic evaluation (`RunConfig.eval_grid`: 50 episodes with rigid
physics, 20 with MJX, for all three) at or above `solved_success` (0.99); transitions are env
steps taken by then. Final success and battery
come from the same final comparison of every run: the policy on 100 identical episodes beside
the straight line. The rows are printed as a table and written as JSON (machine, jax version,
date, git commit, command) to results/benchmarks/clients_time_to_solve/<YYYYMMDD>_cpu-<N>core.json.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks import record

TRAINERS = {
    "td3": ("quadnav_jax.train", ["algo=td3", "target_success=0.99", "progress_bar=false"]),
    "brax_ppo": ("quadnav_jax.apps.train_brax", ["algo=brax_ppo"]),
    "brax_sac": ("quadnav_jax.apps.train_brax", ["algo=brax_sac"]),
}
"""Trainer name -> (module run with `python -m`, its overrides beyond the common ones)."""


def machine() -> dict[str, Any]:
    """The machine the rows were measured on: CPU, core count, JAX's device."""
    import jax

    device = jax.devices()[0]
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "device": f"{device.platform}: {device.device_kind}",
        "jax_version": jax.__version__,
        "python": platform.python_version(),
    }


def git_commit() -> str:
    """HEAD of the checkout the benchmark runs from ('unknown' outside git)."""
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_trainer(
    name: str, physics: str, out_root: Path, timeout: float, overrides: Sequence[str] = ()
) -> dict[str, Any]:
    """One trainer in a fresh process; its row (or the error it ended with)."""
    module, extra = TRAINERS[name]
    run_dir = out_root / name
    command = [
        sys.executable,
        "-m",
        module,
        "experiment=goalA",
        f"env.physics={physics}",
        *extra,
        f"run_dir={run_dir}",
        "compilation_cache_dir=",
        *overrides,
    ]
    started = time.time()
    proc = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    row: dict[str, Any] = {
        "trainer": name,
        "command": " ".join(command[1:]),
        "returncode": proc.returncode,
        "process_wall_s": time.time() - started,
    }
    summary_path = run_dir / "summary.json"
    if proc.returncode != 0 or not summary_path.exists():
        row["error"] = (proc.stdout + proc.stderr)[-2000:]
        return row
    summary = json.loads(summary_path.read_text())
    agent = summary["final_eval"]["controllers"]["agent"]
    straight = summary["final_eval"]["controllers"].get("straight_line", {})
    solved = summary.get("time_to_solve_s")
    # TD3 stops at its first solve, so its transitions are those to solve; brax's trainers log theirs.
    transitions = summary.get(
        "transitions_to_solve", summary.get("transitions") if solved is not None else None
    )
    row.update(
        status=summary.get("status"),
        time_to_solve_s=solved,
        transitions_to_solve=transitions,
        transitions_total=summary.get("transitions"),
        final_success=agent["success_rate"],
        final_battery=agent["battery_used_mean"],
        straight_line_battery=straight.get("battery_used_mean"),
        battery_ratio_to_straight_line=agent.get("battery_ratio_to_reference"),
    )
    return row


def _cell(value: Any, digits: int = 1) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def format_rows(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a markdown table."""
    header = (
        "trainer",
        "time to solve (s)",
        "transitions to solve",
        "process wall (s)",
        "final success (100 ep.)",
        "battery (successes)",
        "battery / straight line",
    )
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        if "error" in row:
            lines.append(
                f"| {row['trainer']} | failed (rc {row['returncode']}) |" + " |" * (len(header) - 2)
            )
            continue
        success = row["final_success"]
        lines.append(
            "| "
            + " | ".join(
                [
                    row["trainer"],
                    _cell(row["time_to_solve_s"])
                    if row["time_to_solve_s"] is not None
                    else "not solved",
                    f"{row['transitions_to_solve']:,}" if row["transitions_to_solve"] else "-",
                    _cell(row["process_wall_s"]),
                    f"{100 * success:.0f}%",
                    _cell(row["final_battery"]),
                    _cell(row["battery_ratio_to_straight_line"], 3),
                ]
            )
            + " |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Run the trainers one after another; print the table; write and return the rows."""
    parser = record.benchmark_parser(__doc__, first_line_only=True)
    parser.add_argument("--trainers", nargs="+", default=list(TRAINERS), choices=list(TRAINERS))
    parser.add_argument("--physics", default="rigid", choices=("rigid", "mjx"))
    parser.add_argument("--timeout", type=float, default=1200, help="seconds per trainer")
    parser.add_argument("--out", default="", help="folder for the runs (default: a temp dir)")
    parser.add_argument(
        "--overrides",
        nargs="*",
        default=[],
        help="more key=value overrides for every trainer (e.g. a smoke test's small budgets)",
    )
    args, argv = record.parse_benchmark_args(parser, argv)
    out_root = Path(args.out or tempfile.mkdtemp(prefix="clients_tts_"))
    out_root.mkdir(parents=True, exist_ok=True)
    host, commit = machine(), git_commit()  # the commit the runs start from
    now = datetime.datetime.now(datetime.UTC)
    print(
        f"clients time to solve, goalA, physics={args.physics}: {host['processor']}, "
        f"{host['cpu_count']} cores, {host['device']}, jax {host['jax_version']}, {now:%Y-%m-%d %H:%M} UTC"
    )
    rows = []
    for name in args.trainers:
        rows.append(run_trainer(name, args.physics, out_root, args.timeout, args.overrides))
        print(
            f"{name}: "
            + (
                "failed: " + rows[-1]["error"][-300:]
                if "error" in rows[-1]
                else f"solved at {_cell(rows[-1]['time_to_solve_s'])} s"
            ),
            flush=True,
        )
    print(format_rows(rows))
    if args.results_dir:
        record.write_rows(
            "clients_time_to_solve",
            rows,
            argv,
            root=args.results_dir,
            notes=f"physics={args.physics}; the runs start from commit {commit}",
        )
    return rows


if __name__ == "__main__":
    main()
