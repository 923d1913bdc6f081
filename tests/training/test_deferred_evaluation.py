"""An evaluation whose program has not compiled yet does not hold training up: the grid's actors
wait and are evaluated in order once it is ready. Two runs of the same seed, one whose
evaluation is always ready and one whose evaluation is never reported ready (so every grid
actor waits until a checkpoint or the budget's end), must log the same evaluations, keep the
same best actor and end on the same final one; only when the run learned each result differs."""

from __future__ import annotations

import csv
import json

import jax
import numpy as np
import pytest
from small_run import TINY_RUN

from quadnav_jax.cli import compose_run_config
from quadnav_jax.training import checkpoint
from quadnav_jax.training.driver import train_single
from quadnav_jax.training.programs import RunPrograms

# preset=tiny on the rigid backend: 320 transitions, an evaluation every 8 expected episodes (4 in
# all with the end's), no latest checkpoint before the end (nothing forces an early wait).
RUN = [
    *TINY_RUN,
    "total_env_steps=320",
    "eval_every_episodes=8",
    "checkpoint_every_iterations=1000",
    "checkpoint_every_seconds=1e6",
]

EVALUATE, RUN_BLOCK = RunPrograms.evaluate_policy, RunPrograms.run_block
"""The real methods (each run's recording wrappers call them, not the other run's wrappers)."""


def _run(tmp_path, monkeypatch, ready: bool, name: str) -> dict:
    """One run with the evaluation reported compiled (`ready`) or never; what it left."""
    calls: list[str] = []  # "block" and "evaluate", in the order the run called them

    def counted(self, actor_params, eval_key):
        calls.append("evaluate")
        return EVALUATE(self, actor_params, eval_key)

    def block(self, carry, count):
        calls.append("block")
        return RUN_BLOCK(self, carry, count)

    monkeypatch.setattr(RunPrograms, "evaluation_compiled", lambda self: ready)
    monkeypatch.setattr(RunPrograms, "evaluate_policy", counted)
    monkeypatch.setattr(RunPrograms, "run_block", block)
    run_dir = tmp_path / name
    state = train_single(compose_run_config(RUN), run_dir)
    with (run_dir / "test_curve.csv").open() as handle:
        curve = [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(handle)]
    best, _ = checkpoint.load_policy(run_dir, "best")
    final, _ = checkpoint.load_policy(run_dir, "final")
    best_info = json.loads((run_dir / checkpoint.BEST_FILE).read_text())
    del best_info["sha256"]  # of the files orbax wrote (their metadata differ between runs)
    return dict(state=state, curve=curve, best=best, final=final, info=best_info, calls=calls)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    monkeypatch = pytest.MonkeyPatch()
    tmp_path = tmp_path_factory.mktemp("deferred")
    try:
        return {
            ready: _run(tmp_path, monkeypatch, ready, f"ready_{ready}") for ready in (True, False)
        }
    finally:
        monkeypatch.undo()


def test_the_same_evaluations_are_logged_in_the_same_order(runs):
    at_once, deferred = runs[True], runs[False]
    assert len(at_once["curve"]) >= 3  # several grid points and the budget's end
    assert deferred["curve"] == at_once["curve"]
    evaluations = [c for c in at_once["calls"] if c == "evaluate"]
    assert len(evaluations) == len(at_once["curve"]) == deferred["calls"].count("evaluate")
    # Evaluated between blocks when ready; when never reported ready, all after the last block.
    assert at_once["calls"][-1] == "evaluate" and "evaluate" in at_once["calls"][:-1]
    last_block = len(deferred["calls"]) - deferred["calls"][::-1].index("block")
    assert deferred["calls"][last_block:] == evaluations
    assert deferred["state"]["evaluations"] == at_once["state"]["evaluations"]


def test_the_same_best_and_final_actors_are_kept(runs):
    at_once, deferred = runs[True], runs[False]
    for which in ("best", "final"):
        leaves = zip(_leaves(at_once[which]), _leaves(deferred[which]), strict=True)
        for a, b in leaves:
            np.testing.assert_array_equal(a, b)
    # Its evaluation, episodes, transitions and iteration (`step`).
    assert deferred["info"] == at_once["info"]


def _leaves(tree) -> list[np.ndarray]:
    return [np.asarray(leaf) for leaf in jax.tree.leaves(tree)]
