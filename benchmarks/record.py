"""Where a benchmark's figures go: `results/benchmarks/<script>/<date>_<device>.json`.

Every script in `benchmarks/` starts its `main()` with

    parser = record.benchmark_parser(__doc__)  # configure_xla(), then the script's parser
    parser.add_argument(...)  # the script's own options
    args, argv = record.parse_benchmark_args(parser, argv)  # adds --results-dir, parses

and ends it with

    record.write_rows("env_throughput", rows, argv, root=args.results_dir)

where `rows` is a list of JSON-able dicts (the figures; nested dicts and lists are fine, NaN and
infinities become null), `argv` the script's arguments (`sys.argv[1:]` when `main` was given
none) and `root` what `--results-dir` parsed (default results/benchmarks of this checkout).
The file is one JSON object:

    machine     {"cpu": CPU model, "cores": cores this process may use,
                 "accelerator": card name or null, "accelerator_count": cards}
    jax, jaxlib versions;  date: UTC, ISO 8601;  git_commit: short hash, "-dirty" if tracked files
                changed
    command     "python -m benchmarks.<script> <argv>", as it can be rerun from the repository root
    xla_flags   XLA_FLAGS as the run saw it (after `configure_xla()`)
    rows        the figures;  notes (optional): one line of context (a peer's version, ...)

`<date>` is the UTC day (YYYYMMDD) and `<device>` a slug of the card (`nvidia-h100`) or of the
CPU's vendor and cores (`cpu-intel-2core`, `cpu-amd-2core`): a second run on the same day and
device replaces that day's file, so the folder keeps one file per day and machine. A benchmark
split over several calls (one device call has a time limit) takes `--merge` (`add_merge_option`)
and passes its rows through `merge_with_todays_file` before write_rows: the earlier calls' rows
that this call does not rerun stay in the file, each with the `command` of its call. `python -m benchmarks.tables` turns the
latest file per device into BENCHMARKS.md's tables.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import json
import math
import os
import platform
import re
import shlex
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from quadnav_jax.runtime import configure_xla

REPOSITORY = Path(__file__).resolve().parents[1]
RESULTS_ROOT = REPOSITORY / "results" / "benchmarks"


def add_results_option(parser: argparse.ArgumentParser) -> None:
    """`--results-dir`: the root write_rows writes under (default: results/benchmarks)."""
    parser.add_argument(
        "--results-dir",
        default=str(RESULTS_ROOT),
        help="root of the JSON results, <root>/<script>/<date>_<device>.json "
        "(default: results/benchmarks of this checkout)",
    )


def add_merge_option(parser: argparse.ArgumentParser) -> None:
    """`--merge`: keep the rows of today's file that this call does not rerun (merge_with_todays_file)."""
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the rows of today's file for this device that this call does not rerun "
        "(one benchmark split over several calls)",
    )


def benchmark_parser(
    doc: str, *, first_line_only: bool = False, prog: str | None = None
) -> argparse.ArgumentParser:
    """Apply `configure_xla()` (before JAX's backend starts, which reads XLA_FLAGS) and return a
    benchmark's parser, described by its docstring `doc` as written (or by its first line)."""
    configure_xla()
    if first_line_only:
        return argparse.ArgumentParser(prog=prog, description=doc.split("\n")[0])
    return argparse.ArgumentParser(
        prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter
    )


def parse_benchmark_args(
    parser: argparse.ArgumentParser, argv: Sequence[str] | None
) -> tuple[argparse.Namespace, list[str]]:
    """Add `--results-dir` (last, so --help lists it after the script's options) and parse `argv`
    (None: sys.argv[1:]); returns the options and the argv parsed, write_rows' command line."""
    argv = list(sys.argv[1:] if argv is None else argv)
    add_results_option(parser)
    return parser.parse_args(argv), argv


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo on Linux, else what `platform` knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def machine() -> dict:
    """CPU model and cores, and the accelerator JAX runs on (None on a CPU-only run)."""
    import jax  # here, not at import: tables.py and its test read results without starting JAX

    devices = jax.devices()
    card = devices[0].device_kind if devices[0].platform != "cpu" else None
    return dict(
        cpu=cpu_model(),
        cores=usable_cores(),
        accelerator=card,
        accelerator_count=len(devices) if card else 0,
    )


