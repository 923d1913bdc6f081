"""Time-to-solve of `python -m quadnav_jax.train`: each configuration in a fresh process, timed
from process start (compilation included) to the first periodic evaluation at >= 99% success,
then the final 100-episode comparison. Prints one table row per run, with where the time went
before the first solve (startup = interpreter + imports + config, setup = env/buffer/learner
built, first iteration = its compile + run, evaluations, checkpoints, timed training).

Each configuration runs with an empty persistent compilation cache ("cold": everything compiles)
and, with `--warm`, once more on the cache the cold run filled ("warm": what a rerun costs);
`--warm-only` runs only the warm ones, on the caches a cold call with the same --out left.

Side by side, in the same call: `--baseline-commit REV` runs every configuration a second time
on the code of git revision REV (exported with `git archive`, our previous default as a fixed
reference), and `--l2f` times the step rate of Learning to Fly's simulator (the `l2f` package,
benchmarks/l2f_step_rate.py) where it is installed; `--l2f-training SRC` builds Learning to Fly's
own TD3 training from a checkout SRC (benchmarks/l2f_training.py, with MKL from `--l2f-mkl`) and
runs it once per repeat, after that repeat's runs. The closing table puts each of our times
beside its baseline and beside L2F's training measured in the call (medians over `--repeats`);
without `--l2f-training` it quotes the L2F training time measured on 2026-12-15. With `--merge` today's results file keeps the rows of earlier calls
that this one does not rerun (same overrides, cache, code and repeat; the L2F row).

    python -m benchmarks.train_time_to_solve --warm --runs "" "env.physics=rigid"
    python -m benchmarks.train_time_to_solve --warm --repeats 3 --baseline-commit 46fdd10 --l2f \
        --runs "env.physics=rigid" ""
    python -m benchmarks.train_time_to_solve --repeats 3 --l2f-training ~/learning_to_fly \
        --l2f-mkl ~/mklenv --runs "env.physics=rigid" ""
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import l2f_training, record

# The external reference quoted when `--l2f-training` is not given: L2F's own TD3 quadrotor
# training, 300k steps with a fixed budget, timed on this project's 2-core Intel CPU on 2026-12-15
# (its 4.9 s C++ compile excluded); the paper (Eschmann et al., "Learning to Fly in Seconds",
# arXiv:2311.13081) reports 18 s on a laptop.
L2F_TRAINING = (
    "L2F TD3, 300k steps: 40.6-41.6 s on this 2-core CPU (2026-12-15); 18 s on a laptop (its paper)"
)

SCRIPT = "train_time_to_solve"
"""Its folder under results/benchmarks/."""

BREAKDOWN = (
    "startup_s",
    "setup_s",
    "first_iteration_s",
    "eval_seconds",
    "checkpoint_seconds",
    "train_seconds",
)


def export_revision(revision: str, out_root: Path) -> tuple[str, Path]:
    """(short hash, folder) of git revision `revision` of this checkout, exported into `out_root`
    (a folder `out_root/code_<revision>` already there is used as it is: a host without git)."""
    if (out_root / f"code_{revision}" / "quadnav_jax").is_dir():
        return revision, out_root / f"code_{revision}"
    root = Path(__file__).resolve().parents[1]
    short = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "--short", revision],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    tree = out_root / f"code_{short}"
    if not (tree / "quadnav_jax").is_dir():
        tree.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(
            ["git", "-C", str(root), "archive", short], capture_output=True, check=True
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return short, tree


def revision_env(tree: Path) -> dict:
    """The environment of a run of the exported revision in `tree`: its package first on the path,
    the rest of the path (installed extras) after it. Raises unless a process started in `tree`
    with it imports the revision's package (a baseline that ran this checkout would look fine)."""
    path = os.pathsep.join(p for p in (str(tree), os.environ.get("PYTHONPATH")) if p)
    env = dict(os.environ, PYTHONPATH=path)
    probe = subprocess.run(
        [sys.executable, "-c", "import quadnav_jax; print(quadnav_jax.__file__)"],
        capture_output=True,
        text=True,
        cwd=tree,
        env=env,
        check=True,
    ).stdout.strip()
    if not Path(probe).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"the baseline in {tree} imports quadnav_jax from {probe}")
    return env


