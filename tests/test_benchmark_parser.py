"""benchmarks/record.py's argument preamble: configure_xla first, --results-dir last, argv kept."""

from __future__ import annotations

import importlib.metadata
import os
import sys
from pathlib import Path

from benchmarks import record
from quadnav_jax.runtime import CPU_FUSION_FLAG

DOC = """First line of a benchmark.

    python -m benchmarks.example --size 8      (an indented command, kept as written)
"""


def test_parser_applies_the_xla_flag_before_anything_parses(monkeypatch):
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    record.benchmark_parser(DOC)
    # The fusion flag is added on jaxlib 0.10.x only (runtime.configure_xla's rule).
    on_010 = importlib.metadata.version("jaxlib").startswith("0.10.")
    assert (CPU_FUSION_FLAG in os.environ.get("XLA_FLAGS", "")) == on_010


def test_help_keeps_the_docstring_and_lists_results_dir_after_the_scripts_options(monkeypatch):
    monkeypatch.setattr(sys, "argv", ["example.py", "--size", "8"])
    parser = record.benchmark_parser(DOC)
    parser.add_argument("--size", type=int, default=1)
    args, argv = record.parse_benchmark_args(parser, None)
    assert (args.size, argv, Path(args.results_dir)) == (8, ["--size", "8"], record.RESULTS_ROOT)
    text = parser.format_help()
    assert DOC.splitlines()[2] in text.splitlines()  # the raw formatter did not rewrap it
    assert text.index("--size") < text.index("--results-dir")


def test_first_line_only_describes_with_the_summary():
    parser = record.benchmark_parser(DOC, first_line_only=True, prog="python -m x")
    assert (parser.description, parser.prog) == ("First line of a benchmark.", "python -m x")
    args, argv = record.parse_benchmark_args(parser, ("--results-dir", "/tmp/r"))
    assert (args.results_dir, argv) == ("/tmp/r", ["--results-dir", "/tmp/r"])


def test_no_benchmark_builds_its_own_parser():
    # tables.py is the one script that is no benchmark (it renders BENCHMARKS.md, starts no JAX).
    scripts = sorted((record.REPOSITORY / "benchmarks").glob("*.py"))
    own = [
        path.name
        for path in scripts
        if "argparse.ArgumentParser(" in path.read_text()
        and path.name not in {"record.py", "tables.py"}
    ]
    assert scripts and own == []
