"""agent.actor_lr_final_fraction: the actor's learning rate falls linearly with the budget spent,
checked against the learner run at the hand-computed rate, and frozen once the budget is spent
at a fraction of 0."""

import jax
import numpy as np
import pytest
from small_run import SMALL_RUN

from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import ConfigError
from quadnav_jax.training.loop import make_train_fns

# SMALL_RUN: 12 transitions per iteration, so its budget of 48 is spent after 4 iterations.
ACTOR_LR = 1e-3  # large enough that one update visibly moves the actor


def _fns(*overrides):
    return make_train_fns(
        compose_run_config([*SMALL_RUN, f"agent.actor_lr={ACTOR_LR}", *overrides])
    )


def _leaves(tree):
    return [np.asarray(x) for x in jax.tree_util.tree_leaves(tree)]


def _largest_change(new, old) -> float:
    """The largest absolute difference of any parameter between two parameter trees."""
    return max(
        float(np.max(np.abs(a - b))) for a, b in zip(_leaves(new), _leaves(old), strict=True)
    )


def _iterate(fns, carry, count):
    step = jax.jit(fns.iteration)
    for _ in range(count):
        carry, _ = step(carry)
    return carry


def test_the_rate_at_half_the_budget_is_the_hand_computed_one():
    """From the same carry (6 of 12 vector steps into the budget after the iteration's env steps:
    spent = 0.5), fraction 0.2 updates the actor as a constant rate of ACTOR_LR x (1 - 0.8 x 0.5)."""
    scheduled = _fns("agent.actor_lr_final_fraction=0.2")
    carry = _iterate(scheduled, jax.jit(scheduled.init)(jax.random.PRNGKey(0)), 1)
    after, _ = jax.jit(scheduled.iteration)(carry)

    constant = _fns(f"agent.actor_lr={ACTOR_LR * 0.6}")
    hand = carry.replace(
        learner=carry.learner.replace(
            hparams=carry.learner.hparams.replace(
                actor_lr=np.float32(ACTOR_LR * 0.6), actor_lr_final_fraction=np.float32(1.0)
            )
        )
    )
    expected, _ = jax.jit(constant.iteration)(hand)

    # the actor did update in this iteration
    assert _largest_change(after.learner.actor_params, carry.learner.actor_params) > 1e-6
    for got, want in zip(
        _leaves(after.learner.actor_params), _leaves(expected.learner.actor_params), strict=True
    ):
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-9)
    # The carry keeps the configured rate; the schedule is applied at each update, not stored.
    assert float(after.learner.hparams.actor_lr) == pytest.approx(ACTOR_LR)


def test_fraction_zero_freezes_the_actor_once_the_budget_is_spent():
    fns = _fns("agent.actor_lr_final_fraction=0")
    carry = _iterate(fns, jax.jit(fns.init)(jax.random.PRNGKey(1)), 3)
    spent = _iterate(fns, carry, 2)  # iterations 4 and 5: spent = 1 (clipped past the budget)
    later = _iterate(fns, spent, 1)
    for a, b in zip(
        _leaves(later.learner.actor_params), _leaves(spent.learner.actor_params), strict=True
    ):
        np.testing.assert_array_equal(a, b)
    # the critics still learn
    assert _largest_change(later.learner.critic_params, spent.learner.critic_params) > 0
    # ... while at the default (constant rate) the same iteration moves the actor.
    constant = _fns()
    carry = _iterate(constant, jax.jit(constant.init)(jax.random.PRNGKey(1)), 5)
    moved = _iterate(constant, carry, 1)
    assert _largest_change(moved.learner.actor_params, carry.learner.actor_params) > 0


@pytest.mark.parametrize("value", ["-0.1", "1.5"])
def test_a_fraction_outside_zero_one_is_refused(value):
    with pytest.raises(ConfigError, match="actor_lr_final_fraction"):
        compose_run_config([*SMALL_RUN, f"agent.actor_lr_final_fraction={value}"])