def run_one(
    overrides: list[str],
    out_root: Path,
    timeout: float,
    cache_dir: Path,
    cache: str,
    code: tuple[str, Path] | None = None,
) -> dict:
    """One `python -m quadnav_jax.train` process on `cache_dir` (on the exported revision `code`
    = (name, folder) if given, else this checkout); its row of timings and results."""
    run_dir = out_root / f"run{len(list(out_root.glob('run*')))}"
    command = [
        sys.executable,
        "-m",
        "quadnav_jax.train",
        *overrides,
        f"run_dir={run_dir}",
        "target_success=0.99",
        "progress_bar=false",
        f"compilation_cache_dir={cache_dir}",
    ]
    # `python -m` puts its working directory ahead of PYTHONPATH, so the revision's run starts in
    # the revision's folder: from this checkout it would import this checkout's package.
    env = None if code is None else revision_env(code[1])
    cwd = None if code is None else code[1]
    started = time.time()
    proc = subprocess.run(
        command, capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd
    )
    wall = time.time() - started
    row = dict(
        overrides=" ".join(overrides),
        cache=cache,
        code="checkout" if code is None else code[0],
        returncode=proc.returncode,
        process_wall_s=wall,
    )
    summary_path = run_dir / "summary.json"
    if proc.returncode != 0 or not summary_path.exists():
        row["error"] = (proc.stdout + proc.stderr)[-2000:]
        return row
    summary = json.loads(summary_path.read_text())
    agent = summary["final_eval"]["controllers"]["agent"]
    pid = {
        k: summary["final_eval"]["controllers"].get(k, {}).get("battery_used_mean")
        for k in ("pid1", "pid2")
    }
    row.update(
        time_to_solve_s=summary.get("time_to_solve_s"),
        status=summary["status"],
        transitions=summary["transitions"],
        env_steps_per_s=summary["env_steps_per_s"],
        updates_per_s=summary["updates_per_s"],
        final_success=agent["success_rate"],
        final_battery=agent["battery_used_mean"],
        battery_ratio_to_straight_line=agent.get("battery_ratio_to_reference"),
        pid1_battery=pid["pid1"],
        pid2_battery=pid["pid2"],
        **{name: summary.get(name) for name in BREAKDOWN},
        compile_work_s=summary.get("compile_work_s"),
    )
    return row


