"""The jitted training blocks: no retrace, no key reuse, replay tuples, vmapped seeds, one driver."""

import csv
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from small_run import SMALL_RUN

from quadnav_jax.cli import compose_run_config
from quadnav_jax.training.driver import train_single
from quadnav_jax.training.loop import (
    eval_interval_iterations,
    expected_episode_steps,
    make_train,
    make_train_fns,
)
from quadnav_jax.training.selection import best_evaluation_index

SMALL = [*SMALL_RUN, "eval_episodes=2", "eval_every_episodes=2"]


@pytest.fixture(scope="module")
def config():
    return compose_run_config(SMALL)


def test_no_retrace_and_no_key_reuse(config):
    fns = make_train_fns(config)
    traces = []

    def counted(carry):
        traces.append(1)
        return fns.iteration(carry)

    with jax.debug_key_reuse(True):
        carry = jax.jit(fns.init)(jax.random.PRNGKey(0))
        step = jax.jit(counted, donate_argnums=0)
        for _ in range(4):
            carry, metrics = step(carry)
    assert len(traces) == 1
    assert float(metrics["updating"]) == 1.0  # learning started once enough transitions came in
    assert int(carry.vector_steps) == 12


def test_replay_holds_true_final_observation(config):
    """Episodes end every 6 steps (time limit): the stored next_obs of a truncated step is the
    pre-reset observation, and the truncation is not a terminal."""
    fns = make_train_fns(config)
    carry = jax.jit(fns.init)(jax.random.PRNGKey(1))
    step = jax.jit(fns.iteration)
    for _ in range(3):
        carry, _ = step(carry)
    experience = jax.device_get(carry.buffer.experience)
    filled = int(carry.buffer.current_index)
    ends = experience.episode_end[:, :filled] > 0
    assert ends.any()
    np.testing.assert_array_equal(experience.terminal[:, :filled][ends], 0.0)  # time limits only
    nxt = experience.next_obs[:, :filled]
    obs = experience.obs[:, :filled]
    # Within an episode next_obs[t] == obs[t+1]; at an episode end obs[t+1] is the new start.
    for env in range(nxt.shape[0]):
        for t in range(filled - 1):
            if ends[env, t]:
                assert np.linalg.norm(obs[env, t + 1, :3] - nxt[env, t, :3]) > 1e-3
                assert obs[env, t + 1, 6] == config.env.battery_capacity
            else:
                np.testing.assert_allclose(obs[env, t + 1], nxt[env, t], rtol=1e-6)


def test_vmapped_seeds_train_independently(config):
    train = jax.jit(jax.vmap(make_train(config)))
    out = train(jax.random.split(jax.random.PRNGKey(0), 2))
    leaf = jax.tree_util.tree_leaves(out["final_actor_params"])[0]
    assert leaf.shape[0] == 2
    assert not np.allclose(leaf[0], leaf[1])
    assert out["curve"]["eval_return"].shape[0] == 2


def test_blocks_of_any_length_are_one_program(config):
    """`run_iterations(carry, n)` takes n traced: 1 + 3 iterations equal 4, from one compile, and
    equal four calls of the bare iteration."""
    fns = make_train_fns(config)
    carry = jax.jit(fns.init)(jax.random.PRNGKey(5))
    block = jax.jit(fns.run_iterations)
    split, totals_a = block(carry, jnp.int32(1))
    split, totals_b = block(split, jnp.int32(3))
    whole, totals = block(carry, jnp.int32(4))
    assert block._cache_size() == 1
    step = jax.jit(fns.iteration)
    stepped, episodes = carry, 0
    for _ in range(4):
        stepped, metrics = step(stepped)
        episodes += int(metrics["episodes"])
    assert int(whole.learner.step) > 0  # updates ran
    assert (
        float(totals["episodes"]) == float(totals_a["episodes"] + totals_b["episodes"]) == episodes
    )
    for a, b, c in zip(
        jax.tree_util.tree_leaves(split.learner),
        jax.tree_util.tree_leaves(whole.learner),
        jax.tree_util.tree_leaves(stepped.learner),
    ):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(np.asarray(a), np.asarray(c), rtol=1e-5, atol=1e-6)


