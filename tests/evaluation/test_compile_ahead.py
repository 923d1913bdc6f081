"""An evaluation compiled ahead (`compile_evaluation_ahead`: training compiles its final
comparison this way while it trains) serves the later call without a compile and with the
jitted program's very results; a job that has not started when the call comes is cancelled (the
call compiles its own, the job then does nothing); a job that failed is reported and the call
compiles its own."""

from __future__ import annotations

import importlib
import threading

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from quadnav_jax.agents import Actor
from quadnav_jax.config import EnvConfig, RunConfig, replace
from quadnav_jax.controller_registry import build_controllers, policy_controller
from quadnav_jax.envs import QuadNavEnv
from quadnav_jax.evaluation.evaluator import compile_evaluation_ahead, evaluate_controllers

EPISODES = 4
STEPS = 40
evaluator = importlib.import_module("quadnav_jax.evaluation.evaluator")
COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"
compiles: list[str] = []
jax.monitoring.register_event_duration_secs_listener(
    lambda event, duration, **_: compiles.append(event) if event == COMPILE_EVENT else None
)


@pytest.fixture(scope="module")
def env() -> QuadNavEnv:
    return QuadNavEnv(EnvConfig(physics="rigid", max_episode_steps=STEPS))


@pytest.fixture(scope="module")
def controllers(env):
    """PID1 (stateful), the straight line and a random actor, built as the final comparison
    builds them (the registry; the actor through `policy_controller`)."""
    classical = build_controllers(
        ["pid1", "straight_line"], replace(RunConfig(), env=env.config), env
    )
    actor = Actor(hidden_sizes=(16,), action_dim=3).init(
        jax.random.PRNGKey(3), jnp.zeros(env.observation_size)
    )
    return {**classical, "agent": policy_controller(actor, env.config, env)}


def shapes_only(controllers):
    """The controllers with their parameters as shapes and dtypes (the actor before training)."""
    return {
        name: c._replace(
            params=jax.tree.map(lambda x: jax.ShapeDtypeStruct(np.shape(x), x.dtype), c.params)
        )
        for name, c in controllers.items()
    }


def jitted(env, controllers, key, episodes):
    """The program `evaluate_controllers` runs when nothing was compiled ahead."""
    static, params = evaluator.program_arguments(controllers)
    return evaluator.evaluation_program(env, static, params, key, episodes, STEPS)


def assert_same(a, b):
    for name in b:
        for field in b[name].__dataclass_fields__:
            np.testing.assert_array_equal(  # NaN (electrical energy under eq. 3) equals NaN
                np.asarray(getattr(a[name], field)), np.asarray(getattr(b[name], field)), field
            )


def test_compiled_ahead_serves_the_call_without_a_compile(env, controllers):
    key = jax.random.PRNGKey(11)
    job = compile_evaluation_ahead(env, shapes_only(controllers), key, EPISODES)
    worker = threading.Thread(target=job)
    worker.start()
    worker.join()
    before = len(compiles)
    served = evaluate_controllers(env, controllers, key, num_episodes=EPISODES)
    assert len(compiles) == before and job.served == 1
    assert_same(served, jitted(env, controllers, key, EPISODES))


def test_a_job_not_started_is_cancelled_and_the_call_compiles(env, controllers):
    key = jax.random.PRNGKey(12)
    episodes = EPISODES + 1  # a program of its own
    job = compile_evaluation_ahead(env, shapes_only(controllers), key, episodes)
    before = len(compiles)
    result = evaluate_controllers(env, controllers, key, num_episodes=episodes)
    assert len(compiles) > before and job.served == 0
    after = len(compiles)
    job()  # the worker gets to it now: nothing left to do
    assert len(compiles) == after
    assert_same(result, jitted(env, controllers, key, episodes))


class _LoweringFails:
    """evaluation_program, but its AOT lowering raises."""

    def __init__(self, program):
        self.program = program

    def lower(self, *args):
        raise RuntimeError("no lowering today")

    def __call__(self, *args):
        return self.program(*args)


def test_a_failed_compile_is_reported_and_the_call_compiles(env, controllers, monkeypatch, capsys):
    key = jax.random.PRNGKey(13)
    episodes = EPISODES + 2
    monkeypatch.setattr(
        evaluator, "evaluation_program", _LoweringFails(evaluator.evaluation_program)
    )
    job = compile_evaluation_ahead(env, shapes_only(controllers), key, episodes)
    job()
    result = evaluate_controllers(env, controllers, key, num_episodes=episodes)
    warning = capsys.readouterr().err
    assert "compiling the evaluation ahead failed" in warning and "no lowering today" in warning
    assert job.served == 0
    assert_same(result, jitted(env, controllers, key, episodes))
