"""BENCHMARKS.md's tables are what the committed JSON gives; write_rows writes the schema."""

from __future__ import annotations

import json
import math
import os
import re
import shlex
import subprocess

import jax

from benchmarks import record, tables

SCHEMA = {"machine", "jax", "jaxlib", "date", "git_commit", "command", "xla_flags", "rows"}


def _reject_constant(path, name):
    """json.loads hook for NaN / Infinity, which strict JSON does not have."""
    raise AssertionError(f"{path}: {name} is not JSON")


def test_benchmarks_md_is_generated_from_the_committed_json():
    document = tables.DOCUMENT.read_text()
    assert tables.rewrite(document) == document, "run: python -m benchmarks.tables"


def test_every_committed_result_has_the_schema_and_its_file_name():
    files = sorted(record.RESULTS_ROOT.glob("*/*.json"))
    assert files, "no committed results"
    for path in files:
        data = json.loads(
            path.read_text(), parse_constant=lambda name, path=path: _reject_constant(path, name)
        )
        assert SCHEMA <= data.keys(), path
        # Each folder is a script of benchmarks/ (rendered by its entry in RENDERERS, or plainly).
        assert (tables.DOCUMENT.parent / "benchmarks" / f"{path.parent.name}.py").is_file(), path
        day, device = path.stem.split("_", 1)
        assert data["date"][:10].replace("-", "") == day, path
        assert device == record.device_slug(data["machine"]), path
        assert isinstance(data["rows"], list) and data["rows"], path


def test_latest_file_per_device_wins(tmp_path):
    for name in ("20261201_cpu-2core.json", "20261203_cpu-2core.json", "20261202_nvidia-h100.json"):
        (tmp_path / name).write_text("{}")
    assert [p.name for p in tables.latest_per_device(tmp_path)] == [
        "20261203_cpu-2core.json",
        "20261202_nvidia-h100.json",
    ]


def test_device_slug():
    card = dict(cores=16, accelerator_count=1)
    assert record.device_slug(dict(card, accelerator="NVIDIA H100 80GB HBM3")) == "nvidia-h100"
    assert record.device_slug(dict(card, accelerator="NVIDIA H200")) == "nvidia-h200"
    assert record.device_slug(dict(cores=2, accelerator=None)) == "cpu-2core"
    # The CPU's vendor is part of the slug: an Intel and an AMD day must not share a file.
    cpu = dict(cores=2, accelerator=None)
    assert record.device_slug(dict(cpu, cpu="Intel(R) Xeon(R) Processor")) == "cpu-intel-2core"
    assert record.device_slug(dict(cpu, cpu="AMD EPYC 7B13 64-Core Processor")) == "cpu-amd-2core"
    assert record.device_slug(dict(cpu, cpu="x86_64 (model not recorded)")) == "cpu-2core"
    assert record.device_slug(dict(cpu, cores=4, cpu="AMD EPYC")) == "cpu-amd-4core"


def test_write_rows_writes_the_schema(tmp_path):
    rows = [dict(batch=64, rate=1.5e6, nested=dict(bad=float("nan"), inf=-math.inf), pair=(1, 2))]
    argv = ["--batch-sizes", "64", "--runs", "", "env.physics=rigid"]
    path = record.write_rows("example_script", rows, argv, root=tmp_path, notes="a note")

    text = path.read_text()
    data = json.loads(text, parse_constant=lambda name: _reject_constant(path, name))  # strict JSON
    assert "NaN" not in text and "Infinity" not in text
    assert path.parent == tmp_path / "example_script"
    day, device = path.stem.split("_", 1)
    assert re.fullmatch(r"\d{8}", day) and day == data["date"][:10].replace("-", "")
    assert data["date"].endswith("+00:00")  # UTC
    cores = len(os.sched_getaffinity(0))
    assert data["machine"]["cores"] == cores and data["machine"]["cpu"]
    if jax.devices()[0].platform == "cpu":
        assert data["machine"]["accelerator"] is None
        assert device == record.device_slug(data["machine"]) and device.endswith(f"-{cores}core")
    else:
        assert data["machine"]["accelerator"] == jax.devices()[0].device_kind
        assert device == record.device_slug(data["machine"]) and not device.startswith("cpu")
    assert data["jax"] == jax.__version__
    head = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"],
        cwd=record.REPOSITORY,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert data["git_commit"].removesuffix("-dirty") == head
    assert shlex.split(data["command"]) == ["python", "-m", "benchmarks.example_script", *argv]
    assert data["rows"] == [
        dict(batch=64, rate=1.5e6, nested=dict(bad=None, inf=None), pair=[1, 2])
    ]
    assert data["notes"] == "a note"

    # A second run on the same day and device replaces the file.
    again = record.write_rows("example_script", [dict(batch=128)], argv, root=tmp_path)
    assert again == path and json.loads(path.read_text())["rows"] == [dict(batch=128)]
    assert len(list(path.parent.iterdir())) == 1


def test_a_script_without_renderer_gets_a_plain_table(tmp_path):
    path = record.write_rows("new_script", [dict(batch=8, rate=2.5e6, ok=True)], [], root=tmp_path)
    text = tables.render(tmp_path)
    assert "### env_throughput\n\nNo results committed yet" in text
    section = text.split("### new_script", 1)[1]
    assert path.as_posix() in section and "`python -m benchmarks.new_script`" in section
    assert section.rstrip().endswith("|     8 | 2.5e+06 | True |")
