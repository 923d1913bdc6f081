"""The substeps of one env are traced once per env object: every program that steps the env (the
training block, the evaluations, the final comparison: here two programs of different batch and
loop shapes) reuses the trace under its own vmap, and MJX's step is traced once, at the backend's
construction. Counted by wrapping the Python functions, i.e. by how often JAX calls them."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from envs_test_utils import nominal_config

import quadnav_jax.envs.quadnav_env as quadnav_env_module
from quadnav_jax.envs import QuadNavEnv
from quadnav_jax.envs.substeps import fly_substeps
from quadnav_jax.physics import mjx_backend


def _two_programs(env: QuadNavEnv) -> None:
    """Lower (trace, no compile) two programs that step `env`: 3 envs once, 5 envs in a scan."""
    keys3 = jax.random.split(jax.random.PRNGKey(0), 3)
    keys5 = jax.random.split(jax.random.PRNGKey(1), 5)

    def one_step(keys):
        states = jax.vmap(env.reset)(keys)
        return jax.vmap(env.step)(states, jnp.zeros((keys.shape[0], 3)))

    def scanned(keys):
        states = jax.vmap(env.reset)(keys)

        def body(states, _):
            return jax.vmap(env.step)(states, jnp.ones((keys.shape[0], 3)) * 0.5), None

        return jax.lax.scan(body, states, None, length=4)[0]

    jax.jit(one_step).lower(keys3)
    jax.jit(scanned).lower(keys5)


def test_mjx_step_and_substeps_are_traced_once_across_programs(monkeypatch):
    counts = {"mjx.step": 0, "substeps": 0}
    real_step, real_substeps = mjx_backend.mjx.step, fly_substeps

    def counting_step(*args, **kwargs):
        counts["mjx.step"] += 1
        return real_step(*args, **kwargs)

    def counting_substeps(*args, **kwargs):
        counts["substeps"] += 1
        return real_substeps(*args, **kwargs)

    monkeypatch.setattr(mjx_backend.mjx, "step", counting_step)
    monkeypatch.setattr(quadnav_env_module, "fly_substeps", counting_substeps)
    env = QuadNavEnv(nominal_config())  # MJX; its backend traces mjx.step once (shape check)
    assert counts == {"mjx.step": 1, "substeps": 0}
    _two_programs(env)
    assert counts == {"mjx.step": 1, "substeps": 1}
    # Another env of the same config has traces of its own (the cache is per env object).
    _two_programs(QuadNavEnv(nominal_config()))
    assert counts == {"mjx.step": 2, "substeps": 2}


def test_jitted_substeps_give_the_unjitted_flight_bit_for_bit():
    """Rigid physics: the env's jitted substeps inside a vmapped program against fly_substeps
    called inline in the same kind of program, over a few control steps."""
    env = QuadNavEnv(nominal_config(physics="rigid"))
    states = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(3), 4))
    commands = jnp.array([[0.5, -0.2, 1.0], [-1.0, 1.0, 0.3], [0.0, 0.0, 0.0], [2.0, 0.1, -0.5]])

    def via_env(quad, command):
        return env._fly(quad, command)

    def inline(quad, command):
        return fly_substeps(
            env.physics,
            env.controller,
            env.energy,
            env.substeps,
            quad.physics,
            quad.controller_integral,
            quad.vehicle,
            quad.battery,
            command,
        )

    a = jax.jit(jax.vmap(via_env))(states.pipeline_state, commands)
    b = jax.jit(jax.vmap(inline))(states.pipeline_state, commands)
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
