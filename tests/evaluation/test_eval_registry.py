"""Controller registry: name errors, tuned PID gains, and the learned-policy observation adapters."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from quadnav_jax import controller_registry as registry
from quadnav_jax.agents import Actor, actor_critic, policy_apply
from quadnav_jax.config import AgentConfig, ConfigError, EnvConfig, RunConfig, replace
from quadnav_jax.control.baselines import PID2, make_pid_controller, pid_gains
from quadnav_jax.controller_registry import (
    CONTROLLER_NAMES,
    build_controllers,
    load_pid_gains,
    make_observation_adapter,
    make_policy_controller,
)
from quadnav_jax.envs import QuadNavEnv
from quadnav_jax.training import checkpoint

# The rigid backend builds in a fraction of a second and none of these tests steps physics.
EVAL_CONFIG = EnvConfig(physics="rigid")
NOBATTERY_CONFIG = replace(
    EVAL_CONFIG, observe_battery=False, battery_terminal=False, battery_in_reward=False
)


@pytest.fixture(scope="module")
def env() -> QuadNavEnv:
    return QuadNavEnv(EVAL_CONFIG)


def tiny_actor(obs_dim: int, seed: int = 0):
    """A randomly initialised actor (one hidden layer of 8), standing in for a trained one; the
    learners' own Actor (what actor_critic.init builds), without the critics and optimiser states."""
    return Actor(hidden_sizes=(8,), action_dim=3).init(jax.random.PRNGKey(seed), jnp.zeros(obs_dim))


OBS7 = jnp.array([1.0, -2.0, 3.0, -10.0, 10.0, 3.0, 150.0])


def test_unknown_controller_lists_valid_choices():
    with pytest.raises(ConfigError) as err:
        build_controllers(["pid1", "pid_3"], RunConfig(), env=None)
    message = str(err.value)
    assert "pid_3" in message and all(name in message for name in CONTROLLER_NAMES)
    with pytest.raises(ConfigError, match="more than once"):
        build_controllers(["pid1", "pid1"], RunConfig(), env=None)


def test_classical_controllers_always_available(env):
    controllers = build_controllers(["pid1", "pid2", "straight_line"], RunConfig(), env)
    assert list(controllers) == ["pid1", "pid2", "straight_line"]
    action, _ = controllers["straight_line"].act((), OBS7, (), jax.random.PRNGKey(0))
    # Along the line to the goal (error [-11, 12, 0]), the fastest axis at the limit.
    np.testing.assert_allclose(action, [-11.0 / 12.0, 1.0, 0.0], atol=1e-6)


def test_pid_tuned_missing_file_names_the_command(tmp_path):
    with pytest.raises(FileNotFoundError) as err:
        load_pid_gains(tmp_path / "pid_tuned_goalA.json", RunConfig(name="goalA"))
    assert "python -m quadnav_jax.differentiable.tune_pid experiment=goalA out=" in str(err.value)
    assert (
        registry.pid_tuned_path(RunConfig(name="goalB")).as_posix()
        == "results/pid_tuned_goalB.json"
    )


def test_pid_tuned_loads_gains(tmp_path, env):
    gains = pid_gains(**PID2, ki_xy=0.01, ki_z=0.02)
    path = tmp_path / "gains.json"
    path.write_text(
        json.dumps({k: np.asarray(getattr(gains, k)).tolist() for k in ("kp", "ki", "kd")})
    )
    tuned = build_controllers(["pid_tuned"], RunConfig(), env, pid_tuned_file=path)["pid_tuned"]
    reference = make_pid_controller(gains, env.velocity_limit, env.config.control_period)
    state = tuned.init_state(OBS7)
    moved = OBS7.at[0].add(0.3)
    for controller in (tuned, reference):
        np.testing.assert_allclose(controller.params.ki, gains.ki)
    np.testing.assert_allclose(
        tuned.act(tuned.params, moved, state, None)[0],
        reference.act(reference.params, moved, reference.init_state(OBS7), None)[0],
        rtol=1e-6,
    )
    path.write_text(json.dumps({"kp": [1, 2], "ki": [0, 0, 0], "kd": [0, 0, 0]}))
    with pytest.raises(ConfigError, match="kp"):
        load_pid_gains(path)


@pytest.fixture(scope="module")
def learner_actor():
    """The actor of a freshly initialised learner (two critics, as TD3) on the 6-number no-battery
    observation."""
    agent = AgentConfig(num_critics=2, actor_hidden_sizes=(8,), critic_hidden_sizes=(8,))
    return actor_critic.init(jax.random.PRNGKey(0), 6, 3, agent).actor_params


def test_observation_adapter_drops_the_unobserved_battery():
    drop = make_observation_adapter(NOBATTERY_CONFIG, EVAL_CONFIG)
    np.testing.assert_array_equal(drop(OBS7), OBS7[:6])
    np.testing.assert_array_equal(
        drop(jnp.stack([OBS7, OBS7 + 1])), jnp.stack([OBS7[:6], OBS7[:6] + 1])
    )
    same = make_observation_adapter(EVAL_CONFIG, EVAL_CONFIG)
    np.testing.assert_array_equal(same(OBS7), OBS7)
    with pytest.raises(ConfigError, match="battery"):
        make_observation_adapter(EVAL_CONFIG, NOBATTERY_CONFIG)


