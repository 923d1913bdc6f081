"""The periodic evaluation only watches training: `make_train` on two evaluation grids that split
the same iterations into different blocks trains the very same learner, bit for bit. So a grid
changes when a solve is seen and which actor is kept as the best, never the training itself
(BENCHMARKS.md: a coarse grid can miss an actor that reaches 100% between its points)."""

import jax
import numpy as np

from quadnav_jax.cli import compose_run_config
from quadnav_jax.training.loop import in_graph_schedule, make_train, make_train_fns

TINY = ["experiment=goalA", "preset=tiny", "env.physics=rigid", "total_env_steps=192"]


def test_two_evaluation_grids_train_the_same_learner():
    runs = {}
    for every in (4, 8):  # episodes of the expected length between evaluations
        config = compose_run_config([*TINY, f"eval_every_episodes={every}"])
        interval, evaluations = in_graph_schedule(
            config, make_train_fns(config).transitions_per_iteration
        )
        runs[every] = (
            interval,
            evaluations,
            jax.device_get(jax.jit(make_train(config))(jax.random.PRNGKey(5))),
        )
    (fine_interval, fine_evals, fine), (coarse_interval, coarse_evals, coarse) = runs[4], runs[8]
    # Different blocks, the same iterations in all.
    assert fine_interval != coarse_interval and fine_evals != coarse_evals
    assert fine_interval * fine_evals == coarse_interval * coarse_evals
    assert fine["episodes"] == coarse["episodes"] > 0
    for name in ("final_actor_params", "final_critic_params"):
        for a, b in zip(jax.tree.leaves(fine[name]), jax.tree.leaves(coarse[name])):
            np.testing.assert_array_equal(a, b, err_msg=name)
