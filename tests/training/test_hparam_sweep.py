"""A sweep over traced hyperparameters: `jax.jit(jax.vmap(train))(keys, hparams)` is one program,
and each lane is the run that the config with that value trains."""

import jax
import jax.numpy as jnp
import numpy as np
from small_run import SMALL_RUN

from quadnav_jax.agents import Hyperparams
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import replace
from quadnav_jax.training.loop import make_train

SMALL = [*SMALL_RUN, "eval_episodes=2", "eval_every_episodes=4"]
TAUS = (0.05, 0.5)
COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"


def test_vmapped_tau_sweep_compiles_once_and_equals_separate_runs():
    config = compose_run_config(SMALL)
    train = make_train(config)
    traces, compiles = [], []

    def counted(key, hparams):
        traces.append(1)  # Python side effect: runs only while tracing
        return train(key, hparams)

    jax.monitoring.register_event_duration_secs_listener(
        lambda event, duration, **_: compiles.append(event) if event == COMPILE_EVENT else None
    )
    hparams = Hyperparams.sweep(config.agent, "tau", TAUS)
    keys = jnp.stack([jax.random.PRNGKey(0)] * len(TAUS))  # the same seed: only tau differs
    sweep = jax.jit(jax.vmap(counted))
    before = len(compiles)
    out = jax.device_get(sweep(keys, hparams))
    # One trace, one executable (one backend compile, none if the persistent cache held it).
    assert len(traces) == 1 and sweep._cache_size() == 1 and len(compiles) - before <= 1

    learned = {k: out[k] for k in ("final_actor_params", "final_critic_params")}

    def lane(tree, i):
        return jax.tree.map(lambda x: x[i], tree)

    differs = [
        not np.allclose(a, b)
        for a, b in zip(jax.tree.leaves(lane(learned, 0)), jax.tree.leaves(lane(learned, 1)))
    ]
    assert any(differs), "two taus trained the same learner"

    # Each lane is the plain run of the config with that tau; the second tau reuses the program.
    alone = jax.jit(train)
    for i, tau in enumerate(TAUS):
        single = jax.device_get(
            alone(jax.random.PRNGKey(0), Hyperparams.from_config(replace(config.agent, tau=tau)))
        )
        jax.tree.map(
            lambda v, s: np.testing.assert_allclose(v, s, rtol=1e-4, atol=1e-5),
            lane(learned, i),
            {k: single[k] for k in learned},
        )
        np.testing.assert_allclose(
            out["curve"]["eval_return"][i], single["curve"]["eval_return"], rtol=1e-4, atol=1e-4
        )
    assert alone._cache_size() == 1
