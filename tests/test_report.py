"""`python -m quadnav_jax.report` on run folders written by real (tiny, rigid-physics) training runs.

One module-scoped pair of runs: a goalA_nobattery seed (the Python training loop) and two goalA
seeds trained together (vmapped) and evaluated beside that no-battery agent. Together about
1.5 minutes on 2 CPU cores; the aggregation rules are tested on hand-made episodes.
"""

from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from quadnav_jax import report
from quadnav_jax.config import ConfigError
from quadnav_jax.report.__main__ import main as report_main

# The smoke budget of preset=tiny (quadnav_jax/experiments/preset/tiny.yaml).
TINY = ["preset=tiny", "env.physics=rigid", "total_env_steps=96", "progress_bar=false"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def runs_root(tmp_path_factory) -> Path:
    from quadnav_jax.train import main as train_main

    root = tmp_path_factory.mktemp("runs")
    train_main(["experiment=goalA_nobattery", *TINY, f"run_dir={root / 'nobattery'}"])
    train_main(
        [
            "experiment=goalA",
            "num_seeds=2",
            *TINY,
            f"run_dir={root / 'goalA'}",
            f"nobattery_run={root / 'nobattery'}",
        ]
    )
    return root


@pytest.fixture(scope="module")
def reported(runs_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    extras = tmp_path_factory.mktemp("extras")
    # Files in the schema the differentiable tools write (quadnav_jax/differentiable/).
    (extras / "lower_bound_goalA.json").write_text(
        json.dumps(
            {
                "goal": "A",
                "lower_bound": 131.25,
                "flight_model_battery": 130.0,
                "analytic_straight_line": 139.5,
                "straight_line_controller": 141.0,
                "real_env": {"lower_bound": {"success": True, "battery_used": 131.25}},
            }
        )
    )
    (extras / "pid_tuned_goalA.json").write_text(
        json.dumps(
            {
                "kp": [0.5, 0.5, 0.3],
                "ki": [0, 0, 0],
                "kd": [0.3, 0.3, 0.2],
                "init": {"name": "pid2"},
                "settings": {"eval_episodes": 100},
                "evaluation": {
                    "pid2": {
                        "success_rate": 0.8,
                        "battery_used_mean": 170.0,
                        "battery_used_successful_mean": 160.0,
                    },
                    "pid_tuned": {
                        "success_rate": 0.95,
                        "battery_used_mean": 150.0,
                        "battery_used_successful_mean": 145.0,
                    },
                },
            }
        )
    )
    (extras / "lower_bound_goalB.json").write_text("{not json")  # unreadable: reported, no crash
    argv = [f"report.runs={runs_root}", f"report.out={out}", f"report.extras={extras}"]
    results = report_main(argv)
    return results, out, argv


def test_runs_are_grouped_by_experiment_and_seed(reported):
    results, _, _ = reported
    experiments = results["experiments"]
    assert experiments["goalA"]["seeds"] == [0, 1]
    assert experiments["goalA_nobattery"]["seeds"] == [0]
    for name in ("goalB", "multigoal4", "anygoal"):
        assert experiments[name] == {"status": "not run"}
    goal_a = experiments["goalA"]
    assert set(goal_a["controllers"]) == {
        "pid1",
        "pid2",
        "straight_line",
        "agent",
        "agent_final",
        "nobattery",
    }
    success = goal_a["controllers"]["agent"]["success_rate"]
    assert success["n_seeds"] == 2 and set(success["per_seed"]) == {"0", "1"}
    assert success["interval"] == "95% bootstrap over seeds"
    assert 0.0 <= success["ci95"][0] <= success["mean"] <= success["ci95"][1] <= 1.0
    # One seed: the success interval is Wilson over its 3 episodes.
    single = experiments["goalA_nobattery"]["controllers"]["agent"]["success_rate"]
    assert single["interval"].startswith("95% Wilson") and single["ci95"][1] > 0.5
    assert {"pid1_vs_agent", "pid2_vs_agent", "nobattery_vs_agent"} <= set(goal_a["ratios"])
    assert results["warnings"] == []  # the multi-seed parent folder is not an unfinished run


def test_files_record_their_command(reported):
    results, out, argv = reported
    command = "python -m quadnav_jax.report " + shlex.join(argv)
    written = json.loads((out / "results.json").read_text())
    assert written["command"] == command and written["experiments"]["goalB"]["status"] == "not run"
    table = (out / "results_table.md").read_text()
    assert f"`{command}`" in table
    for name in (
        "fig2_test_curve_goalA.png",
        "fig2_test_curve_goalA_nobattery.png",
        "fig3_trajectories_goalA.png",
        "fig5_battery_constraint_goalA.png",
        "fig6_agent_vs_pid_goalA.png",
    ):
        path = out / name
        assert path.read_bytes()[:8] == PNG_MAGIC, name
        with Image.open(path) as image:
            assert image.text["Command"] == command, name
        assert written["figures"][name]["command"] == command
        assert f"]({name})" in table  # linked, with a caption, from the markdown
    for missing in ("fig4_trajectories_goalB.png", "fig7_test_curve_multigoal4.png"):
        assert not (out / missing).exists()
        assert any(line.startswith(f"{missing}: not run") for line in written["missing_figures"])


def test_table_sets_the_paper_beside_ours(reported):
    results, out, _ = reported
    table = (out / "results_table.md").read_text()
    rows = {(r[0], r[1]): r for r in report.paper_rows(results)}
    assert rows[("Goal A [-10, 10, 3]", "agent success rate")][2] == "100%"
    assert rows[("Goal B [5, -10, 2]", "agent success rate")][3] == "not run"
    # The final actor's success beside the best one's (both flown on every seed's episodes).
    best = report.format_statistic(
        results["experiments"]["goalA"]["controllers"]["agent"]["success_rate"], percent=True
    )
    final = report.format_statistic(
        results["experiments"]["goalA"]["controllers"]["agent_final"]["success_rate"], percent=True
    )
    assert rows[("Goal A [-10, 10, 3]", "agent success rate")][3] == f"best {best}; final {final}"
    assert "| agent_final |" in table
    assert rows[("PID1 vs agent, goal A", "PID1 battery / agent battery")][2] == "1.365"
    for number in ("128.957", "126.516", "156.98"):
        assert number in table
    # The extras: a lower bound and tuned gains read from their files, an unreadable file survived.
    assert "131.2" in table and "95%, 145.0" in table
    assert results["extras"]["lower_bound_goalB"]["status"] == "unreadable"
    assert results["extras"]["pid_tuned_goalB"]["status"] == "not found"
    assert "## goalB\n\nnot run" in table


def test_unfinished_and_duplicate_runs_are_warned_about(runs_root, tmp_path):
    root = tmp_path / "runs"
    shutil.copytree(
        runs_root / "goalA" / "seed0", root / "a", ignore=shutil.ignore_patterns("checkpoints")
    )
    shutil.copytree(
        runs_root / "goalA" / "seed0", root / "b", ignore=shutil.ignore_patterns("checkpoints")
    )
    (root / "unfinished").mkdir()
    shutil.copy(runs_root / "goalA" / "seed0" / "config.json", root / "unfinished")
    results = report.build_report(root, tmp_path / "out", tmp_path / "no_extras", figures=False)
    assert results["experiments"]["goalA"]["seeds"] == [0]
    assert any("two runs" in w for w in results["warnings"])
    assert any("unfinished" in w and "no final_eval.json" in w for w in results["warnings"])
    assert (tmp_path / "out" / "results_table.md").is_file()


def test_runs_behind_symbolic_links_are_found_once(runs_root, tmp_path):
    kept = tmp_path / "kept_elsewhere"
    shutil.copytree(
        runs_root / "goalA" / "seed0", kept / "seed0", ignore=shutil.ignore_patterns("checkpoints")
    )
    root = tmp_path / "runs"
    root.mkdir()
    (root / "goalA").symlink_to(kept, target_is_directory=True)
    (kept / "loop").symlink_to(root, target_is_directory=True)  # a link back up: must not loop
    found = report.find_files(root, report.FINAL_EVAL, report.CONFIG)
    assert found == {
        report.FINAL_EVAL: [root / "goalA" / "seed0" / report.FINAL_EVAL],
        report.CONFIG: [root / "goalA" / "seed0" / report.CONFIG],
    }
    groups, _ = report.discover_runs(root)
    assert [run.seed for run in groups["goalA"]] == [0]


def test_an_empty_folder_reports_every_experiment_as_not_run(tmp_path):
    results = report_main(
        [
            f"report.runs={tmp_path}",
            f"report.out={tmp_path / 'out'}",
            f"report.extras={tmp_path / 'no_extras'}",  # not the repository's results/energy
        ]
    )
    assert all(e == {"status": "not run"} for e in results["experiments"].values())
    assert results["figures"] == {}
    table = (tmp_path / "out" / "results_table.md").read_text()
    assert "holds no training run" in table and "not run" not in table.split("## Energy")[0]
    with pytest.raises(FileNotFoundError):
        report_main([f"report.runs={tmp_path / 'absent'}", f"report.out={tmp_path / 'out'}"])
    with pytest.raises(ConfigError, match="report.runs=DIR is required"):
        report_main([])


def test_paper_numbers_and_experiments_are_data():
    """The experiment list is the experiment configs' (in the paper's order first), the paper's
    numbers come from the package's YAML, and a multi-goal experiment is told by its goals."""
    from importlib import resources

    import yaml

    folder = resources.files("quadnav_jax") / "experiments" / "experiment"
    names = {e.name.removesuffix(".yaml") for e in folder.iterdir() if e.name.endswith(".yaml")}
    assert set(report.EXPERIMENTS) == names
    assert report.EXPERIMENTS[:3] == ("goalA", "goalB", "goalA_nobattery")
    raw = yaml.safe_load((resources.files("quadnav_jax.report") / "paper_results.yaml").read_text())
    assert report.PAPER == raw and raw["experiments"]["goalA"]["battery_used"] == 128.957
    assert set(report.MULTI_GOAL_EXPERIMENTS) == {"multigoal4", "anygoal", "anygoal_sparse"}


def _run(seed: int, battery: dict, success: dict) -> report.SeedRun:
    controllers = {}
    for name in battery:
        ok = np.asarray(success[name], bool)
        used = np.asarray(battery[name], float)
        controllers[name] = {
            "success_rate": ok.mean(),
            "episodes": ok.size,
            "battery_used_mean": used[ok].mean() if ok.any() else None,
        }
    run = report.SeedRun(
        name="goalA",
        seed=seed,
        run_dir=Path("."),
        config={},
        final_eval={"controllers": controllers},
    )
    run._episodes = {
        n: {"battery_used": np.asarray(battery[n], float), "success": np.asarray(success[n], bool)}
        for n in battery
    }
    return run


def test_battery_ratios_are_paired_on_common_successes():
    run = _run(
        0,
        {"pid1": [150.0, 300.0, 160.0], "agent": [100.0, 100.0, 999.0]},
        {"pid1": [True, True, True], "agent": [True, True, False]},
    )
    ratio, method = report.paired_battery_ratio(run, "pid1", "agent")
    assert ratio == pytest.approx((150 + 300) / 200) and method.startswith("paired")
    run._episodes = {}  # no trajectories file: the summary means, each over its own successes
    ratio, method = report.paired_battery_ratio(run, "pid1", "agent")
    assert ratio == pytest.approx(np.mean([150, 300, 160]) / 100) and "summary" in method
    none = _run(1, {"pid1": [1.0], "agent": [1.0]}, {"pid1": [False], "agent": [True]})
    assert report.paired_battery_ratio(none, "pid1", "agent")[0] is None


def test_seed_statistic():
    stat = report.seed_statistic({0: 0.5, 1: 1.0, 2: None})
    assert stat["n_seeds"] == 2 and stat["mean"] == pytest.approx(0.75)
    assert 0.5 <= stat["ci95"][0] <= stat["ci95"][1] <= 1.0
    assert report.format_statistic(stat, percent=True).startswith("75% [")
    one = report.seed_statistic(
        {3: 0.9}, single_seed_interval=[0.6, 0.98], single_seed_method="wilson"
    )
    assert one["mean"] == 0.9 and one["ci95"] == [0.6, 0.98] and one["interval"] == "wilson"
    assert report.seed_statistic({0: None})["mean"] is None
    assert report.format_statistic(report.seed_statistic({})) == "-"


def test_per_goal_success_of_the_best_and_final_actor():
    """Hand-made multigoal4 episodes: per goal the mean over seeds of each actor's success on
    that goal's episodes, and the seeds that never reach a goal, named in the Markdown."""
    from quadnav_jax.report.stats import summarize_experiment

    goals = [[-10.0, 10.0, 3.0], [5.0, -10.0, 2.0]]
    goal_of_episode = np.asarray([goals[0], goals[0], goals[1], goals[1]])
    # seed: (best actor's successes, final actor's successes) over the 4 episodes
    outcomes = {0: ([1, 1, 0, 0], [1, 0, 0, 0]), 1: ([1, 1, 1, 1], [1, 1, 0, 0])}
    runs = []
    for seed, (best, final) in outcomes.items():
        episodes = {
            name: {
                "success": np.asarray(ok, bool),
                "battery_used": np.full(4, 140.0),
                "goal": goal_of_episode,
            }
            for name, ok in (("agent", best), ("agent_final", final))
        }
        run = report.SeedRun(
            name="multigoal4",
            seed=seed,
            run_dir=Path("."),
            config={"env": {"goals": goals, "goal_sampling": "fixed"}},
            final_eval={
                "num_episodes": 4,
                "controllers": {
                    n: {"success_rate": float(np.mean(e["success"])), "episodes": 4}
                    for n, e in episodes.items()
                },
            },
        )
        run._episodes = episodes
        runs.append(run)
    summary = summarize_experiment(runs, Path("."))
    first, second = summary["per_goal"]["[-10, 10, 3]"], summary["per_goal"]["[5, -10, 2]"]
    assert first["success_rate"]["per_seed"] == {"0": 1.0, "1": 1.0}
    assert first["final_success_rate"]["per_seed"] == {"0": 0.5, "1": 1.0}
    assert second["success_rate"]["per_seed"] == {"0": 0.0, "1": 1.0}
    assert second["final_success_rate"]["per_seed"] == {"0": 0.0, "1": 0.0}
    results = {
        "command": "test",
        "created_utc": "now",
        "runs_dir": ".",
        "experiments": {"multigoal4": summary},
        "extras": {},
        "figures": {},
        "warnings": [],
    }
    table = report.format_markdown(results)
    # goal B: seed 0 never reaches it with the best actor, neither seed with the final one.
    assert "| [5, -10, 2] | 50% [0%, 100%] | 0% [0%, 0%] | 140.0 | 0 | 0, 1 |" in table
    rows = {(r[0], r[1]): r for r in report.paper_rows(results)}
    multigoal = next(v for k, v in rows.items() if k[0].startswith("4 randomized goals"))
    assert multigoal[3].startswith("best 75% [") and "; final 38% [" in multigoal[3]


def test_vmapped_seeds_save_their_final_actor(runs_root):
    """train num_seeds=2 saves each seed's final actor: flown again on the periodic-evaluation
    episodes it gives the return make_train recorded for its last evaluation (the seed's last
    test_curve row), so it is that seed's actor at the end of training, not another's."""
    import csv

    import jax

    from quadnav_jax.training import checkpoint
    from quadnav_jax.training.loop import make_train_fns, split_seed_key

    returns = []
    for seed in (0, 1):
        seed_dir = runs_root / "goalA" / f"seed{seed}"
        params, config = checkpoint.load_policy(seed_dir, "final")
        _, eval_key = split_seed_key(jax.random.PRNGKey(seed))
        flown = jax.jit(make_train_fns(config).evaluate)(params, eval_key)
        with (seed_dir / "test_curve.csv").open() as handle:
            last = list(csv.DictReader(handle))[-1]
        assert float(flown["eval_return"]) == pytest.approx(float(last["return_mean"]), rel=1e-5)
        returns.append(float(last["return_mean"]))
    assert returns[0] != returns[1]  # two seeds' actors, so the check above tells them apart
