"""In-process guards of a training run: a diverging learner stops with the iteration and the
quantity (the last good checkpoint kept), overwrite=true replaces an earlier run, a budget
too short for a periodic evaluation says so and still logs the end-of-run evaluation, and a
failed background write of the best checkpoint neither hides the error that ended the loop nor
goes unreported; a run at its target success stops early only within its target battery."""

from __future__ import annotations

import csv
import dataclasses
import json
import re

import jax
import numpy as np
import pytest
from small_run import TINY_RUN as TINY

from quadnav_jax.cli import compose_run_config
from quadnav_jax.training import checkpoint, run_log
from quadnav_jax.training.driver import train_single
from quadnav_jax.training.guard import NonFiniteError
from quadnav_jax.training.loop import make_train_fns


def test_diverging_critic_stops_with_the_iteration_and_keeps_the_good_checkpoint(tmp_path):
    config = compose_run_config(
        [*TINY, "total_env_steps=320", "checkpoint_every_iterations=1", "eval_every_episodes=400"]
    )
    # A learning rate no validation would let through, set behind its back: the guard must still
    # hold for whatever makes the losses blow up.
    agent = config.agent
    object.__setattr__(agent, "critic_lr", 1e30)
    object.__setattr__(agent, "actor_lr", 1e30)
    with pytest.raises(
        NonFiniteError, match=r"non-finite .*(loss|parameters).* in iterations? \d+"
    ) as err:
        train_single(config, tmp_path)
    failed_at = int(
        re.search(r" in iterations? (\d+)", str(err.value)).group(1)
    )  # the block's first
    state = json.loads((tmp_path / checkpoint.LOOP_STATE_FILE).read_text())
    assert 0 < state["checkpoint_step"] == failed_at - 1  # `latest` is the last good state
    abstract = jax.eval_shape(make_train_fns(config).init, jax.random.PRNGKey(config.seed))
    carry, _ = checkpoint.restore_latest(tmp_path, abstract)
    for leaf in jax.tree_util.tree_leaves(
        (carry.learner.actor_params, carry.learner.critic_params)
    ):
        assert np.isfinite(np.asarray(leaf)).all()


def test_short_budget_warns_and_overwrite_replaces_the_run(tmp_path, capsys):
    from quadnav_jax.train import main

    run_dir = tmp_path / "run"
    main([*TINY, "total_env_steps=64", "eval_every_episodes=200", f"run_dir={run_dir}"])
    assert (
        "warning: the budget (4 iterations) is shorter than the evaluation interval"
        in capsys.readouterr().out
    )
    with (run_dir / "test_curve.csv").open() as handle:
        curve = list(csv.DictReader(handle))
    assert len(curve) == 1 and int(curve[0]["transitions"]) == 64  # the end-of-run evaluation
    main(
        [
            *TINY,
            "total_env_steps=32",
            "eval_every_episodes=200",
            f"run_dir={run_dir}",
            "overwrite=true",
        ]
    )
    with (run_dir / "metrics.csv").open() as handle:
        iterations = [int(row["iteration"]) for row in csv.DictReader(handle)]
    assert iterations == [1, 2]  # the new run's rows only
    saved = checkpoint.load_run_config(run_dir)
    assert saved.total_env_steps == 32 and saved.overwrite is False
    assert (
        dataclasses.asdict(
            checkpoint.LoopState.from_json(json.loads((run_dir / "loop_state.json").read_text()))
        )["transitions"]
        == 32
    )


# Evaluations every 3 iterations of the 10 (tiny: 4 episodes of ~12 steps, 16 transitions per
# iteration), and no latest checkpoint before the run's end (its wait would raise first).
FEW_CHECKPOINTS = [*TINY, "checkpoint_every_iterations=1000", "checkpoint_every_seconds=1e6"]


def _failing_best_writes(monkeypatch) -> list[int]:
    """checkpoint.save_best raising OSError (it runs on the driver's writer thread); returns the
    steps it was asked to write."""
    steps: list[int] = []

    def save_best(run_dir, step, actor_params, info):
        steps.append(step)
        raise OSError("disk full")

    monkeypatch.setattr(checkpoint, "save_best", save_best)
    return steps


def test_the_error_that_ended_the_loop_is_raised_with_the_failed_best_write_noted(
    tmp_path, monkeypatch
):
    steps = _failing_best_writes(monkeypatch)
    curve_row = run_log.RunLog.row

    def row(self, table, values):
        # The second periodic evaluation fails after the first one's best write was queued.
        if table == "test_curve" and (tmp_path / "test_curve.csv").exists():
            raise RuntimeError("the loop's own error")
        curve_row(self, table, values)

    monkeypatch.setattr(run_log.RunLog, "row", row)
    with pytest.raises(RuntimeError, match="the loop's own error") as err:
        train_single(compose_run_config(FEW_CHECKPOINTS), tmp_path)
    assert steps == [3]  # the write was waited for before the error left
    assert err.value.__notes__ == ["writing the best checkpoint also failed: OSError('disk full')"]


def test_a_failed_best_write_alone_stops_the_run_at_its_end(tmp_path, monkeypatch):
    steps = _failing_best_writes(monkeypatch)
    with pytest.raises(OSError, match="disk full"):
        train_single(compose_run_config(FEW_CHECKPOINTS), tmp_path)
    assert steps and not (tmp_path / checkpoint.LOOP_STATE_FILE).exists()  # no latest after it


@pytest.mark.parametrize("target_battery, stops_early", [(140.0, False), (160.0, True)])
def test_a_run_at_its_target_success_stops_only_within_its_target_battery(
    tmp_path, capsys, monkeypatch, target_battery, stops_early
):
    """Every periodic evaluation is made to report 100% success at battery 150 (the real
    evaluation runs; its success and battery are replaced): under a battery target below 150
    the run says at each evaluation why it goes on and spends its budget; under one above, it
    stops at its first evaluation."""
    from quadnav_jax.train import main
    from quadnav_jax.training.programs import RunPrograms

    evaluate = RunPrograms.evaluate_policy

    def every_flight_reaches_the_goal_at_150(self, actor_params, eval_key):
        return dict(evaluate(self, actor_params, eval_key), eval_success=1.0, eval_battery=150.0)

    monkeypatch.setattr(RunPrograms, "evaluate_policy", every_flight_reaches_the_goal_at_150)
    run_dir = tmp_path / "run"
    budget = 320  # 20 iterations of 8 envs x 2 steps; episodes end within 12 steps
    main(
        [
            *TINY,
            f"total_env_steps={budget}",
            "eval_every_episodes=8",
            f"target_battery={target_battery}",
            f"run_dir={run_dir}",
        ]
    )
    printed = capsys.readouterr().out
    with (run_dir / "test_curve.csv").open() as handle:
        transitions = [int(row["transitions"]) for row in csv.DictReader(handle)]
    waited = f"(above target_battery={target_battery:g}: training goes on)"
    if stops_early:
        assert len(transitions) == 1 and transitions[0] < budget
        assert waited not in printed
    else:
        assert len(transitions) > 1 and transitions[-1] == budget
        assert printed.count(waited) == len(transitions)