def run_configuration(
    args: argparse.Namespace,
    parser: argparse.ArgumentParser,
    out_root: Path,
    index: int,
    spec: str,
    code: tuple[str, Path] | None,
    repeat: int,
) -> list[dict]:
    """The cold (and warm) rows of configuration `spec` on `code`, repeat `repeat`."""
    # Empty at first: the cold run compiles everything (one cache per spec, code and repeat).
    name = f"xla_cache{index}" + ("" if code is None else f"_{code[0]}")
    cache_dir = out_root / (name + (f"_r{repeat}" if repeat else ""))
    if args.warm_only and not cache_dir.is_dir():
        parser.error(f"--warm-only: {cache_dir} does not exist; run the cold runs with this --out")
    rows = []
    for cache in ("warm",) if args.warm_only else ("cold", "warm") if args.warm else ("cold",):
        row = run_one(shlex.split(spec), out_root, args.timeout, cache_dir, cache, code)
        rows.append(dict(row, repeat=repeat))
        print(json.dumps(rows[-1]), flush=True)
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    """Run every configuration (cold, and warm with --warm); print the tables, write the rows."""
    parser = record.benchmark_parser(__doc__)
    parser.add_argument(
        "--runs", nargs="+", default=[""], help="one quoted override string per run"
    )
    parser.add_argument("--out", default="", help="folder for the runs (default: a temp dir)")
    parser.add_argument("--timeout", type=float, default=900)
    parser.add_argument(
        "--warm",
        action="store_true",
        help="run every configuration again on the compilation cache its cold run filled",
    )
    parser.add_argument(
        "--warm-only",
        action="store_true",
        help="only the warm runs, on the caches an earlier call with the same --out and "
        "--runs filled (a later call on the same machine)",
    )
    parser.add_argument(
        "--baseline-commit",
        default="",
        help="also run every configuration on this git revision's code (the reference)",
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=1,
        help="run everything this many times (fresh caches); the side-by-side table shows medians",
    )
    parser.add_argument(
        "--l2f",
        action="store_true",
        help="time L2F's simulator step (the l2f package) in the same call, if installed",
    )
    parser.add_argument(
        "--l2f-training",
        default="",
        metavar="SRC",
        help="build L2F's TD3 training from this learning-to-fly checkout and run it once per "
        "repeat (benchmarks/l2f_training.py)",
    )
    parser.add_argument(
        "--l2f-mkl",
        default="",
        metavar="PREFIX",
        help="with --l2f-training: MKL's prefix (include/, lib/) for RLtools' matrix products",
    )
    record.add_merge_option(parser)
    args, argv = record.parse_benchmark_args(parser, argv)
    if args.l2f_mkl and not args.l2f_training:
        parser.error("--l2f-mkl needs --l2f-training")
    import jax  # after configure_xla (and only to name the devices: the runs are subprocesses)

    out_root = Path(args.out or tempfile.mkdtemp(prefix="time_to_solve_")).resolve()
    out_root.mkdir(parents=True, exist_ok=True)
    print(f"jax {jax.__version__}, devices {jax.devices()}, {time.strftime('%Y-%m-%d %H:%M')}")
    codes = [None]
    if args.baseline_commit:
        codes.append(export_revision(args.baseline_commit, out_root))
    l2f_built = None
    if args.l2f_training:
        # Built before the runs (a failed build ends the call at once); its compile is in the row.
        l2f_built = l2f_training.build(
            Path(args.l2f_training), out_root / "l2f", Path(args.l2f_mkl) if args.l2f_mkl else None
        )
    rows = []
    for repeat in range(args.repeats):
        for index, spec in enumerate(args.runs):
            for code in codes:
                rows.extend(run_configuration(args, parser, out_root, index, spec, code, repeat))
        if l2f_built is not None:
            (l2f_row,) = l2f_training.measure(Path(args.l2f_training), out_root, built=l2f_built)
            rows.append(dict(l2f_row, repeat=repeat))
            print(json.dumps(rows[-1]), flush=True)
    if args.l2f:
        # Start-up time of this script: the simulator's bindings load only when asked for.
        from benchmarks.l2f_step_rate import measure_l2f

        rows.append(measure_l2f())
        print(json.dumps(rows[-1]), flush=True)

    print(
        "\nrun | cache | solve s | wall s "
        "| startup + setup + 1st iteration + evals + checkpoints + training s "
        "| transitions | env steps/s | updates/s | success | battery | /straight | pid1 | pid2"
    )
    runs = [r for r in rows if "cache" in r]
    for r in runs:
        if "error" in r:
            print(f"{_label(r)} | {r['cache']} | FAILED rc={r['returncode']}")
            continue
        fmt = lambda v, d=1: "-" if v is None else f"{v:.{d}f}"  # noqa: E731
        parts = " + ".join(fmt(r.get(name)) for name in BREAKDOWN)
        print(
            f"{_label(r)} | {r['cache']} | {fmt(r['time_to_solve_s'])} | "
            f"{fmt(r['process_wall_s'])} | {parts} | {r['transitions']} | "
            f"{fmt(r['env_steps_per_s'], 0)} | {fmt(r['updates_per_s'], 0)} | "
            f"{fmt(r['final_success'], 2)} | "
            f"{fmt(r['final_battery'])} | {fmt(r['battery_ratio_to_straight_line'], 3)} | "
            f"{fmt(r['pid1_battery'])} | {fmt(r['pid2_battery'])}"
        )
    print(
        "\nrun | cache | compile work, summed over threads: "
        "tracing + lowering + XLA compile + cache loads s"
    )
    for r in runs:
        work = r.get("compile_work_s") or {}
        if work:
            print(
                f"{_label(r)} | {r['cache']} | "
                + " + ".join(
                    f"{work.get(k, 0.0):.1f}"
                    for k in ("tracing_s", "lowering_s", "xla_compile_s", "cache_load_s")
                )
            )
    print_side_by_side(rows)
    command = record.command_line(SCRIPT, argv)
    rows = [dict(r, command=command) for r in rows]
    notes = None
    if args.merge:
        rows, notes = record.merge_with_todays_file(SCRIPT, rows, args.results_dir, row_key)
    record.write_rows(SCRIPT, rows, argv, root=args.results_dir, notes=notes)
    return rows


