"""What the driver does for compile speed (runtime.py's fast-compile options and unrolled Threefry
hash, the finiteness check inside the block) changes how XLA compiles, never what a program
computes."""

import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np

from quadnav_jax.agents import Hyperparams
from quadnav_jax.cli import compose_run_config
from quadnav_jax.runtime import FAST_COMPILE_CPU_OPTIONS, fast_compile_options, threefry_unrolled
from quadnav_jax.training.loop import make_train_fns, split_seed_key
from quadnav_jax.training.programs import with_finiteness_check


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
    # `train.main` unrolls the Threefry hash process-wide (runtime.unroll_threefry_on_cpu), and
    # then fast_compile_options gives none; the options stay bit-identical under either hash.
    expected = {} if threefry_unrolled() else FAST_COMPILE_CPU_OPTIONS
    assert fast_compile_options("cpu") == expected
    options = dict(FAST_COMPILE_CPU_OPTIONS)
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


UNROLLED_THREEFRY_SCRIPT = """
import jax, numpy as np
from quadnav_jax.agents import Hyperparams
from quadnav_jax.cli import compose_run_config
from quadnav_jax.runtime import unroll_threefry_on_cpu
from quadnav_jax.training.loop import make_train_fns, split_seed_key
config = compose_run_config(["experiment=goalA", "preset=tiny", "env.physics=rigid"])
fns = make_train_fns(config)
key, eval_key = split_seed_key(jax.random.PRNGKey(2))
hparams = Hyperparams.from_config(config.agent)

def run():
    carry = jax.jit(fns.init)(key, hparams)
    carry, totals = jax.jit(fns.run_iterations)(carry, np.int32(12))
    evaluation = jax.jit(fns.evaluate_episodes)(carry.learner.actor_params, eval_key)
    return jax.tree_util.tree_leaves((carry, totals, evaluation)), float(totals["updating"])

rolled, updating = run()
jax.clear_caches()
unroll_threefry_on_cpu()
lowered = jax.jit(fns.init).lower(key, hparams).as_text()
unrolled, _ = run()
same = all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in zip(rolled, unrolled, strict=True))
print(updating, "stablehlo.while" in lowered, same)
"""


def test_unrolled_threefry_trains_bit_identically():
    """Init, twelve iterations (learning from the third) and an evaluation with JAX's rolled CPU
    hash, then again with runtime.unroll_threefry_on_cpu (in a process of their own: the lowering
    is process-wide): every leaf of the carry, the totals and the episodes the same to the bit,
    and the unrolled init has no loop left."""
    result = subprocess.run(
        [sys.executable, "-c", UNROLLED_THREEFRY_SCRIPT],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    updating, init_has_loops, same = result.stdout.split()
    assert float(updating) > 0 and init_has_loops == "False" and same == "True"
