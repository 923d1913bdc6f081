"""Which evaluation's actor a run keeps (`best_actor_by`), against an independent reference:
Python's own ordering of (success, -battery, return) tuples, where `max` keeps the first of equal
keys, and the plain argmax of the return; the same rule traced under jit, in make_train's scan
and in the Python loop's best.json. Which evaluation stops the Python loop early, case by case."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import ConfigError
from quadnav_jax.training.selection import (
    NO_EVALUATION,
    best_evaluation_index,
    improves,
    reaches_target,
)


def random_curve(rng: np.random.Generator, length: int) -> dict[str, np.ndarray]:
    """A curve of evaluations of 4 episodes with many ties in success and battery, as a coarse
    grid of success rates gives; an evaluation without a success has battery 0."""
    success = rng.integers(0, 5, length) / 4
    battery = np.where(success > 0, rng.choice([135.0, 140.0, 160.0], length), 0.0)
    return dict(
        eval_success=success.astype(np.float32),
        eval_battery=battery.astype(np.float32),
        eval_return=rng.normal(size=length).astype(np.float32),
    )


def reference_index(curve: dict[str, np.ndarray]) -> int:
    keys = [
        (float(s), -float(b), float(r))
        for s, b, r in zip(curve["eval_success"], curve["eval_battery"], curve["eval_return"])
    ]
    return max(range(len(keys)), key=keys.__getitem__)


@pytest.mark.parametrize("seed", range(20))
def test_success_then_battery_then_return_is_tuple_order(seed):
    curve = random_curve(np.random.default_rng(seed), 12)
    assert best_evaluation_index("success_battery", curve) == reference_index(curve)
    assert best_evaluation_index("return", curve) == int(np.argmax(curve["eval_return"]))


def test_a_cheaper_flight_at_equal_success_wins_over_a_higher_return():
    best = dict(eval_success=1.0, eval_battery=150.3, eval_return=50.9)
    cheaper = dict(eval_success=1.0, eval_battery=138.4, eval_return=50.6)
    assert improves("success_battery", cheaper, best)
    assert not improves("return", cheaper, best)
    # A higher success always wins, whatever it costs.
    assert improves(
        "success_battery", dict(best, eval_success=1.0), dict(cheaper, eval_success=0.95)
    )


def test_every_first_evaluation_improves_on_none():
    for summary in (
        dict(eval_success=0.0, eval_battery=0.0, eval_return=-40.0),
        dict(eval_success=1.0, eval_battery=140.0, eval_return=50.0),
    ):
        for rule in ("success_battery", "return"):
            assert improves(rule, summary, NO_EVALUATION)


def test_the_traced_rule_is_the_python_rule():
    rng = np.random.default_rng(0)
    traced = jax.jit(lambda new, best: improves("success_battery", new, best))
    for _ in range(30):
        curve = random_curve(rng, 2)
        new, best = ({name: values[i] for name, values in curve.items()} for i in (0, 1))
        expected = improves(
            "success_battery",
            {name: float(value) for name, value in new.items()},
            {name: float(value) for name, value in best.items()},
        )
        as_jax = {name: jnp.asarray(value) for name, value in new.items()}
        assert bool(traced(as_jax, {name: jnp.asarray(v) for name, v in best.items()})) == expected


def test_an_unknown_rule_is_refused():
    with pytest.raises(ConfigError, match="best_actor_by"):
        compose_run_config(["best_actor_by=battery"])
    with pytest.raises(ValueError, match="best_actor_by"):
        improves("battery", NO_EVALUATION, NO_EVALUATION)


def test_goal_a_weighs_battery_and_preset_paper_keeps_the_return():
    """Goal A ranks its actors by success, then battery; the agent without the battery, every
    other experiment and preset=paper (whatever the experiment chose) by the return."""
    assert compose_run_config(["experiment=goalA"]).best_actor_by == "success_battery"
    for experiment in ("goalA_nobattery", "goalB"):
        assert compose_run_config([f"experiment={experiment}"]).best_actor_by == "return"
    for experiment in ("goalA", "goalA_nobattery"):
        paper = compose_run_config([f"experiment={experiment}", "preset=paper"])
        assert paper.best_actor_by == "return"


@pytest.mark.parametrize(
    "target_success, target_battery, success, battery, stops",
    [
        (1.0, 0.0, 1.0, 193.6, True),  # success alone: the first 100% evaluation, however costly
        (1.0, 140.0, 1.0, 193.6, False),
        (1.0, 140.0, 1.0, 140.0, True),  # at most the target
        (1.0, 140.0, 1.0, 137.5, True),
        (1.0, 140.0, 0.95, 137.5, False),  # too few reached the goal
        (0.9, 140.0, 0.95, 137.5, True),
        (0.0, 140.0, 1.0, 137.5, False),  # target_success=0: never before the budget
    ],
)
def test_which_evaluation_stops_training(target_success, target_battery, success, battery, stops):
    summary = dict(eval_success=success, eval_battery=battery, eval_return=0.0)
    assert reaches_target(target_success, target_battery, summary) is stops


def test_goal_a_stops_on_a_cheap_flight_and_the_others_on_success():
    """Goal A's early stop asks for a flight within 3% of the straight line's 135.9; the agent
    without the battery, every other experiment and preset=paper stop on success alone."""
    assert compose_run_config(["experiment=goalA"]).target_battery == 140.0
    for experiment in ("goalA_nobattery", "goalB", "anygoal"):
        assert compose_run_config([f"experiment={experiment}"]).target_battery == 0.0
    assert compose_run_config(["experiment=goalA", "preset=paper"]).target_battery == 0.0