def test_python_loop_and_in_graph_train_are_one_driver(tmp_path):
    """`train seed=s` (the Python loop: blocks, then the evaluation, checkpoints around them) and
    `make_train`'s in-graph scan evaluate on one grid with one key: the same curve and best actor."""
    config = compose_run_config(
        SMALL
        + [
            "eval_every_episodes=4",
            "seed=3",
            "progress_bar=false",
            f"run_dir={tmp_path}",
            "checkpoint_every_iterations=3",
        ]
    )
    per_iteration = config.num_envs * config.env_steps_per_iteration
    assert (
        eval_interval_iterations(config, per_iteration) == 2
    )  # 4 episodes of 6 steps, 12 per iteration
    result = train_single(config, tmp_path)
    out = jax.device_get(jax.jit(make_train(config))(jax.random.PRNGKey(config.seed)))
    with (tmp_path / "test_curve.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert result["evaluations"] == len(rows) == len(out["curve"]["eval_return"]) == 2
    for row, episodes, transitions, eval_return, success in zip(
        rows,
        out["curve"]["episodes"],
        out["curve"]["transitions"],
        out["curve"]["eval_return"],
        out["curve"]["eval_success"],
    ):
        assert int(row["episodes"]) == int(episodes) and int(row["transitions"]) == int(transitions)
        np.testing.assert_allclose(float(row["return_mean"]), eval_return, rtol=1e-4, atol=1e-4)
        assert float(row["success_rate"]) == float(success)
    best = json.loads((tmp_path / "best.json").read_text())
    np.testing.assert_allclose(best["eval_return"], out["best_eval_return"], rtol=1e-4, atol=1e-4)
    # Both drivers keep the evaluation that the rule picks from the curve.
    index = best_evaluation_index(config.best_actor_by, out["curve"])
    for name in ("eval_return", "eval_success", "eval_battery"):
        np.testing.assert_allclose(best[name], out["curve"][name][index], rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(out[f"best_{name}"], out["curve"][name][index], rtol=1e-6)
    loop_state = json.loads((tmp_path / "loop_state.json").read_text())
    assert loop_state["iteration"] == 4 and loop_state["checkpoint_step"] == 4


def test_evaluation_grid_follows_the_episode_length():
    """The expected episode is the straight flight to the farthest goal at the velocity limit
    (per axis), capped by the time limit: goal A is 10 s (40 steps of 0.25 s), goal B 10 s too,
    at 2 m/s half of that, and a 30-step time limit caps it."""
    goal_a = compose_run_config(["experiment=goalA"])
    assert expected_episode_steps(goal_a.env) == 40
    fast = compose_run_config(["experiment=goalA", "env.velocity_limit=[2.0,2.0,2.0]"])
    assert expected_episode_steps(fast.env) == 20
    capped = compose_run_config(["experiment=goalA", "env.max_episode_steps=30"])
    assert expected_episode_steps(capped.env) == 30
    # Uniform goals: the farthest corner of the region, (12, 12) from the start, 12 s.
    anygoal = compose_run_config(["experiment=anygoal"])
    assert expected_episode_steps(anygoal.env) == min(anygoal.env.max_episode_steps, 48)
    per_iteration = goal_a.num_envs * goal_a.env_steps_per_iteration
    assert eval_interval_iterations(goal_a, per_iteration) == round(
        goal_a.eval_grid.every_episodes * 40 / per_iteration
    )


def test_evaluation_grid_defaults_follow_the_physics():
    """Left at 0, the grid is the physics' (100 episodes and 50 per evaluation for rigid, 400 and
    20 for MJX); a value given wins; goal A's rigid interval is 100 x 40 / 256 -> 16 iterations
    at 64 envs x 4 steps; a negative value is refused."""
    from quadnav_jax.config import ConfigError

    rigid = compose_run_config(["experiment=goalA", "env.physics=rigid"])
    mjx = compose_run_config(["experiment=goalA", "env.physics=mjx"])
    assert (rigid.eval_every_episodes, rigid.eval_episodes) == (0, 0)
    assert tuple(rigid.eval_grid) == (100, 50) and tuple(mjx.eval_grid) == (400, 20)
    assert eval_interval_iterations(rigid, 64 * 4) == 16
    given = compose_run_config(["experiment=goalA", "env.physics=rigid", "eval_episodes=7"])
    assert tuple(given.eval_grid) == (100, 7)
    paper = compose_run_config(["experiment=goalA", "env.physics=rigid", "preset=paper"])
    assert tuple(paper.eval_grid) == (50, 10)
    with pytest.raises(ConfigError, match="eval_every_episodes"):
        compose_run_config(["experiment=goalA", "eval_every_episodes=-1"])
