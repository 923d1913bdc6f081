"""results.json and the whole report: every experiment (or 'not run'), the extras, provenance."""

from __future__ import annotations

import datetime
import os
import shlex
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from quadnav_jax.evaluation.io import save_json
from quadnav_jax.report.energy import ENERGY_FOLDER, summarize_energy_study
from quadnav_jax.report.energy_figures import make_energy_figures
from quadnav_jax.report.energy_markdown import energy_section, splice_section
from quadnav_jax.report.extras import read_lower_bound, read_pid_tuned
from quadnav_jax.report.figures import make_figures
from quadnav_jax.report.paper import EXPERIMENTS, PAPER
from quadnav_jax.report.reliability_markdown import splice_reliability_section
from quadnav_jax.report.runs import SeedRun, discover_runs
from quadnav_jax.report.stats import summarize_experiment
from quadnav_jax.report.tables import format_markdown, has_runs

TABLE_FILE = "results_table.md"


def _git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            cwd=Path(__file__).resolve().parent,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return (out.stdout.strip() or None) if out.returncode == 0 else None


def build_results(
    groups: Mapping[str, Sequence[SeedRun]],
    root: Path,
    extras_dir: Path,
    command: str,
    warnings: Sequence[str],
) -> dict[str, Any]:
    """results.json: every experiment (or 'not run'), the differentiable extras, provenance."""
    names = list(EXPERIMENTS) + sorted(n for n in groups if n not in EXPERIMENTS)
    experiments = {
        name: summarize_experiment(groups[name], root)
        if groups.get(name)
        else {"status": "not run"}
        for name in names
    }
    extras = {}
    for name in names:
        if name.startswith("goal") and len(name) == 5:  # goalA, goalB: the tools' file names
            extras[f"lower_bound_{name}"] = read_lower_bound(
                extras_dir / f"lower_bound_{name}.json"
            )
            extras[f"pid_tuned_{name}"] = read_pid_tuned(extras_dir / f"pid_tuned_{name}.json")
    return {
        "command": command,
        "created_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "git_commit": _git_commit(),
        "runs_dir": str(root),
        "paper": PAPER,
        "experiments": experiments,
        "extras": extras,
        "warnings": list(warnings),
        "figures": {},
    }


def build_report(
    runs_dir: str | Path,
    out: str | Path = "results",
    extras_dir: str | Path = "results",
    command: str | None = None,
    figures: bool = True,
    results_md: str | Path | None = None,
    reliability: str | Path | None = None,
) -> dict[str, Any]:
    """Build results.json, results_table.md and the figures of the runs under `runs_dir` (the
    energy section also into `results_md`'s marked block, where given, and the seed-reliability
    section of the rows in the folder `reliability`, where both are given). Without any training
    run, results_table.md would hold no row of ours: it is written (saying so, with the energy
    section) only where `results_md` is not given, and an earlier report's is removed."""
    root, out, extras_dir = Path(runs_dir), Path(out), Path(extras_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"report.runs={root}: no such folder")
    command = command or (
        "python -m quadnav_jax.report " + shlex.join([f"report.runs={root}", f"report.out={out}"])
    )
    groups, warnings = discover_runs(root)
    results = build_results(groups, root, extras_dir, command, warnings)
    out.mkdir(parents=True, exist_ok=True)
    if figures:
        make_figures(groups, out, command, results)
    # The energy study (docs/energy.md): its own folder of files, its own section.
    results["energy"] = summarize_energy_study(extras_dir / ENERGY_FOLDER)
    drawn = make_energy_figures(results["energy"], out, command, results) if figures else []
    save_json(out / "results.json", results)
    table = out / TABLE_FILE
    if has_runs(results) or not results_md:
        table.write_text(
            format_markdown(results) + "\n" + energy_section(results["energy"], "", drawn)
        )
    else:  # the energy section's home is results_md; an older table would contradict results.json
        table.unlink(missing_ok=True)
    if results_md:
        prefix = Path(os.path.relpath(out, Path(results_md).resolve().parent)).as_posix() + "/"
        splice_section(results_md, energy_section(results["energy"], prefix, drawn))
        if reliability:
            splice_reliability_section(results_md, reliability)
    return results