def test_policy_controller_feeds_the_agents_scaled_observation(env, learner_actor):
    nobattery = learner_actor
    controller = make_policy_controller(nobattery, NOBATTERY_CONFIG, env)
    action, _ = controller.act(
        controller.params, OBS7, controller.init_state(OBS7), jax.random.PRNGKey(0)
    )
    scale6 = QuadNavEnv(NOBATTERY_CONFIG).observation_scale()
    np.testing.assert_allclose(action, policy_apply(nobattery, OBS7[:6] / scale6), rtol=1e-6)

    # A battery agent trained on a smaller battery and a slower velocity limit: its own scale,
    # and its action re-expressed in the evaluation env's (faster) limit.
    agent_config = replace(EVAL_CONFIG, battery_capacity=100.0, velocity_limit=(0.5, 0.5, 0.5))
    battery_actor = tiny_actor(7, seed=1)
    controller = make_policy_controller(battery_actor, agent_config, env)
    action, _ = controller.act(controller.params, OBS7, (), jax.random.PRNGKey(0))
    scale7 = jnp.array([15.0, 15.0, 5.0, 15.0, 15.0, 5.0, 100.0])
    np.testing.assert_allclose(action, 0.5 * policy_apply(battery_actor, OBS7 / scale7), rtol=1e-6)


def test_learned_controllers_need_a_run_dir(env, tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match="agent_run=RUN_DIR"):
        build_controllers(["agent"], RunConfig(), env)
    with pytest.raises(ConfigError, match="nobattery_run=RUN_DIR"):
        build_controllers(["nobattery"], RunConfig(), env)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        build_controllers(["agent"], RunConfig(agent_run=str(tmp_path / "missing")), env)

    actor = tiny_actor(6)
    loaded = []

    def fake_load_policy(run_dir, which):
        loaded.append((run_dir, which))
        return actor, RunConfig(env=NOBATTERY_CONFIG)

    monkeypatch.setattr(registry, "_load_policy", fake_load_policy)
    controllers = build_controllers(["nobattery"], RunConfig(nobattery_run=str(tmp_path)), env)
    assert loaded == [(str(tmp_path), "best")]
    action, _ = controllers["nobattery"].act(actor, OBS7, (), None)
    assert action.shape == (3,) and bool(jnp.all(jnp.abs(action) <= 1.0))


def test_agent_final_flies_the_actor_at_the_end_of_training(env, tmp_path):
    """A run folder written by the training's own checkpoint writers, its best and final actors
    two different random ones: `agent` flies the best, `agent_final` the final, each checked
    against the actor applied by hand to the scaled observation."""
    agent = AgentConfig(actor_hidden_sizes=(8,), critic_hidden_sizes=(8,))
    run_config = RunConfig(env=EVAL_CONFIG, agent=agent)
    shape_of = lambda seed: actor_critic.init(jax.random.PRNGKey(seed), 7, 3, agent).actor_params  # noqa: E731
    best, final = shape_of(1), shape_of(2)
    checkpoint.save_run_config(tmp_path, run_config)
    checkpoint.save_best(tmp_path, 3, best, {"eval_return": 1.0})
    with pytest.raises(checkpoint.CheckpointError, match="no final checkpoint yet"):
        build_controllers(["agent_final"], RunConfig(agent_run=str(tmp_path)), env)
    checkpoint.save_final(tmp_path, 5, final, {})

    controllers = build_controllers(
        ["agent", "agent_final"], RunConfig(agent_run=str(tmp_path)), env
    )
    scaled = OBS7 / env.observation_scale()
    for name, params in (("agent", best), ("agent_final", final)):
        controller = controllers[name]
        action, _ = controller.act(controller.params, OBS7, (), jax.random.PRNGKey(0))
        np.testing.assert_allclose(action, policy_apply(params, scaled), rtol=1e-6)
    assert not np.allclose(policy_apply(best, scaled), policy_apply(final, scaled))
    # One set of functions for both: the evaluator compiles one rollout for the two actors.
    assert controllers["agent"].act is controllers["agent_final"].act


def test_lower_bound_plan_replays_its_commands(tmp_path):
    """The lower_bound controller replays the saved normalised commands row by row, then holds
    the last row, whatever it observes."""
    commands = [[-0.9, 0.8, 0.2], [0.1, -0.3, 0.5]]
    path = tmp_path / "lower_bound_goalA.json"
    path.write_text(json.dumps({"commands": commands}))

    class _Env:  # the function cache keys on the env (weakly); nothing else is read
        pass

    plan = registry.load_lower_bound_plan(path, _Env())
    state = plan.init_state(jnp.zeros(7))
    for row in commands + [commands[-1]]:
        action, state = plan.act(plan.params, jnp.full(7, 3.0), state, jax.random.PRNGKey(0))
        np.testing.assert_allclose(np.asarray(action), row, atol=1e-5)
    with pytest.raises(FileNotFoundError, match="differentiable.lower_bound experiment=goalA out="):
        registry.load_lower_bound_plan(tmp_path / "missing" / "lower_bound_goalA.json", _Env())


def test_controllers_of_one_env_share_functions_and_the_env_stays_clean(env):
    """PIDs built for one env reuse one set of functions (one compiled rollout); another env gets
    its own; nothing is stored on the env object."""
    attributes = set(vars(env))
    first = build_controllers(["pid1", "pid2"], RunConfig(), env)
    assert first["pid1"].act is first["pid2"].act
    assert not np.allclose(first["pid1"].params.kp, first["pid2"].params.kp)  # own gains kept
    other = build_controllers(["pid1"], RunConfig(), QuadNavEnv(EVAL_CONFIG))["pid1"]
    assert other.act is not first["pid1"].act
    assert set(vars(env)) == attributes
