"""train_time_to_solve --merge: a second call the same day keeps the first call's rows it does
not rerun (the runs themselves are replaced by canned rows: the file is what is checked)."""

from __future__ import annotations

import json

import pytest

from benchmarks import train_time_to_solve


def _canned_rows(args, parser, out_root, index, spec, code, repeat) -> list[dict]:
    """One cold row per configuration, as run_one shapes a failed run (no training started)."""
    return [
        dict(overrides=spec, cache="cold", code="checkout", returncode=1, process_wall_s=0.0)
        | dict(error="canned", repeat=repeat)
    ]


def _call(tmp_path, *args: str) -> dict:
    """One call of main into tmp_path/results; the day's file it leaves."""
    results = tmp_path / "results"
    train_time_to_solve.main(
        [*args, "--out", str(tmp_path / "runs"), "--results-dir", str(results)]
    )
    (path,) = (results / "train_time_to_solve").glob("*.json")
    return json.loads(path.read_text())


@pytest.fixture
def canned(monkeypatch):
    monkeypatch.setattr(train_time_to_solve, "run_configuration", _canned_rows)


def test_merge_keeps_the_rows_the_second_call_does_not_rerun(tmp_path, canned):
    _call(tmp_path, "--runs", "env.physics=rigid", "seed=1")
    merged = _call(tmp_path, "--merge", "--runs", "seed=1", "seed=2")
    assert [r["overrides"] for r in merged["rows"]] == ["env.physics=rigid", "seed=1", "seed=2"]
    first, second = (r["command"] for r in merged["rows"][::2])
    assert "--merge" not in first and "--merge" in second
    assert merged["rows"][1]["command"] == second  # the rerun's row is the second call's
    assert merged["notes"].startswith("Rows of 2 calls")


def test_without_merge_the_second_call_replaces_the_file(tmp_path, canned):
    _call(tmp_path, "--runs", "env.physics=rigid")
    replaced = _call(tmp_path, "--runs", "seed=2")
    assert [r["overrides"] for r in replaced["rows"]] == ["seed=2"] and "notes" not in replaced
