"""Which periodic evaluation's actor a run keeps as its best (`RunConfig.best_actor_by`): one rule
for the Python loop (`training.driver`) and the in-graph scan (`training.loop.make_train`); and
which evaluation ends the Python loop early (`RunConfig.target_success`, `target_battery`)."""

from __future__ import annotations

import math
from typing import Any

from quadnav_jax.config.run import BEST_ACTOR_RULES

NO_EVALUATION = dict(eval_success=0.0, eval_battery=math.inf, eval_return=-math.inf)
"""The best before any evaluation: every first evaluation improves on it under either rule."""


def improves(rule: str, summary: dict[str, Any], best: dict[str, Any]) -> Any:
    """Whether the evaluation `summary` beats `best` (both with eval_success, eval_battery and
    eval_return) under `rule`: a Python bool for floats, a traced bool for jax arrays. An
    evaluation without a success has battery 0 (training.loop's evaluate), so among those the
    return decides."""
    higher_return = summary["eval_return"] > best["eval_return"]
    if rule == "return":
        return higher_return
    if rule != "success_battery":
        raise ValueError(f"best_actor_by={rule!r}: expected one of {BEST_ACTOR_RULES}")
    success, best_success = summary["eval_success"], best["eval_success"]
    battery, best_battery = summary["eval_battery"], best["eval_battery"]
    # `|` and `&`, not `or` and `and`: the same expression must trace under jit.
    return (success > best_success) | (
        (success == best_success)
        & ((battery < best_battery) | ((battery == best_battery) & higher_return))
    )


def best_evaluation_index(rule: str, curve: dict[str, Any]) -> int:
    """Index of the evaluation a run keeps as its best, from its curve (eval_return, eval_success
    and eval_battery, one value per evaluation): the first that no later one improves on."""
    best, index = NO_EVALUATION, -1
    for i in range(len(curve["eval_return"])):
        summary = {name: float(curve[name][i]) for name in NO_EVALUATION}
        if improves(rule, summary, best):
            best, index = summary, i
    return index


def reaches_target(target_success: float, target_battery: float, summary: dict[str, Any]) -> bool:
    """Whether the periodic evaluation `summary` ends training early: its success is at least
    `target_success` (> 0), and, where `target_battery` is set (> 0), its episodes that reached
    the goal used at most that much battery on average. Without the battery condition a run
    stops on its first actor to reach the goal, however costly its flight."""
    if target_success <= 0 or summary["eval_success"] < target_success:
        return False
    return target_battery <= 0 or summary["eval_battery"] <= target_battery
