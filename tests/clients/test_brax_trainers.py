"""brax's own PPO and SAC train on wrap_for_brax(load("goalA")) unchanged (short CPU runs), and the
brax entry point ends with the final comparison beside the baselines."""

from __future__ import annotations

import json

import jax
import numpy as np
import pytest

from quadnav_jax.apps import train_brax
from quadnav_jax.apps.brax_compat import brax_on_current_jax
from quadnav_jax.cli import compose_run_config
from quadnav_jax.envs import wrap_for_brax

EPISODE_LENGTH = 150


def test_sac_trains_on_the_wrapped_env(rigid_goal_a):
    from brax.training.agents.sac import train as sac

    evaluations = []
    with brax_on_current_jax():
        make_policy, params, _ = sac.train(
            environment=rigid_goal_a,
            wrap_env_fn=wrap_for_brax,
            num_timesteps=3_000,
            episode_length=EPISODE_LENGTH,
            num_envs=16,
            batch_size=64,
            grad_updates_per_step=2,
            min_replay_size=256,
            max_replay_size=10_000,
            num_evals=2,
            num_eval_envs=8,
            seed=0,
            progress_fn=lambda step, m: evaluations.append((step, m)),
        )
    assert len(evaluations) == 2 and evaluations[-1][0] >= 3_000
    last = evaluations[-1][1]
    assert 0.0 <= float(last["eval/episode_success"]) <= 1.0
    assert all(np.isfinite(float(value)) for value in last.values())
    # Episodes end by the env's reasons within the 150 steps; each summed eq. 3 drain is at least
    # the hover drain sqrt(3)^1.1 per step flown.
    length = float(last["eval/avg_episode_length"])
    assert 1 <= length <= EPISODE_LENGTH
    assert float(last["eval/episode_battery_drain"]) >= 0.99 * np.sqrt(3) ** 1.1 * length
    action, _ = make_policy(params, deterministic=True)(
        np.zeros(rigid_goal_a.observation_size, np.float32), jax.random.PRNGKey(0)
    )
    assert action.shape == (3,) and np.all(np.abs(np.asarray(action)) <= 1.0)


def test_ppo_entry_point_trains_and_compares_with_the_baselines(tmp_path):
    from brax.io import model

    run_dir = tmp_path / "ppo"
    result = train_brax.main(
        [
            "experiment=goalA",
            "algo=brax_ppo",
            "env.physics=rigid",
            f"run_dir={run_dir}",
            "num_envs=16",
            "brax.num_timesteps=2560",
            "brax.num_evals=3",
            "eval_episodes=8",
            "brax.batch_size=16",
            "brax.num_minibatches=4",
            "brax.unroll_length=10",
            "brax.num_updates_per_batch=1",
            "final_eval_episodes=8",
            "compilation_cache_dir=",
        ]
    )
    assert result["curve"][0]["transitions"] == 0 and result["transitions"] >= 2560
    report = json.loads((run_dir / "final_eval.json").read_text())
    assert list(report["controllers"]) == ["pid1", "pid2", "straight_line", "agent", "agent_final"]
    assert report["num_episodes"] == 8
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["algorithm"] == "ppo"
    # Evaluations at 0 (before training, no candidate), 1280 and 2560: the best is the one of
    # the two during training with the higher return (the first of equals).
    during = [row for row in summary["curve"] if row["transitions"] > 0]
    assert [row["transitions"] for row in during] == [1280, 2560]
    expected = max(during, key=lambda row: row["return_mean"])
    assert summary["best_eval"] == expected
    assert summary["compared"].startswith("agent = the best policy (params_best.pkl")
    final, best = (model.load_params(str(run_dir / f)) for f in ("params.pkl", "params_best.pkl"))
    same = jax.tree_util.tree_all(
        jax.tree_util.tree_map(lambda a, b: np.array_equal(a, b), final, best)
    )
    assert same == (expected["transitions"] == 2560)  # the final parameters are the 2560 ones
    # The untrained policy does not fly to the goal; the straight line does (identical episodes).
    assert (
        report["controllers"]["agent"]["success_rate"]
        < report["controllers"]["straight_line"]["success_rate"]
    )
    with pytest.raises(Exception, match="brax.algorithm"):
        train_brax.trainer(compose_run_config(["experiment=goalA"]))


def _curve_row(transitions: int, return_mean: float) -> dict:
    return dict(transitions=transitions, return_mean=return_mean, success_rate=0.0)


def test_best_evaluation_reads_back_the_highest_return_checkpoint(tmp_path):
    """Checkpoints written by brax's own writer at 100, 200 and 300 steps (a marker value in the
    policy): the best is the highest return among the checkpointed evaluations, the first of
    equals; an evaluation without a checkpoint (before training, or lost) and NaN are skipped."""
    from brax.training import checkpoint
    from brax.training.acme import running_statistics, specs
    from brax.training.agents.ppo import networks as ppo_networks

    network = checkpoint.network_config(
        observation_size=7,
        action_size=3,
        normalize_observations=True,
        network_factory=ppo_networks.make_ppo_networks,
    )
    normalizer = running_statistics.init_state(specs.Array((7,), np.dtype("float32")))
    for step in (100, 200, 300, 400):
        policy = {"marker": np.full(3, step, np.float32)}
        checkpoint.save(tmp_path, step, (normalizer, policy, {"value": np.zeros(1)}), network)
    curve = [
        _curve_row(0, 9.0),  # no checkpoint: the evaluation before training
        _curve_row(100, -1.0),
        _curve_row(200, 4.0),
        _curve_row(300, 4.0),
        _curve_row(400, float("nan")),
        _curve_row(500, 99.0),  # no checkpoint
    ]
    best = train_brax.best_evaluation(curve, tmp_path)
    assert {k: v for k, v in best.items() if k != "params"} == _curve_row(200, 4.0)
    assert isinstance(best["params"], tuple) and len(best["params"]) == 3
    np.testing.assert_array_equal(best["params"][1]["marker"], np.full(3, 200.0))
    assert train_brax.best_evaluation(curve[:1], tmp_path) is None
