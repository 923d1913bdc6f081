"""The report's energy section on a synthetic study folder whose numbers are worked out by hand
here, in the layout benchmarks/energy_study.sh writes; and without the study."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from benchmarks.energy_validation import validation_curve
from quadnav_jax.evaluation.io import save_json, save_trajectories
from quadnav_jax.report import build_report
from quadnav_jax.report.energy import (
    STUDY_COMMAND,
    episode_metrics,
    median_speed_profile,
    middle_half_speed,
    read_validation,
    summarize_energy_study,
)
from quadnav_jax.report.energy_markdown import BEGIN, END, energy_section, splice_section

DT = 0.25  # control period (s)
T = 8  # recorded control steps
SEEDS = range(5)
# Speeds of the four control steps of a successful flight along x: accelerate, cruise, arrive.
# The middle half of the path holds only the third step (start fractions 0, 0.14, 0.5, 0.86),
# so each controller's cruise speed is the middle entry.
PROFILES = {
    "agent": [4.0, 10.0, 10.0, 4.0],
    "nobattery": [5.0, 12.0, 12.0, 5.0],
    "pid2": [2.0, 5.0, 5.0, 2.0],
    "straight_line": [6.0, 20.0, 20.0, 6.0],
}


def _episodes(speeds, joules_per_step, battery_used, successes):
    """Episodes along x, flown at `speeds` for len(speeds) steps where successful; a failed
    episode flies all T steps at 1 m/s, drawing an absurd 1e6 J per step."""
    n = len(successes)
    velocity = np.zeros((n, T, 3))
    alive = np.zeros((n, T))
    energy = np.zeros((n, T))
    length = np.zeros(n, np.int32)
    for i, success in enumerate(successes):
        flown = list(speeds) if success else [1.0] * T
        length[i] = len(flown)
        velocity[i, : len(flown), 0] = flown
        alive[i, : len(flown)] = 1
        energy[i, : len(flown)] = joules_per_step if success else 1e6
    position = np.zeros((n, T + 1, 3))
    position[:, 1:, 0] = np.cumsum(velocity[..., 0] * DT, axis=1)
    return dict(
        position=position,
        commanded_velocity=velocity,
        end_of_step_velocity=velocity,
        mean_abs_velocity=np.abs(velocity),
        battery_drain=alive * 0.1,
        electrical_energy=energy,
        reward=np.zeros((n, T)),
        battery=np.full((n, T + 1), 200.0),
        alive=alive,
        goal=np.zeros((n, 3)),
        success=np.asarray(successes),
        termination=np.zeros(n, np.int32),
        length=length,
        battery_used=np.where(successes, battery_used, 50.0),
    )


class _Batch(dict):
    __getattr__ = dict.__getitem__  # save_trajectories reads the fields as attributes


def write_study(folder: Path, agent_extra_joules=lambda seed: -100.0) -> Path:
    """seed<S>/ (S = 0..4), straight_line_least_energy/, lower_bound.json, validation.json.

    Per step the no-battery agent draws 600 + 10 S J, the battery-aware agent that plus
    `agent_extra_joules(S)`; battery used 1.5 + 0.1 S (agent), 1.8 + 0.1 S (no-battery); in seed
    0 the agent fails its 4th episode.
    """
    for seed in SEEDS:
        base = 600.0 + 10 * seed
        agent_success = [True, True, True, seed != 0]
        batches = {
            "agent": _episodes(
                PROFILES["agent"], base + agent_extra_joules(seed), 1.5 + 0.1 * seed, agent_success
            ),
            "nobattery": _episodes(PROFILES["nobattery"], base, 1.8 + 0.1 * seed, [True] * 4),
            "pid2": _episodes(PROFILES["pid2"], 800.0, 2.6, [True] * 4),
            "straight_line": _episodes(PROFILES["straight_line"], 700.0, 2.2, [True] * 4),
        }
        save_trajectories(
            folder / f"seed{seed}" / "trajectories.npz",
            {k: _Batch(v) for k, v in batches.items()},
            metadata={"control_period": DT},
        )
    save_json(
        folder / "seed0" / "eval.json",
        {"num_episodes": 4, "device": "cpu", "env": {"physics": "rigid"}, "created_utc": "now"},
    )
    least = _episodes([5.0, 14.8, 14.8, 5.0], 400.0, 1.75, [True] * 4)
    least["battery_used"] = np.array([1.6, 1.7, 1.8, 1.9])
    save_trajectories(
        folder / "straight_line_least_energy" / "trajectories.npz",
        {"straight_line": _Batch(least)},
        metadata={"control_period": DT},
    )
    (folder / "lower_bound.json").write_text(
        json.dumps(
            [
                {"start": "from_limit", "steps_to_goal": 3, "speed_profile_mps": [9, 24, 24]},
                {
                    "start": "from_least_energy_speed",
                    "steps_to_goal": 4,
                    "speed_profile_mps": [4, 12, 12, 4, 9, 9],  # planned past the goal
                },
                {
                    "start": "best",
                    "from": "from_least_energy_speed",
                    "analytic_least_energy_speed_mps": 14.84,
                    "real_env_lower_bound": {"battery_used": 1.4, "steps": 5, "success": True},
                },
            ]
        )
    )
    rows = [
        {"kind": "level_flight", "commanded_mps": v, "speed_mps": v, "sim_power_w": 180 - 4 * v}
        for v in (0.0, 5.0, 10.0)
    ] + [
        {
            "kind": "optimum",
            "least_power_speed_mps": 9.0,
            "least_power_w": 149.0,
            "least_energy_speed_mps": 14.8,
            "least_energy_j_per_m": 12.3,
        }
    ]
    curve = validation_curve(rows, lambda v: 180.0 - 4.0 * np.asarray(v), 180.0, samples=11)
    save_json(folder / "validation.json", curve)
    return folder


def test_validation_curve_samples_the_closed_form_to_the_fastest_flown_speed():
    rows = [
        {"kind": "level_flight", "commanded_mps": 2.0, "speed_mps": 2.1, "sim_power_w": 170.0},
        {"kind": "level_flight", "commanded_mps": 8.0, "speed_mps": 8.0, "sim_power_w": 150.0},
        {"kind": "optimum", "least_energy_speed_mps": 14.8, "least_energy_j_per_m": 12.3},
    ]
    curve = validation_curve(rows, lambda v: 2.0 * np.asarray(v), 183.5, samples=5)
    assert curve["closed_form"]["speed_mps"] == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert curve["closed_form"]["power_w"] == [0.0, 4.0, 8.0, 12.0, 16.0]
    assert curve["simulator"] == {
        "commanded_mps": [2.0, 8.0],
        "speed_mps": [2.1, 8.0],
        "power_w": [170.0, 150.0],
    }
    assert curve["hover_power_w"] == 183.5 and curve["least_energy_speed_mps"] == 14.8


def test_cruise_speed_is_the_middle_half_of_the_path():
    # Step lengths 1, 2.5, 2.5, 1 (of 7): starts at 0, 1/7, 3.5/7, 6/7; only the third is inside.
    assert middle_half_speed(np.array([1, 2.5, 2.5, 1]), np.array([4, 10, 11, 4.0])) == 11.0
    # Eight equal steps: starts 0, 1/8, ..., 7/8; those at 2/8 .. 6/8 are inside.
    speeds = np.arange(8.0)
    assert middle_half_speed(np.ones(8), speeds) == pytest.approx(np.mean(speeds[2:7]))
    assert np.isnan(middle_half_speed(np.zeros(3), np.zeros(3)))


def test_speed_profile_leaves_out_the_episodes_that_failed():
    """One seed flew 3 successes and 2 failures (1 m/s for all T steps, a seed that hovers),
    another only failures: the median over the 3 successes is their own profile, step by step,
    up to its 4 steps; pooled with the failures it would be 1 m/s throughout."""
    learned = _episodes(PROFILES["agent"], 500.0, 1.5, [True, False, True, False, True])
    failed = _episodes(PROFILES["agent"], 500.0, 1.5, [False] * 3)
    profile = median_speed_profile([learned, failed], DT)
    assert profile["speed_mps"] == PROFILES["agent"]
    assert profile["time_s"] == [DT * (t + 1) for t in range(4)]
    assert (profile["episodes"], profile["episodes_flown"]) == (3, 8)
    none = median_speed_profile([failed], DT)
    assert none == {"time_s": [], "speed_mps": [], "episodes": 0, "episodes_flown": 3}


def test_numbers_of_a_synthetic_study(tmp_path):
    study = summarize_energy_study(write_study(tmp_path))
    assert study["status"] == "ok" and study["seeds"] == [f"seed{s}" for s in SEEDS]
    rows = study["controllers"]
    agent = rows["battery-aware agent"]
    # Success 3/4 in seed 0, 4/4 elsewhere.
    assert agent["success_rate"]["mean"] == pytest.approx(0.95)
    # Battery 1.5 + 0.1 S, mean over S = 0..4: 1.7. The failed episode's 50 is left out.
    assert agent["battery_used"]["mean"] == pytest.approx(1.7)
    assert agent["battery_used"]["per_seed"]["seed0"] == pytest.approx(1.5)
    # Energy: 4 steps of (600 + 10 S - 100) J = 2.0 + 0.04 S kJ; mean 2.08 (the 1e6 J excluded).
    assert agent["electrical_energy_kj"]["mean"] == pytest.approx(2.08)
    nobattery = rows["no-battery agent"]
    assert nobattery["electrical_energy_kj"]["mean"] == pytest.approx(2.48)
    assert agent["time_to_goal_s"]["mean"] == pytest.approx(4 * DT)
    for name, label in [
        ("agent", "battery-aware agent"),
        ("nobattery", "no-battery agent"),
        ("pid2", "PID2"),
        ("straight_line", "straight line at the limit"),
    ]:
        assert rows[label]["cruise_speed_mps"]["mean"] == pytest.approx(PROFILES[name][2])
    least = rows["straight line at the least-energy speed"]
    assert least["battery_used"]["mean"] == pytest.approx(1.75)
    assert 1.6 <= least["battery_used"]["ci95"][0] <= 1.75 <= least["battery_used"]["ci95"][1]
    assert least["cruise_speed_mps"]["mean"] == pytest.approx(14.8)
    bound = study["lower_bound"]
    # The plan's first 4 speeds 4, 12, 12, 4: lengths 1, 3, 3, 1 of 8; only the third inside.
    assert bound["cruise_speed_mps"] == pytest.approx(12.0)
    assert bound["time_to_goal_s"] == pytest.approx(5 * DT) and bound["battery_used"] == 1.4
    # Paired: -100 J in each of 4 steps in every seed: 0.4 kJ less, 0.4 / 2.4.. of no-battery.
    answer = study["answer"]
    assert answer["metric"] == "electrical_energy_kj" and answer["verdict"] == "less"
    assert answer["difference"]["mean"] == pytest.approx(-0.4)
    assert answer["difference"]["ci95"] == pytest.approx([-0.4, -0.4])
    assert answer["relative"] == pytest.approx(-0.4 / 2.48)

    text = energy_section(study, "", ["energy_speed_profiles.png"])
    assert "| battery-aware agent | 95% [" in text
    assert "| 1.70 [" in text and "| 2.08 [" in text
    assert "| lower bound (open-loop plan replayed in the env) | arrived | 1.40 |" in text
    assert "12.0 (analytic least-energy speed 14.84)" in text
    assert (
        "Yes: 0.400 kJ of electrical energy per flight (16.1% of the no-battery agent's) less"
        in text
    )
    assert "least energy per metre 12.30 J/m at 14.80 m/s" in text
    assert "![Speed against time" in text and "(energy_speed_profiles.png)" in text


def test_no_measurable_difference_when_the_interval_covers_zero(tmp_path):
    # Per seed the agent draws +25, -25, +25, -25, 0 J per step: differences +-0.1 kJ and 0.
    extra = {0: 25.0, 1: -25.0, 2: 25.0, 3: -25.0, 4: 0.0}
    study = summarize_energy_study(write_study(tmp_path, lambda seed: extra[seed]))
    answer = study["answer"]
    assert answer["verdict"] == "no measurable difference"
    low, high = answer["difference"]["ci95"]
    assert low < 0 < high and answer["difference"]["mean"] == pytest.approx(0.0, abs=1e-9)
    assert "No measurable difference: " in energy_section(study)


def test_without_electrical_energy_the_battery_is_compared(tmp_path):
    batch = _episodes(PROFILES["agent"], 500.0, 1.5, [True, False])
    del batch["electrical_energy"]  # an evaluation from before the field existed
    metrics = episode_metrics(batch, DT)
    assert np.all(np.isnan(metrics["electrical_energy_kj"]))
    np.testing.assert_array_equal(metrics["battery_used"], [1.5, 50.0])
    np.testing.assert_array_equal(metrics["time_to_goal_s"], [4 * DT, T * DT])


def test_validation_text_is_parsed_when_there_is_no_json(tmp_path):
    (tmp_path / "validation.txt").write_text(
        "hover: simulator 183.51 W, momentum theory 183.50 W (+0.01%)\n"
        " command   speed    sim W  model W   error     J/m   dz m\n"
        "     0.0    0.00    183.5    183.5  -0.00%     nan  -0.00\n"
        "    10.0   10.00    149.6    149.7  -0.01%    15.0  -0.00\n"
        "closed form: least power 149.1 W at 9.3 m/s; least energy per metre 12.29 J/m at "
        "14.84 m/s\n"
    )
    curve = read_validation(tmp_path)
    assert curve["simulator"] == {"speed_mps": [0.0, 10.0], "power_w": [183.5, 149.6]}
    assert curve["closed_form"]["power_w"] == [183.5, 149.7]
    assert curve["hover_power_w"] == 183.5 and curve["least_energy_speed_mps"] == 14.84
    assert curve["least_power_speed_mps"] == 9.3 and curve["least_energy_j_per_m"] == 12.29


def test_report_without_the_study_says_how_to_run_it(tmp_path):
    runs, extras, out = tmp_path / "runs", tmp_path / "extras", tmp_path / "results"
    runs.mkdir()
    results_md = tmp_path / "RESULTS.md"
    results_md.write_text("# Results\n\nhand-written text\n")
    (out / "results_table.md").parent.mkdir(parents=True)
    (out / "results_table.md").write_text("an earlier report's table")
    results = build_report(runs, out, extras, figures=False, results_md=results_md)
    assert results["energy"]["status"] == "not run"
    text = results_md.read_text()
    assert "The energy study has not been run" in text and STUDY_COMMAND in text
    assert text.startswith("# Results\n\nhand-written text\n")
    # No training run and the section spliced: no table of nothing, the earlier one removed.
    assert not (out / "results_table.md").exists()
    build_report(runs, out, extras, figures=False)  # no results_md: the table says why
    text = (out / "results_table.md").read_text()
    assert f"`{runs}` holds no training run, so no table here sets the paper's" in text
    assert "The energy study has not been run" in text and "| --- |" not in text


def test_report_with_the_study_draws_and_splices(tmp_path):
    runs, extras, out = tmp_path / "runs", tmp_path / "extras", tmp_path / "results"
    runs.mkdir()
    write_study(extras / "energy")
    results_md = tmp_path / "RESULTS.md"
    splice_section(results_md, "old section")
    results_md.write_text(results_md.read_text() + "\ntext after the section\n")
    results = build_report(runs, out, extras, results_md=results_md)
    for name in ("energy_power_curve.png", "energy_speed_profiles.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert name in results["figures"]
    spliced = results_md.read_text()
    assert spliced.count(BEGIN) == 1 and spliced.count(END) == 1 and "old section" not in spliced
    assert "text after the section" in spliced
    assert "(results/energy_power_curve.png)" in spliced  # relative to RESULTS.md's folder
    assert not (out / "results_table.md").exists()  # no training run: nothing of it to table
    build_report(runs, out, extras)
    assert "(energy_power_curve.png)" in (out / "results_table.md").read_text()
    # Seed 0's failed agent episode is left out of the agent's speed profile: 19 of 20.
    profile = results["energy"]["profiles"]["battery-aware agent"]
    assert (profile["episodes"], profile["episodes_flown"]) == (19, 20)
    assert (
        "episodes that reached the goal"
        in results["figures"]["energy_speed_profiles.png"]["caption"]
    )
    assert json.loads((out / "results.json").read_text())["energy"]["answer"]["verdict"] == "less"
