"""Analytic policy gradients: a tiny budget lowers the cost of a random actor on held-out
episodes, and the run directory it writes is what `load_policy` (controllers `agent` and
`agent_final`) reads."""

from __future__ import annotations

import json

import jax
import numpy as np

from quadnav_jax.agents.policy import make_policy_controller
from quadnav_jax.cli import compose_run_config
from quadnav_jax.differentiable import apg
from quadnav_jax.differentiable.apg_learner import evaluate_cost, init_actor, train_apg
from quadnav_jax.differentiable.flight import flight_env
from quadnav_jax.training.checkpoint import load_policy, load_run_config, save_best, save_run_config

ITERATIONS = 60
HORIZON = 16
NUM_ENVS = 32
EVAL_STEPS = 60  # held-out episode length: straight-line flight reaches goal A in ~40 steps


def test_apg_lowers_the_cost_and_the_run_dir_loads(tmp_path, record_property):
    # The rigid backend: contact-free in flight and cheap to compile on 2 CPU cores.
    run_config = compose_run_config(
        [
            "experiment=goalA",
            "env.physics=rigid",
            f"apg.iterations={ITERATIONS}",
            f"apg.horizon={HORIZON}",
            f"apg.num_envs={NUM_ENVS}",
            "apg.lr=1e-3",
            f"apg.eval_every={ITERATIONS}",
        ]
    )
    seed = jax.random.PRNGKey(0)
    evaluations = []
    actor, history = train_apg(
        run_config, key=seed, on_evaluation=lambda i, params, row: evaluations.append(i) or False
    )
    assert len(history) == ITERATIONS and evaluations == [ITERATIONS - 1]
    assert all(np.isfinite(row["cost"]) and row["finite"] == 1.0 for row in history)

    env = flight_env(run_config.env)
    held_out = jax.random.PRNGKey(12345)  # episodes never seen in training
    random_actor = init_actor(jax.random.split(seed)[0], run_config)  # train_apg's initial actor
    progress_cost = run_config.apg.progress_cost
    before = evaluate_cost(
        env, run_config.env, random_actor, held_out, 8, EVAL_STEPS, progress_cost
    )
    after = evaluate_cost(env, run_config.env, actor, held_out, 8, EVAL_STEPS, progress_cost)
    print(f"\nheld-out before {before}\nheld-out after  {after}")
    record_property("held_out_cost_random", round(before["cost"], 2))
    record_property("held_out_cost_apg", round(after["cost"], 2))
    assert after["cost"] < before["cost"] - 20.0
    assert after["final_distance"] < before["final_distance"] - 5.0

    save_run_config(tmp_path, run_config)
    save_best(tmp_path, ITERATIONS - 1, actor, {"learner": "apg"})
    loaded, loaded_config = load_policy(tmp_path)
    assert loaded_config == run_config
    assert jax.tree_util.tree_structure(loaded) == jax.tree_util.tree_structure(actor)
    for a, b in zip(jax.tree_util.tree_leaves(loaded), jax.tree_util.tree_leaves(actor)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    obs = env.reset(held_out).obs
    controller = make_policy_controller(loaded, loaded_config.env, env)
    action, _ = controller.act(controller.params, obs, (), held_out)
    assert action.shape == (3,) and np.all(np.abs(np.asarray(action)) <= 1.0)


def test_main_saves_the_final_actor_beside_the_best(tmp_path):
    """The command line saves checkpoints/final: the parameters of an uninterrupted `train_apg`
    on the same config and key, with the last evaluation's numbers in final.json; the final
    comparison flies it as `agent_final` beside the best `agent`."""
    out = tmp_path / "apg"
    iterations = 3
    record = apg.main(
        [
            "experiment=goalA",
            "env.physics=rigid",
            f"apg.iterations={iterations}",
            "apg.horizon=4",
            "apg.num_envs=4",
            "apg.eval_every=1",
            "apg.eval_episodes=2",
            "final_eval_episodes=2",
            f"out={out}",
        ]
    )
    final_info = json.loads((out / "final.json").read_text())
    assert final_info["step"] == final_info["iteration"] == iterations - 1
    assert record["final"] == record["evaluations"][-1]
    assert final_info["success_rate"] == record["evaluations"][-1]["success_rate"]
    assert final_info["battery_used_mean"] == record["evaluations"][-1]["battery_used_mean"]

    run_config = load_run_config(out)
    reference, _ = train_apg(run_config, jax.random.PRNGKey(run_config.seed))
    final, _ = load_policy(out, "final")
    assert jax.tree_util.tree_structure(final) == jax.tree_util.tree_structure(reference)
    for a, b in zip(jax.tree_util.tree_leaves(final), jax.tree_util.tree_leaves(reference)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    report = json.loads((out / "final_eval.json").read_text())
    assert list(report["controllers"]) == ["pid1", "pid2", "straight_line", "agent", "agent_final"]
