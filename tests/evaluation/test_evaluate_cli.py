"""`python -m quadnav_jax.evaluate` end to end, in-process, on a tiny budget.

One module-scoped run (4 episodes of 20 steps, rigid physics so that the jit compile stays small)
of pid1, straight_line and a randomly initialised no-battery agent (eq. 1 without the battery and
goal - position: 9 observations built from a 7-number env) feeds the tests of the files it writes.
"""

from __future__ import annotations

import contextlib
import io
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from quadnav_jax import controller_registry as registry
from quadnav_jax import evaluate
from quadnav_jax.agents import Actor
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import ConfigError, RunConfig
from quadnav_jax.control.baselines import make_straight_line_controller
from quadnav_jax.envs.terminations import TERMINATION_NAMES
from quadnav_jax.evaluation.io import load_trajectories

EPISODES, STEPS = 4, 20
CONTROLLERS = ["pid1", "straight_line", "nobattery"]
SUMMARY_KEYS = {
    "success_rate",
    "success_rate_ci95",
    "battery_used_mean",
    "battery_used_std",
    "battery_used_mean_all",
    "time_to_goal_mean",
    "episode_return_mean",
    "final_distance_mean",
    "episodes",
    "terminations",
    "battery_ratio_to_reference",
}
METADATA_KEYS = {
    "experiment",
    "eval_seed",
    "num_episodes",
    "jax_version",
    "device",
    "controllers",
    "battery_reference",
    "files",
    "env",
}
TINY = ["env.physics=rigid", f"final_eval_episodes={EPISODES}", f"env.max_episode_steps={STEPS}"]


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    """Run main() once; returns (report, printed table, output folder)."""
    out = tmp_path_factory.mktemp("eval")
    run_dir = tmp_path_factory.mktemp("nobattery_run")
    agent_config = compose_run_config(["experiment=goalA_nobattery", *TINY])
    agent_inputs = jnp.zeros(len(agent_config.env.observation_features))
    actor = Actor(hidden_sizes=(8,), action_dim=3).init(jax.random.PRNGKey(0), agent_inputs)
    printed = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stdout(printed):
        patch.setattr(registry, "_load_policy", lambda path, which: (actor, agent_config))
        report = evaluate.main(
            [
                "experiment=goalA",
                *TINY,
                f"controllers=[{','.join(CONTROLLERS)}]",
                f"out={out}",
                "eval_seed=7",
                f"nobattery_run={run_dir}",
            ]
        )
    return report, printed.getvalue(), out


def test_eval_json_schema(evaluated):
    report, _, out = evaluated
    written = json.loads((out / "eval.json").read_text())
    assert written == json.loads(json.dumps(report))
    assert METADATA_KEYS <= set(written)
    assert written["experiment"] == "goalA" and written["eval_seed"] == 7
    assert written["num_episodes"] == EPISODES and written["jax_version"] == jax.__version__
    assert list(written["controllers"]) == CONTROLLERS
    for name, summary in written["controllers"].items():
        assert SUMMARY_KEYS <= set(summary), name
        assert summary["episodes"] == EPISODES
        assert sum(summary["terminations"].values()) == EPISODES  # every episode ended, once
        low, high = summary["success_rate_ci95"]
        assert 0.0 <= low <= summary["success_rate"] <= high <= 1.0
    assert written["battery_reference"]["controller"] == "straight_line"


def test_printed_table(evaluated):
    _, printed, _ = evaluated
    assert "success [95% CI]" in printed and "vs straight_line" in printed
    for name in CONTROLLERS:
        assert name in printed


def test_trajectories_npz_shapes(evaluated):
    _, _, out = evaluated
    data = load_trajectories(out / "trajectories.npz")
    assert set(data) == set(CONTROLLERS) | {"meta"}
    for name in CONTROLLERS:
        arrays = data[name]
        assert arrays["position"].shape == (EPISODES, STEPS + 1, 3)
        assert arrays["commanded_velocity"].shape == (EPISODES, STEPS, 3)
        for field in ("end_of_step_velocity", "mean_abs_velocity"):
            assert arrays[field].shape == (EPISODES, STEPS, 3)
        assert arrays["battery_drain"].shape == arrays["reward"].shape == (EPISODES, STEPS)
        assert arrays["battery"].shape == (EPISODES, STEPS + 1)
        assert arrays["alive"].shape == (EPISODES, STEPS)
        np.testing.assert_array_equal(arrays["alive"].sum(axis=1), arrays["length"])
    assert float(data["meta"]["control_period"]) == 0.25


def test_identical_initial_states_across_controllers(evaluated):
    _, _, out = evaluated
    data = load_trajectories(out / "trajectories.npz")
    first = data[CONTROLLERS[0]]
    assert not np.allclose(first["position"][0, 0], first["position"][1, 0])  # episodes differ
    for name in CONTROLLERS[1:]:
        np.testing.assert_array_equal(data[name]["position"][:, 0], first["position"][:, 0])
        np.testing.assert_array_equal(data[name]["battery"][:, 0], first["battery"][:, 0])
        np.testing.assert_array_equal(data[name]["goal"], first["goal"])


