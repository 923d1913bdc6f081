"""benchmarks/seed_reliability's figures from hand-made test episodes, and its experiment list."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest
from markdown_tables import table_dicts

from benchmarks.seed_reliability import (
    actor_figures,
    default_experiments,
    evaluations_lost_after_solving,
)
from benchmarks.seed_reliability_table import render_seed_reliability
from quadnav_jax.config import RunConfig

GOALS = [[-10.0, 10.0, 3.0], [5.0, -10.0, 2.0], [10.0, 10.0, 2.5]]


def test_per_seed_and_per_goal_success():
    """Seed 0 reaches goals 0 and 1, never goal 2; seed 1 reaches everything: the numbers are
    the episode counts worked out by hand."""
    goal_index = np.asarray([[0, 0, 1, 2, 2, 1], [2, 1, 0, 0, 1, 2]])
    success = np.asarray([[1, 1, 1, 0, 0, 0], [1, 1, 1, 1, 1, 1]], float)
    battery = np.asarray([[140.0, 142.0, 150.0, 9.0, 9.0, 9.0], [130.0] * 6])
    episodes = dict(
        success=success,
        battery_used=battery,
        goal=np.asarray(GOALS)[goal_index] + 0.01,  # goals as the env draws them: float32-near
    )
    config = RunConfig(solved_success=0.95)
    figures = actor_figures(config, episodes, [4, 5], GOALS)
    assert figures["success_per_seed"] == [0.5, 1.0]
    assert figures["seeds_solved"] == 1
    assert figures["success_mean"] == pytest.approx(0.75)
    assert figures["battery_per_seed"] == pytest.approx([144.0, 130.0])  # successes only
    assert figures["battery_solved_mean"] == pytest.approx(130.0)
    assert figures["success_per_goal"] == [[1.0, 0.5, 0.0], [1.0, 1.0, 1.0]]
    assert figures["goals_never_reached"] == {"4": ["[10, 10, 2.5]"], "5": []}
    assert "success_per_goal" not in actor_figures(config, episodes, [4, 5], None)


def test_default_experiments_are_every_config_but_energy():
    folder = resources.files("quadnav_jax") / "experiments" / "experiment"
    names = {e.name.removesuffix(".yaml") for e in folder.iterdir() if e.name.endswith(".yaml")}
    expected = {n for n in names if not n.startswith("energy_")}
    assert set(default_experiments()) == expected and len(default_experiments()) == len(expected)
    assert default_experiments()[:5] == [
        "goalA",
        "goalB",
        "goalA_nobattery",
        "multigoal4",
        "anygoal",
    ]


def test_merge_keeps_the_rows_a_later_call_does_not_rerun(tmp_path):
    """Two calls on one day and device end in one file: the second call's rows replace the
    first's of the same experiment, overrides and seeds, and the others stay."""
    from benchmarks import record
    from benchmarks.seed_reliability import row_key

    def merge_with_todays_file(rows: list[dict], root) -> tuple[list[dict], str | None]:
        return record.merge_with_todays_file("seed_reliability", rows, root, row_key)

    def row(experiment: str, overrides: str, command: str) -> dict:
        return dict(experiment=experiment, overrides=overrides, seeds=[0, 1], command=command)

    first = [row("goalA", "", "call 1"), row("goalB", "", "call 1")]
    record.write_rows("seed_reliability", first, [], root=tmp_path)
    second = [row("goalB", "", "call 2"), row("anygoal", "", "call 2")]
    merged, notes = merge_with_todays_file(second, tmp_path)
    assert [(r["experiment"], r["command"]) for r in merged] == [
        ("goalA", "call 1"),
        ("goalB", "call 2"),
        ("anygoal", "call 2"),
    ]
    assert notes.startswith("Rows of 2 calls")
    assert merge_with_todays_file(second, tmp_path / "empty") == (second, None)


def test_evaluations_lost_after_solving_counts_each_later_miss():
    """By hand: seed 0 solves at the 2nd evaluation and falls below at the 3rd and 5th (2);
    seed 1 never solves (0); seed 2 solves at the last (0); seed 3 holds from the 1st (0).
    0.989 is below 0.99: the count uses the same threshold as the first solve."""
    curve = np.asarray(
        [
            [0.0, 1.0, 0.0, 1.0, 0.989, 1.0],
            [0.0, 0.5, 0.9, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.99],
            [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
        ]
    )
    assert evaluations_lost_after_solving(curve, 0.99) == [2, 0, 0, 0]


def _lost_column(row: dict) -> str:
    """The cell of the evaluations-lost column in the rendered table of one row."""
    [cells] = table_dicts(render_seed_reliability([row])[0])
    return cells["seed: periodic evaluations lost after its first solve"]


def test_the_table_names_the_seeds_that_lost_a_solved_evaluation():
    row = dict(
        experiment="goalA",
        overrides="",
        num_seeds=3,
        seeds=[4, 5, 6],
        evaluations_lost_after_solving=[0, 3, 1],
    )
    assert _lost_column(row) == "5: 3, 6: 1"
    assert _lost_column(dict(row, evaluations_lost_after_solving=[0, 0, 0])) == "none"
    older = {k: v for k, v in row.items() if k != "evaluations_lost_after_solving"}
    assert _lost_column(older) == "-"