def row_key(row: dict) -> tuple:
    """What a rerun replaces in --merge: a run of the same overrides, cache, code and repeat,
    or the L2F measurement (its `reference`)."""
    return tuple(row.get(name) for name in ("overrides", "cache", "code", "repeat", "reference"))


def _label(row: dict) -> str:
    """A run's configuration, and the revision it ran on where that is not this checkout."""
    name = row["overrides"] or "(defaults)"
    return name if row["code"] == "checkout" else f"{name} @ {row['code']}"


def _median(values: list[float]) -> float | None:
    """The upper median (a value that was measured), None for no values."""
    return statistics.median_high(values) if values else None


def print_side_by_side(rows: list[dict]) -> None:
    """Our time to solve beside the baseline revision's (same configuration and cache; medians
    over the repeats), the L2F step rate measured in this call and the quoted L2F training time."""
    groups: dict[tuple[str, str, str], list[dict]] = {}
    for r in rows:
        if "cache" in r:
            groups.setdefault((r["overrides"], r["cache"], r["code"]), []).append(r)

    def summary(runs: list[dict]) -> tuple[str, float | None]:
        """'median solve s (median wall s), solved n/N' and the median solve time."""
        if not runs:
            return "-", None
        solved = [r["time_to_solve_s"] for r in runs if r.get("time_to_solve_s") is not None]
        wall = _median([r["process_wall_s"] for r in runs])
        median = _median(solved)
        text = f"{median:.1f} ({wall:.1f})" if median is not None else f"not solved ({wall:.1f})"
        return f"{text}, solved {len(solved)}/{len(runs)}", median

    trainings = l2f_training.training_rows(rows)
    l2f = l2f_training.median_training_s(trainings)
    print(
        "\nside by side (medians) | cache | ours: solve s (wall s) | baseline: solve s (wall s) "
        "| ours/baseline | ours/L2F training"
    )
    for (overrides, cache, code), runs in groups.items():
        if code != "checkout":
            continue
        base = next(
            (
                v
                for (o, c, k), v in groups.items()
                if (o, c) == (overrides, cache) and k != "checkout"
            ),
            [],
        )
        (ours_text, ours), (base_text, theirs) = summary(runs), summary(base)
        ratio = f"{ours / theirs:.2f}" if ours and theirs else "-"
        to_l2f = f"{ours / l2f:.2f}" if ours and l2f else "-"
        label = (overrides or "(defaults)") + (f" (baseline {base[0]['code']})" if base else "")
        print(f"{label} | {cache} | {ours_text} | {base_text} | {ratio} | {to_l2f}")
    for r in rows:
        if r.get("reference") == "l2f":
            print(
                f"L2F simulator, measured now: {r['steps_per_s']:,.0f} steps/s "
                f"({r['envs']} envs, one Python call per step)"
                if "steps_per_s" in r
                else f"L2F simulator: not timed ({r.get('error')})"
            )
    if trainings:
        times = ", ".join(f"{r['training_s']:.1f}" for r in trainings)
        print(
            f"L2F TD3 training (300k steps, {trainings[0]['backend']}), measured in this call: "
            f"{times} s; median {l2f:.1f} s (its compile {trainings[0]['compile_s']:.1f} s, "
            "not counted)"
        )
    else:
        print(f"external reference (quoted): {L2F_TRAINING}")


if __name__ == "__main__":
    main()