def test_figures_written(evaluated):
    report, _, out = evaluated
    for key in ("trajectories_plot", "battery_boxplot"):
        path = out / report["files"][key]
        assert path.suffix == ".png"
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_unknown_controller_fails_before_any_work(tmp_path):
    with pytest.raises(ConfigError) as err:
        evaluate.main(["experiment=goalA", "controllers=[pid1,ppo]", f"out={tmp_path}"])
    assert "ppo" in str(err.value) and "straight_line" in str(err.value)
    assert not any(tmp_path.iterdir())


def test_agent_final_reads_agent_run_before_any_work(tmp_path):
    missing = tmp_path / "no_such_run"
    with pytest.raises(ConfigError, match=f"agent_run='{missing}' does not exist"):
        evaluate.main(
            [
                "experiment=goalA",
                "controllers=[agent_final]",
                f"agent_run={missing}",
                f"out={tmp_path / 'out'}",
            ]
        )
    assert not (tmp_path / "out").exists()


def test_default_out_dir():
    assert evaluate.default_out_dir(RunConfig(name="goalB")).as_posix() == "runs/eval-goalB"
    assert evaluate.default_out_dir(RunConfig(out="/tmp/x")).as_posix() == "/tmp/x"


def test_evaluate_run_config_from_python(tmp_path):
    """What the training loop calls for its final evaluation: ready controllers, own file name."""
    run_config = compose_run_config(
        [
            "experiment=goalB",
            "env.physics=rigid",
            "final_eval_episodes=2",
            "env.max_episode_steps=8",
        ]
    )
    from quadnav_jax.envs import QuadNavEnv

    env = QuadNavEnv(run_config.env)
    controllers = {"straight_line": make_straight_line_controller(env.velocity_limit)}
    report = evaluate.evaluate_run_config(
        run_config, controllers, tmp_path, json_name="final_eval.json", env=env, plots=False
    )
    assert json.loads((tmp_path / "final_eval.json").read_text())["experiment"] == "goalB"
    assert report["controllers"]["straight_line"]["episodes"] == 2
    assert report["controllers"]["straight_line"]["battery_ratio_to_reference"] in (
        None,
        pytest.approx(1.0),
    )
    assert (tmp_path / "final_eval_trajectories.npz").is_file()
    assert not (tmp_path / "eval.json").exists()


def test_saved_trajectories_reproduce_eq3_and_eq4(tmp_path):
    """The saved file alone is enough to recompute every step's battery drain (eq. 3) and reward
    (eq. 4) in numpy, to 1e-4; the drains also add up to the saved battery levels."""
    with contextlib.redirect_stdout(io.StringIO()):
        evaluate.main(
            [
                "experiment=goalA",
                "env.physics=rigid",
                "final_eval_episodes=10",
                "controllers=[pid2,pid1,straight_line]",
                f"out={tmp_path}",
            ]
        )
    data = load_trajectories(tmp_path / "trajectories.npz")
    meta = {k: v.item() for k, v in data.pop("meta").items()}
    crash_codes = [
        TERMINATION_NAMES.index(n) for n in ("crash", "unstable", "battery_empty", "invalid_action")
    ]
    steps_checked = 0
    for name, d in data.items():
        alive = d["alive"].astype(bool)
        velocity = (
            d["mean_abs_velocity"]
            if meta["battery_velocity"] == "measured"
            else d["commanded_velocity"]
        )
        drain = np.linalg.norm(1.0 + np.abs(velocity), axis=-1) ** meta["battery_exponent"]  # eq. 3
        np.testing.assert_allclose(d["battery_drain"][alive], drain[alive], atol=1e-4, err_msg=name)
        np.testing.assert_allclose(
            d["battery"][:, :-1] - d["battery"][:, 1:],
            np.where(alive, drain, 0.0),
            atol=1e-4,
            err_msg=name,
        )
        np.testing.assert_allclose(
            d["battery_used"], np.sum(drain * alive, axis=1), rtol=1e-5, err_msg=name
        )

        distance = np.linalg.norm(d["goal"][:, None] - d["position"], axis=-1)  # [N, T + 1]
        reward = meta["progress_weight"] * (distance[:, :-1] - distance[:, 1:])  # eq. 4
        if meta["battery_in_reward"]:
            reward = reward - drain / meta["battery_reward_divisor"]
        last = np.arange(alive.shape[1])[None] == (d["length"] - 1)[:, None]  # the ending step
        ended = d["termination"][:, None]
        reward = reward + meta["goal_reward"] * (
            last & (ended == TERMINATION_NAMES.index("success"))
        )
        reward = reward - meta["crash_penalty"] * (last & np.isin(ended, crash_codes))
        reward = reward - meta["out_of_bounds_penalty"] * (
            last & (ended == TERMINATION_NAMES.index("out_of_bounds"))
        )
        np.testing.assert_allclose(d["reward"][alive], reward[alive], atol=1e-4, err_msg=name)
        assert not np.any(d["reward"][~alive]) and not np.any(d["battery_drain"][~alive])
        steps_checked += int(alive.sum())
    assert data["pid2"]["success"].all()  # a goal bonus was among the rewards checked
    assert steps_checked > 300
