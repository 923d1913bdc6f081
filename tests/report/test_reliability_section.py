"""RESULTS.md's seed-reliability section: which rows count as an experiment's current defaults,
the numbers computed from the per-seed lists (against numpy and against benchmarks.tables on the
same file), the splice, and RESULTS.md up to date with the committed JSON."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from markdown_tables import table_rows

from benchmarks import tables
from benchmarks.seed_reliability import actor_figures
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import ReportConfig
from quadnav_jax.report import build_report
from quadnav_jax.report.__main__ import main as report_main
from quadnav_jax.report.energy_markdown import BEGIN as ENERGY_BEGIN
from quadnav_jax.report.reliability import recorded_config, select_rows
from quadnav_jax.report.reliability_markdown import (
    BEGIN,
    END,
    reliability_section,
    section_in,
)

REPOSITORY = Path(__file__).resolve().parents[2]
# Goal A on the rigid grid: 100 episodes x 40 control steps (10 m at 1 m/s, 0.25 s steps) =
# 4000 transitions, round(4000 / (64 envs x 4 steps)) = 16 iterations per evaluation; goal A's
# budget ceil(300000 / 256) = 1172 iterations holds 73 of them: 73 x 16 x 256; goalA_sparse's
# ceil(200000 / 256) = 782 holds 48: 48 x 16 x 256. The grid of 400 episodes before rigid had its
# own: round(16000 / 256) = 62 iterations, 18 of them in goal A's budget: 18 x 62 x 256.
LAST_EVALUATION = {"goalA": 299_008, "goalA_sparse": 196_608}
OLD_GRID_LAST_EVALUATION = 285_696
# Per seed: 100, 99, 98, 0 and 100 of 100 test episodes reached (best actor); battery 140 + seed
# on every successful episode, 9 on the failed ones (not counted).
BEST_REACHED = [100, 99, 98, 0, 100]
FINAL_REACHED = [100, 50, 98, 0, 100]


def _episodes(reached: list[int], episodes: int = 100) -> dict:
    success = np.zeros((len(reached), episodes))
    for seed, count in enumerate(reached):
        success[seed, :count] = 1.0
    battery = np.where(success > 0, 140.0 + np.arange(len(reached))[:, None], 9.0)
    return dict(success=success, battery_used=battery)


def benchmark_row(overrides: str, seeds=range(5), experiment="goalA", **changes) -> dict:
    """A row as benchmarks/seed_reliability.py writes it, its figures by its own actor_figures
    (up to 5 seeds: the first len(seeds) of BEST_REACHED and FINAL_REACHED)."""
    config = compose_run_config([f"experiment={experiment}", "env.physics=rigid"])
    seeds = list(seeds)
    best = actor_figures(config, _episodes(BEST_REACHED[: len(seeds)]), seeds, None)
    final = actor_figures(config, _episodes(FINAL_REACHED[: len(seeds)]), seeds, None)
    row = dict(
        overrides=overrides,
        physics="rigid",
        experiment=experiment,
        seeds=seeds,
        num_seeds=len(seeds),
        solved_success=config.solved_success,
        test_episodes=100,
        goals=None,
        **best,
        **{f"final_{key}": value for key, value in final.items()},
        total_transitions=LAST_EVALUATION.get(experiment, LAST_EVALUATION["goalA"]),
    )
    row.update(changes)
    return row


def write_file(folder: Path, name: str, rows: list[dict], accelerator: str | None = None) -> Path:
    """A `<day>_<device>.json` with the record fields benchmarks/record.py writes."""
    path = folder / "seed_reliability" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    day = name[:8]
    record = dict(
        machine=dict(
            cpu="test cpu",
            cores=2,
            accelerator=accelerator,
            accelerator_count=1 if accelerator else 0,
        ),
        jax="0",
        jaxlib="0",
        date=f"{day[:4]}-{day[4:6]}-{day[6:]}T12:00:00+00:00",
        git_commit="abc1234",
        command="python -m benchmarks.seed_reliability",
        xla_flags=None,
        rows=rows,
    )
    path.write_text(json.dumps(record))
    return path


def _bootstrap(values, resamples=10_000, seed=0) -> tuple[float, float, float]:
    """Percentile bootstrap of the mean, written out in numpy."""
    values = np.asarray(values, float)
    picks = np.random.default_rng(seed).integers(0, len(values), size=(resamples, len(values)))
    low, high = np.percentile(values[picks].mean(axis=1), [2.5, 97.5])
    return float(values.mean()), float(low), float(high)


def _cells(markdown: str, first_cell: str) -> list[list[str]]:
    """The cells of the table rows of `markdown` whose first cell is `first_cell`."""
    return [row for row in table_rows(markdown) if row[0] == first_cell]


def test_numbers_come_from_the_per_seed_lists(tmp_path):
    """Mean, solved count and battery worked out by hand, the interval by numpy; a row whose own
    summary says otherwise is shown with the numbers of its lists."""
    wrong = dict(success_mean=0.123, success_ci95=[0.1, 0.2], seeds_solved=0, final_seeds_solved=0)
    write_file(
        tmp_path,
        "20261216_cpu-2core.json",
        [benchmark_row("env.physics=rigid", seeds=range(5, 10), git_commit="abc1234", **wrong)],
    )
    [row] = _cells(reliability_section(tmp_path / "seed_reliability"), "goalA")
    assert row[-1] == "`env.physics=rigid`; code of `abc1234`"
    best = [1.0, 0.99, 0.98, 0.0, 1.0]
    mean, low, high = _bootstrap(best)
    assert mean == pytest.approx(0.794)
    assert row[3] == "5-9 (x 100 episodes)"
    assert row[4] == "3/5"  # 1.0, 0.99 and 1.0 at or above solved_success 0.99; 0.98 is not
    assert row[5] == f"{100 * mean:.0f}% [{100 * low:.0f}%, {100 * high:.0f}%]"
    assert row[6] == "2/5"  # final: 1.0, 0.5, 0.98, 0.0, 1.0
    final_mean, final_low, final_high = _bootstrap([1.0, 0.5, 0.98, 0.0, 1.0])
    assert row[7] == f"{100 * final_mean:.0f}% [{100 * final_low:.0f}%, {100 * final_high:.0f}%]"
    # Battery of the seeds the best actor solved (seeds 5, 6 and 9 at 140, 141 and 144).
    battery, battery_low, battery_high = _bootstrap([140.0, 141.0, 144.0])
    assert battery == pytest.approx(425 / 3)
    assert row[8] == f"{battery:.1f} [{battery_low:.1f}, {battery_high:.1f}]"
    assert "12%" not in row[5] and "0/5" not in row[4]


def test_numbers_agree_with_benchmarks_tables(tmp_path):
    """The same file through benchmarks.tables (which prints the benchmark's own figures) and
    through the report: the same solved counts, success intervals and battery."""
    write_file(tmp_path, "20261216_cpu-2core.json", [benchmark_row("env.physics=rigid")])
    rendered = tables.render(tmp_path)
    [header] = _cells(rendered, "experiment")
    [row] = [row for row in _cells(rendered, "goalA") if row[1] == "`env.physics=rigid`"]
    theirs = dict(zip(header, row))  # by column name: the benchmark's table may gain columns
    [ours] = _cells(reliability_section(tmp_path / "seed_reliability"), "goalA")
    assert (ours[4], ours[6]) == (theirs["seeds solved, best"], theirs["seeds solved, final"])
    for mine, printed in (
        (ours[5], theirs["success over seeds, best [95% CI]"]),
        (ours[7], theirs["success over seeds, final [95% CI]"]),
    ):
        percents = [float(v) for v in re.findall(r"(\d+)%", mine)]
        fractions = [float(v) for v in re.findall(r"\d\.\d\d", printed)]
        assert len(percents) == len(fractions) == 3
        assert percents == [round(100 * f) for f in fractions]
    assert ours[8].split(" ")[0] == theirs["battery, solving seeds (best)"]


def test_only_the_current_defaults_are_shown(tmp_path):
    rows = [
        benchmark_row("env.physics=rigid", seeds=[0, 1, 2]),
        # Today's default restated (goal A observes the unit vector) beside a key that changes
        # no run.
        benchmark_row(
            "env.physics=rigid env.observation=direction compilation_cache_dir=", seeds=[3]
        ),
        benchmark_row("env.physics=rigid agent.tau=0.005", seeds=[4]),  # another learner
        benchmark_row("env.physics=rigid", seeds=[5], total_transitions=OLD_GRID_LAST_EVALUATION),
        benchmark_row("env.physics=rigid", seeds=[6], test_episodes=20),
        dict(benchmark_row("env.physics=rigid", seeds=[12]), superseded="reverted code"),
        benchmark_row("env.physics=rigid", seeds=[7], experiment="goalA_sparse"),
        benchmark_row("env.physics=rigid her_relabel_prob=0", seeds=[8], experiment="goalA_sparse"),
        benchmark_row(
            "env.physics=rigid her_relabel_prob=0.5", seeds=[9], experiment="goalA_sparse"
        ),
        dict(benchmark_row("env.physics=rigid"), experiment="no_such_experiment"),
        benchmark_row("env.physics=rigid agent.no_such_key=1", seeds=[10]),
        # A row without its per-seed successes: nothing to compute from.
        {
            "experiment": "goalA",
            "physics": "rigid",
            "overrides": "env.physics=rigid",
            "seeds": [11],
        },
    ]
    write_file(tmp_path, "20261216_cpu-2core.json", rows)
    selection = select_rows(tmp_path / "seed_reliability")
    shown = [(s.experiment, s.variant, s.row["seeds"]) for s in selection["shown"]]
    assert shown == [
        ("goalA", "defaults", [0, 1, 2]),
        ("goalA", "defaults", [3]),
        ("goalA_sparse", "defaults", [7]),
        ("goalA_sparse", "without HER", [8]),
    ]
    reasons = sorted((item.experiment, item.reason) for item in selection["left_out"])
    assert reasons == [
        ("goalA", "20 test episodes, today's 100"),
        (
            "goalA",
            "last evaluation at 285,696 transitions, today's 299,008 (another budget or "
            "evaluation grid)",
        ),
        ("goalA", "superseded: reverted code"),
    ]
    text = reliability_section(tmp_path / "seed_reliability")
    assert "| goalA_sparse, without HER (`her_relabel_prob=0`) |" in text
    assert (
        "No row at today's defaults yet: `goalB`, `goalA_nobattery`, `multigoal4` (`python" in text
    )


def test_a_recorded_config_shows_a_default_changed_since(tmp_path):
    """Rows that record their config: one of today's defaults is shown, even beside a key today's
    config no longer has; one whose overrides compose to today's defaults but that learned with
    another default (here the networks' widths and tau) is left out, named by those keys."""
    today = recorded_config(compose_run_config(["experiment=goalA", "env.physics=rigid"]))
    older = dict(today, **{"agent.actor_hidden_sizes": [128, 128], "agent.tau": 0.5})
    rows = [
        benchmark_row("env.physics=rigid", seeds=[0], config=today),
        benchmark_row("env.physics=rigid", seeds=[1], config=dict(today, removed_key=3)),
        benchmark_row("env.physics=rigid", seeds=[2], config=older),
    ]
    write_file(tmp_path, "20261216_cpu-2core.json", rows)
    selection = select_rows(tmp_path / "seed_reliability")
    assert [s.row["seeds"] for s in selection["shown"]] == [[0], [1]]
    [left_out] = selection["left_out"]
    widths = list(compose_run_config(["experiment=goalA"]).agent.actor_hidden_sizes)
    assert left_out.reason == (
        f"ran with agent.actor_hidden_sizes=[128, 128] (today {widths}), agent.tau=0.5 "
        f"(today {today['agent.tau']}): a default changed since"
    )


def test_a_recorded_config_from_before_the_best_actor_rule_ran_with_the_return(tmp_path):
    """best_actor_by came after rows recorded their config: a config without it kept the actor of
    the highest return, so on goal A, which now ranks by success and battery, it is left out."""
    today = recorded_config(compose_run_config(["experiment=goalA", "env.physics=rigid"]))
    assert today["best_actor_by"] == "success_battery"
    before = {key: value for key, value in today.items() if key != "best_actor_by"}
    rows = [
        benchmark_row("env.physics=rigid", seeds=[0], config=today),
        benchmark_row("env.physics=rigid", seeds=[1], config=before),
    ]
    write_file(tmp_path, "20261217_cpu-2core.json", rows)
    selection = select_rows(tmp_path / "seed_reliability")
    assert [s.row["seeds"] for s in selection["shown"]] == [[0]]
    [left_out] = selection["left_out"]
    assert left_out.reason == (
        "ran with best_actor_by=return (today success_battery): a default changed since"
    )


def test_newest_file_per_device(tmp_path):
    """Per experiment, device and variant the newest file holding a row; CPUs first."""
    write_file(
        tmp_path,
        "20261215_cpu-2core.json",
        [
            benchmark_row("env.physics=rigid", seeds=[0]),
            benchmark_row(
                "env.physics=rigid her_relabel_prob=0", seeds=[1], experiment="goalA_sparse"
            ),
        ],
    )
    write_file(tmp_path, "20261216_cpu-2core.json", [benchmark_row("env.physics=rigid", seeds=[2])])
    write_file(
        tmp_path,
        "20261214_nvidia-h100.json",
        [benchmark_row("env.physics=rigid", seeds=[3])],
        accelerator="NVIDIA H100 80GB HBM3",
    )
    shown = select_rows(tmp_path / "seed_reliability")["shown"]
    assert [(s.experiment, s.source.device, s.source.day, s.row["seeds"]) for s in shown] == [
        ("goalA", "cpu-2core", "2026-12-16", [2]),
        ("goalA", "nvidia-h100", "2026-12-14", [3]),
        ("goalA_sparse", "cpu-2core", "2026-12-15", [1]),
    ]
    text = reliability_section(tmp_path / "seed_reliability")
    assert "| goalA | NVIDIA H100 80GB HBM3, 2026-12-14 | rigid | 3 (x 100 episodes) |" in text


def test_goals_a_seed_never_reaches(tmp_path):
    """multigoal4: per seed and goal the success over that goal's episodes; a 0 is listed."""
    goals = ["[-10, 10, 3]", "[5, -10, 2]", "[10, 10, 2.5]", "[-10, -5, 4]"]
    row = benchmark_row(
        "env.physics=rigid",
        seeds=[0, 1],
        experiment="multigoal4",
        goals=goals,
        success_per_seed=[0.5, 1.0],
        success_per_goal=[[1.0, 0.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0]],
        final_success_per_seed=[0.75, 1.0],
        final_success_per_goal=[[1.0, 1.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0]],
        # 4 goals at 10 m: 40 steps, 16 iterations per evaluation; 300k transitions: 1172
        # iterations hold 73 of them: 73 x 16 x 256.
        total_transitions=299_008,
    )
    write_file(tmp_path, "20261216_cpu-2core.json", [row])
    text = reliability_section(tmp_path / "seed_reliability")
    assert (
        "- multigoal4 (CPU (test cpu), 2 cores, 2026-12-16), goals a seed never reaches (0% of its episodes "
        "to that goal). best actor: seed 0: [5, -10, 2] [-10, -5, 4]. final actor: seed 0: "
        "[-10, -5, 4]." in text
    )


def test_the_report_splices_the_section(tmp_path, capsys):
    write_file(tmp_path, "20261216_cpu-2core.json", [benchmark_row("env.physics=rigid")])
    folder = tmp_path / "seed_reliability"
    results_md = tmp_path / "RESULTS.md"
    results_md.write_text(f"# Results\n\nbefore\n\n{BEGIN}\nold section\n{END}\n\nafter\n")
    report_main([f"report.results_md={results_md}", f"report.reliability={folder}"])
    text = results_md.read_text()
    assert text.startswith("# Results\n\nbefore\n\n") and text.endswith(f"{END}\n\nafter\n")
    assert "old section" not in text and section_in(text) == reliability_section(folder).rstrip()
    assert "seed-reliability section" in capsys.readouterr().out
    with pytest.raises(FileNotFoundError, match="report.reliability="):
        report_main([f"report.results_md={results_md}", f"report.reliability={tmp_path / 'no'}"])
    # The whole report writes it beside the energy section.
    runs, fresh = tmp_path / "runs", tmp_path / "fresh.md"
    runs.mkdir()
    build_report(
        runs,
        tmp_path / "out",
        tmp_path / "no_extras",
        figures=False,
        results_md=fresh,
        reliability=folder,
    )
    spliced = fresh.read_text()
    assert ENERGY_BEGIN in spliced and section_in(spliced) == section_in(text)


def test_results_md_section_is_up_to_date(monkeypatch):
    """RESULTS.md's section is what the committed JSON gives: after new rows, run
    `python -m quadnav_jax.report report.results_md=RESULTS.md`."""
    monkeypatch.chdir(REPOSITORY)  # the section names the folder as the default option does
    text = (REPOSITORY / "RESULTS.md").read_text()
    expected = reliability_section(ReportConfig().reliability).rstrip()
    assert section_in(text) == expected, (
        "stale: run python -m quadnav_jax.report report.results_md=RESULTS.md"
    )
