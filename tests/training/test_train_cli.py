"""The real `python -m quadnav_jax.train` entry point on a tiny budget, and exact resume."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from quadnav_jax.train import main
from quadnav_jax.training.checkpoint import load_policy

# Tiny and CPU-sized: the rigid backend compiles in seconds; MJX is covered by the env tests.
# The smoke budget of preset=tiny (quadnav_jax/experiments/preset/tiny.yaml).
TINY = [
    "experiment=goalA",
    "preset=tiny",
    "env.physics=rigid",
    "checkpoint_every_iterations=5",
    "progress_bar=false",
]


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("cli") / "run"
    cache = tmp_path_factory.mktemp("xla_cache")  # empty: this run compiles everything itself
    command = [
        sys.executable,
        "-m",
        "quadnav_jax.train",
        *TINY,
        "total_env_steps=320",
        f"run_dir={run_dir}",
        f"compilation_cache_dir={cache}",
    ]
    env = dict(os.environ, JAX_PLATFORMS="cpu", JAX_LOG_COMPILES="1")
    result = subprocess.run(
        command,
        capture_output=True,
        text=True,
        timeout=900,
        env=env,
        cwd=tmp_path_factory.mktemp("cwd"),
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return run_dir, result.stdout, result.stderr


def test_cli_writes_every_artifact(cli_run):
    run_dir, stdout, _ = cli_run
    for name in (
        "config.json",
        "metrics.csv",
        "test_curve.csv",
        "test_curve.png",
        "best.json",
        "final.json",
        "final_eval.json",
        "summary.json",
        "loop_state.json",
    ):
        assert (run_dir / name).is_file(), name
    assert any((run_dir / "tensorboard").iterdir())
    assert any((run_dir / "checkpoints" / "latest").iterdir())
    assert any((run_dir / "checkpoints" / "best").iterdir())
    assert any((run_dir / "checkpoints" / "final").iterdir())
    report = json.loads((run_dir / "final_eval.json").read_text())
    controllers = report["controllers"]
    assert set(controllers) == {"pid1", "pid2", "straight_line", "agent", "agent_final"}
    for summary in controllers.values():
        assert summary["episodes"] == 3
        assert sum(summary["terminations"].values()) == 3
    assert "agent" in stdout and "pid1" in stdout  # the comparison table was printed
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["transitions"] == 320 and summary["status"] == "finished"
    assert summary["held_out_success"] == {
        name: controllers[name]["success_rate"] for name in ("agent", "agent_final")
    }
    # Where the time went: every part is measured and together they fit in the run's wall time.
    parts = (
        "startup_s",
        "setup_s",
        "first_iteration_s",
        "eval_seconds",
        "checkpoint_seconds",
        "train_seconds",
    )
    assert all(summary[name] >= 0 for name in parts)
    assert sum(summary[name] for name in parts) <= summary["wall_s"]


def test_periodic_evaluation_compiles_once(cli_run):
    """The evaluation and the block of iterations are compiled ahead of time on parallel threads;
    every periodic evaluation (several in this run) and every block (of any length) reuse them."""
    run_dir, _, stderr = cli_run
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["evaluations"] >= 2
    assert stderr.count("Compiling jit(evaluate)") == 1, stderr.count("Compiling jit(evaluate)")
    # The block carries the finiteness check: no program of its own.
    assert stderr.count("Compiling jit(checked_block)") == 1
    assert stderr.count("Compiling jit(finite_parameters)") == 0
    # init runs through its own executable: compiled once too.
    assert stderr.count("Compiling jit(init)") == 1
    # The final comparison ran the program compiled on the compile thread while training ran,
    # and nothing compiled it again.
    assert summary["final_comparison_compiled_ahead"] is True
    assert stderr.count("Compiling jit(evaluation_program)") == 1


def test_saved_run_is_an_evaluate_controller(cli_run, tmp_path):
    from quadnav_jax.evaluate import main as evaluate_main

    run_dir, _, _ = cli_run
    report = evaluate_main(
        [
            "experiment=goalA",
            "env.physics=rigid",
            "controllers=[pid2,agent]",
            f"agent_run={run_dir}",
            "eval_seed=7",
            "final_eval_episodes=2",
            "env.max_episode_steps=10",
            f"out={tmp_path}",
        ]
    )
    assert set(report["controllers"]) == {"pid2", "agent"}
    params, config = load_policy(run_dir)
    assert config.env.physics == "rigid"
    assert jax.tree_util.tree_leaves(params)


def test_existing_run_dir_needs_resume(cli_run):
    from quadnav_jax.config import ConfigError

    run_dir, _, _ = cli_run
    with pytest.raises(ConfigError, match="resume=true"):
        main([*TINY, "total_env_steps=320", f"run_dir={run_dir}"])


def _final_actor(run_dir: Path):
    from quadnav_jax.training import checkpoint
    from quadnav_jax.training.loop import make_train_fns

    config = checkpoint.load_run_config(run_dir)
    fns = make_train_fns(config)
    abstract = jax.eval_shape(fns.init, jax.random.PRNGKey(config.seed))
    carry, loop = checkpoint.restore_latest(run_dir, abstract)
    return carry.learner.actor_params, loop


def test_final_checkpoint_is_the_actor_training_ended_with(cli_run):
    """checkpoints/final holds the actor of the last training carry (checkpoints/latest), and
    final.json the periodic evaluation of that actor (the run's last test_curve row)."""
    run_dir, _, _ = cli_run
    final_params, _ = load_policy(run_dir, "final")
    carry_params, loop = _final_actor(run_dir)
    for a, b in zip(
        jax.tree_util.tree_leaves(final_params), jax.tree_util.tree_leaves(carry_params)
    ):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    info = json.loads((run_dir / "final.json").read_text())
    with (run_dir / "test_curve.csv").open() as handle:
        last_row = list(csv.DictReader(handle))[-1]
    assert info["step"] == loop.iteration and info["transitions"] == int(last_row["transitions"])
    assert info["transitions"] == 320
    assert info["eval_return"] == pytest.approx(float(last_row["return_mean"]))


def test_resume_equals_uninterrupted_run(tmp_path):
    budget = ["total_env_steps=256", "final_eval_episodes=2"]
    straight = tmp_path / "straight"
    main([*TINY, *budget, f"run_dir={straight}"])
    split = tmp_path / "split"
    main([*TINY, "total_env_steps=128", "final_eval_episodes=2", f"run_dir={split}"])
    main([*TINY, *budget, "resume=true", f"run_dir={split}"])
    params_a, loop_a = _final_actor(straight)
    params_b, loop_b = _final_actor(split)
    assert loop_a.transitions == loop_b.transitions == 256
    for a, b in zip(jax.tree_util.tree_leaves(params_a), jax.tree_util.tree_leaves(params_b)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    # The resumed run's final actor replaced the one its first process ended with (at 128).
    final_b, _ = load_policy(split, "final")
    for a, b in zip(jax.tree_util.tree_leaves(params_a), jax.tree_util.tree_leaves(final_b)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert json.loads((split / "final.json").read_text())["transitions"] == 256
