"""benchmarks/l2f_training.py and train_time_to_solve --l2f-training, on a stand-in for the
learning-to-fly checkout: a C++ program in its layout that checks the build's define, include
paths and MKL settings, and prints its training time as L2F's does. The real L2F training takes
about a minute and needs the checkout, so it runs in the benchmark, not here."""

from __future__ import annotations

import json
import shutil

import pytest
from markdown_tables import table_rows

from benchmarks import l2f_training, train_time_to_solve

STAND_IN = r"""
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include "learning_to_fly/marker.h"
#include "rl_tools/marker.h"
#ifndef LEARNING_TO_FLY_IN_SECONDS_BENCHMARK
#error "not the benchmark configuration"
#endif
int main() {
    const char* threads = std::getenv("MKL_NUM_THREADS");
    if (threads == nullptr || std::strcmp(threads, "1") != 0) return 3;
    std::printf("Step: 300000\nTraining took: %.2fs\n", L2F_MARKER + RL_TOOLS_MARKER);
    return 0;
}
"""


@pytest.fixture
def checkout(tmp_path):
    """A folder laid out as learning-to-fly with its rl_tools submodule; the 'training' prints
    1.25 s (1.0 from one header, 0.25 from the other)."""
    root = tmp_path / "learning_to_fly"
    (root / "src").mkdir(parents=True)
    (root / "src" / "training.cpp").write_text(STAND_IN)
    (root / "include" / "learning_to_fly").mkdir(parents=True)
    (root / "include" / "learning_to_fly" / "marker.h").write_text("#define L2F_MARKER 1.0\n")
    rl_tools = root / "external" / "rl_tools" / "include" / "rl_tools"
    rl_tools.mkdir(parents=True)
    (rl_tools / "marker.h").write_text("#define RL_TOOLS_MARKER 0.25\n")
    return root


needs_gxx = pytest.mark.skipif(shutil.which("g++") is None, reason="no g++ on this machine")


def test_build_refuses_a_folder_that_is_not_a_checkout(tmp_path, checkout):
    with pytest.raises(FileNotFoundError, match="not a learning-to-fly checkout"):
        l2f_training.build(tmp_path / "elsewhere", tmp_path / "out")
    shutil.rmtree(checkout / "external")
    with pytest.raises(FileNotFoundError, match="--recursive"):
        l2f_training.build(checkout, tmp_path / "out")


def test_build_refuses_a_prefix_without_mkl(tmp_path, checkout):
    with pytest.raises(FileNotFoundError, match="mkl.h"):
        l2f_training.build(checkout, tmp_path / "out", mkl=tmp_path)


@needs_gxx
def test_measure_builds_runs_and_reads_the_training_time(tmp_path, checkout):
    rows = l2f_training.measure(checkout, tmp_path / "out", repeats=2)
    assert [r["repeat"] for r in rows] == [0, 1]
    for row in rows:
        assert row["reference"] == "l2f_training" and row["backend"] == "generic"
        assert row["training_s"] == pytest.approx(1.25)
        assert row["compile_s"] > 0 and row["process_wall_s"] > 0
        assert "-O3" in row["flags"] and "binary" not in row


@needs_gxx
def test_a_failing_training_is_an_error_not_a_row(tmp_path, checkout):
    source = checkout / "src" / "training.cpp"
    source.write_text(source.read_text().replace("Training took", "Nothing timed"))
    with pytest.raises(RuntimeError, match="L2F training failed"):
        l2f_training.measure(checkout, tmp_path / "out")


def _solved_rows(args, parser, out_root, index, spec, code, repeat) -> list[dict]:
    """A cold row of a run that solved in 0.625 s (the keys the script's tables read)."""
    timings = dict.fromkeys(train_time_to_solve.BREAKDOWN, 0.1)
    return [
        dict(overrides=spec, cache="cold", code="checkout", returncode=0, process_wall_s=1.0)
        | dict(time_to_solve_s=0.625, status="solved", transitions=256, env_steps_per_s=1.0)
        | dict(updates_per_s=1.0, final_success=1.0, final_battery=136.0)
        | dict(battery_ratio_to_straight_line=1.0, pid1_battery=190.0, pid2_battery=178.0)
        | timings
        | dict(repeat=repeat)
    ]


@needs_gxx
def test_time_to_solve_runs_l2f_once_per_repeat_and_prints_the_ratio(
    tmp_path, checkout, monkeypatch, capsys
):
    monkeypatch.setattr(train_time_to_solve, "run_configuration", _solved_rows)
    results = tmp_path / "results"
    train_time_to_solve.main(
        ["--repeats", "2", "--runs", "env.physics=rigid", "--l2f-training", str(checkout)]
        + ["--out", str(tmp_path / "runs"), "--results-dir", str(results)]
    )
    (path,) = (results / "train_time_to_solve").glob("*.json")
    rows = json.loads(path.read_text())["rows"]
    # Interleaved: each repeat's runs, then that repeat's L2F training.
    assert [(r.get("reference"), r["repeat"]) for r in rows] == [
        (None, 0),
        ("l2f_training", 0),
        (None, 1),
        ("l2f_training", 1),
    ]
    printed = capsys.readouterr().out
    assert "env.physics=rigid | cold | 0.6 (1.0), solved 2/2 | - | - | 0.50" in printed
    assert "measured in this call: 1.2, 1.2 s; median 1.2 s" in printed
    assert "external reference (quoted)" not in printed


def test_mkl_without_the_training_is_refused(tmp_path):
    with pytest.raises(SystemExit):
        train_time_to_solve.main(["--l2f-mkl", str(tmp_path), "--out", str(tmp_path)])


def test_the_table_puts_our_median_time_beside_l2f_median_training():
    from benchmarks.renderers import RENDERERS

    ours = [_solved_rows(None, None, None, 0, "env.physics=rigid", None, i)[0] for i in range(3)]
    for row, seconds in zip(ours, (30.0, 20.0, 26.0), strict=True):
        row["time_to_solve_s"] = seconds
    ours.append(dict(ours[0], code="c75e072", time_to_solve_s=1.0))  # a baseline: not ours
    l2f = [
        dict(reference="l2f_training", repeat=i, training_s=t, process_wall_s=t, compile_s=8.0)
        | dict(backend="mkl", l2f_commit="d07592d5", rl_tools_commit="3a612e29")
        for i, t in enumerate((50.0, 60.0, 52.0))
    ]
    blocks = RENDERERS["train_time_to_solve"](ours + l2f)
    assert blocks[-1] == (
        "Median time to solve (cold) / L2F's median training (52.0 s): "
        "`env.physics=rigid` 26.0 s, 0.50."
    )
    l2f_table = table_rows(blocks[-2])[1:]  # below the header
    assert [row[1] for row in l2f_table] == ["50.0", "60.0", "52.0"]
    assert "l2f_training" not in blocks[0]  # not a row of our runs' table
