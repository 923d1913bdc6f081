"""What the driver does for compile speed (runtime.py's fast-compile options, the finiteness check
inside the block) changes how XLA compiles, never what a program computes."""

import jax
import jax.numpy as jnp
import numpy as np

from quadnav_jax.agents import Hyperparams
from quadnav_jax.cli import compose_run_config
from quadnav_jax.runtime import fast_compile_options
from quadnav_jax.training.driver import with_finiteness_check
from quadnav_jax.training.loop import make_train_fns, split_seed_key


def _leaves_equal(a, b) -> bool:
    return all(
        np.array_equal(np.asarray(x), np.asarray(y))
        for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True)
    )


def test_init_compiled_fast_is_bit_identical_to_jit():
    """The driver's init (goal A's full sizes, rigid) with the fast options, for three seeds.
    (The evaluation is compiled with XLA's defaults: with the fast options a trained-looking
    actor's returns differ in their last bit.)"""
    config = compose_run_config(["experiment=goalA", "env.physics=rigid"])
    fns = make_train_fns(config)
    hparams = Hyperparams.from_config(config.agent)
    options = fast_compile_options("cpu")
    assert options  # on a CPU there is something to switch
    init = jax.jit(fns.init)
    fast = None
    for seed in (0, 3, 7):
        key, _ = split_seed_key(jax.random.PRNGKey(seed))
        fast = fast or init.lower(key, hparams).compile(options)
        assert _leaves_equal(init(key, hparams), fast(key, hparams))


def test_no_options_off_the_cpu():
    assert fast_compile_options("gpu") == {} and fast_compile_options("tpu") == {}


def test_the_block_with_its_finiteness_check_trains_bit_identically():
    """Ten iterations (learning from the fourth) of the checked block against the plain block:
    the same carry and totals to the bit, and the check flags a non-finite parameter."""
    config = compose_run_config(["experiment=goalA", "preset=tiny", "env.physics=rigid"])
    fns = make_train_fns(config)
    init = jax.jit(fns.init)
    key, _ = split_seed_key(jax.random.PRNGKey(5))
    count = np.int32(10)
    plain_carry, plain_totals = jax.jit(fns.run_iterations)(init(key), count)
    checked = jax.jit(with_finiteness_check(fns.run_iterations))
    carry, (totals, finite) = checked(init(key), count)
    assert float(plain_totals["updating"]) > 0  # the updates ran, not only the env steps
    assert _leaves_equal(plain_carry, carry) and _leaves_equal(plain_totals, totals)
    assert {k: bool(v) for k, v in finite.items()} == {
        "actor parameters": True,
        "critic parameters": True,
    }
    start = init(key)
    bias = start.learner.actor_params["params"]["output"]["bias"]
    poisoned = start.replace(
        learner=start.learner.replace(
            actor_params=jax.tree_util.tree_map(
                lambda x: x.at[0].set(jnp.nan) if x is bias else x, start.learner.actor_params
            )
        )
    )
    _, (_, finite) = checked(poisoned, np.int32(0))
    assert not bool(finite["actor parameters"]) and bool(finite["critic parameters"])