# Vendors a CPU slug names. Two CPUs of one core count but another vendor differ 2-4x in speed
# and in the last bits of XLA's CPU code, so their figures must not share a day's file.
CPU_VENDORS = ("intel", "amd", "apple", "ampere", "arm")


def device_slug(info: dict) -> str:
    """'NVIDIA H100 80GB HBM3' -> 'nvidia-h100' (memory size and type dropped); a CPU: its
    vendor and cores, 'Intel(R) Xeon(R) Processor' on 2 cores -> 'cpu-intel-2core'
    ('cpu-2core' where the model names no vendor of CPU_VENDORS)."""
    if not info.get("accelerator"):
        model = info.get("cpu", "").lower()
        vendor = next((v for v in CPU_VENDORS if re.search(rf"\b{v}\b", model)), None)
        return "-".join(["cpu", *([vendor] if vendor else []), f"{info['cores']}core"])
    slug = re.sub(r"[^a-z0-9]+", "-", info["accelerator"].lower()).strip("-")
    return re.split(r"-\d+gb\b", slug)[0]


def git_commit() -> str:
    """Short hash of HEAD, '-dirty' if tracked files differ from it; 'unknown' outside git."""
    try:

        def run(*args: str) -> str:
            return subprocess.run(
                ["git", *args], cwd=REPOSITORY, capture_output=True, text=True, check=True
            ).stdout.strip()

        commit = run("rev-parse", "--short", "HEAD")
        return commit + ("-dirty" if run("status", "--porcelain", "--untracked-files=no") else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def json_safe(value: Any) -> Any:
    """A copy of `value` that strict JSON accepts: NaN/inf -> None, numpy scalars and tuples
    -> Python numbers and lists, other objects -> their str."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item) and getattr(value, "shape", None) == ():
        value = value.item()  # a numpy or JAX scalar
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return str(value)


def command_line(script: str, argv: Sequence[str]) -> str:
    """The call `python -m benchmarks.<script> <argv>`, as it can be rerun from the repository root."""
    return shlex.join(["python", "-m", f"benchmarks.{script}", *argv])


def results_path(script: str, root: str | Path, info: dict, day: datetime.datetime) -> Path:
    """`<root>/<script>/<YYYYMMDD>_<device>.json`: the file of `day` (UTC) on machine `info`."""
    return Path(root) / script / f"{day:%Y%m%d}_{device_slug(info)}.json"


def merge_with_todays_file(
    script: str,
    rows: list[dict],
    root: str | Path,
    row_key: Callable[[dict], tuple],
) -> tuple[list[dict], str | None]:
    """`rows` after the rows of today's file of `script` for this device (the one write_rows
    would replace) whose `row_key` none of `rows` has, and a note saying that the file holds
    several calls' rows (None when it holds this call's only; the earlier note when every
    earlier row is rerun). Each row should carry its call's `command` (command_line)."""
    path = results_path(script, root, machine(), datetime.datetime.now(datetime.UTC))
    if not path.is_file():
        return rows, None
    earlier = json.loads(path.read_text())
    replaced = {row_key(r) for r in rows}
    kept = [r for r in earlier["rows"] if row_key(r) not in replaced]
    if not kept:
        return rows, earlier.get("notes")
    calls = len({r.get("command") for r in kept + rows})
    return (
        kept + rows,
        f"Rows of {calls} calls on this day and device; each row's `command` is its call",
    )


def write_rows(
    script: str,
    rows: Sequence[dict],
    argv: Sequence[str] | None,
    *,
    root: str | Path = RESULTS_ROOT,
    notes: str | None = None,
) -> Path:
    """Write `rows` with the run's machine, versions, date, commit and command to
    `<root>/<script>/<YYYYMMDD>_<device>.json` (replacing that day's file); returns its path.
    `argv` is the script's command line; None (a main called without one) means sys.argv[1:]."""
    argv = sys.argv[1:] if argv is None else argv
    now = datetime.datetime.now(datetime.UTC)
    info = machine()
    record = dict(
        machine=info,
        jax=_version("jax"),
        jaxlib=_version("jaxlib"),
        date=now.isoformat(timespec="seconds"),
        git_commit=git_commit(),
        command=command_line(script, argv),
        xla_flags=os.environ.get("XLA_FLAGS", ""),
        rows=json_safe(list(rows)),
    )
    if notes:
        record["notes"] = notes
    path = results_path(script, root, info, now)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
    print(f"rows written to {path}")
    return path
