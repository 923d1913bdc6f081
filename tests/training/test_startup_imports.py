"""What a training run imports before its first iteration: nothing it does not use by then."""

import json
import subprocess
import sys

# Loaded only where they are used: brax's package (every brax env, and MJX with it) by the brax
# trainers, MJX by an MJX run, matplotlib by the plots, tensorboardX by the run log's writer,
# orbax by the first checkpoint save (or the driver's compile thread).
NOT_BEFORE_TRAINING = ("brax", "mujoco.mjx", "matplotlib", "tensorboardX", "orbax")

SCRIPT = """
import json, sys
import quadnav_jax.train, quadnav_jax.cli, quadnav_jax.training.driver, quadnav_jax.envs
from quadnav_jax.cli import compose_run_config
from quadnav_jax.training.loop import make_train_fns
make_train_fns(compose_run_config(["experiment=goalA", "preset=tiny", "env.physics=rigid"]))
print(json.dumps(sorted(sys.modules)))
"""


def test_a_rigid_run_builds_its_programs_without_brax_mjx_or_plotting():
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-3000:]
    loaded = set(json.loads(result.stdout.strip().splitlines()[-1]))
    assert "quadnav_jax.envs.quadnav_env" in loaded and "flashbax" in loaded  # it did build
    assert not [m for m in NOT_BEFORE_TRAINING if m in loaded]
