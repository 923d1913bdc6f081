"""Orbax checkpoints of a run: `latest` (the whole training carry, for exact resume) and `best`
(the actor with the best periodic evaluation), plus the loader the evaluator uses."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jax
import orbax.checkpoint as ocp

from quadnav_jax.config import RunConfig, run_config_from_dict, to_dict

CONFIG_FILE = "config.json"
LOOP_STATE_FILE = "loop_state.json"


def _manager(directory: Path) -> ocp.CheckpointManager:
    # Synchronous: the carry is donated to the next iteration right after a save returns.
    options = ocp.CheckpointManagerOptions(max_to_keep=1, enable_async_checkpointing=False)
    return ocp.CheckpointManager(directory.resolve(), options=options)


def _pack(tree: Any) -> dict:
    """Non-empty leaves keyed by position: orbax refuses zero-size arrays (mjx.Data has some)."""
    return {f"{i:05d}": leaf for i, leaf in enumerate(jax.tree_util.tree_leaves(tree)) if leaf.size}


def _unpack(abstract: Any, packed: dict) -> Any:
    """Inverse of `_pack` against the abstract tree (zero-size leaves rebuilt as zeros)."""
    leaves, treedef = jax.tree_util.tree_flatten(abstract)
    full = [packed[f"{i:05d}"] if leaf.size else jax.numpy.zeros(leaf.shape, leaf.dtype)
            for i, leaf in enumerate(leaves)]
    return jax.tree_util.tree_unflatten(treedef, full)


def save_run_config(run_dir: Path, config: RunConfig) -> None:
    """Write the resolved config (JSON) that `load_policy` and `resume` read back."""
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / CONFIG_FILE).write_text(json.dumps(to_dict(config), indent=2))


def load_run_config(run_dir: str | Path) -> RunConfig:
    """The RunConfig a run was trained with."""
    path = Path(run_dir) / CONFIG_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: {run_dir} is not a quadnav_jax training run")
    return run_config_from_dict(json.loads(path.read_text()))


def _save(manager: ocp.CheckpointManager, step: int, tree: Any) -> None:
    """Save `tree` as `step`, replacing a checkpoint of the same step (e.g. the final save)."""
    if step in manager.all_steps():
        manager.delete(step)
    manager.save(step, args=ocp.args.StandardSave(tree), force=True)
    manager.wait_until_finished()


def save_latest(run_dir: Path, step: int, carry: Any, loop_state: dict) -> None:
    """Checkpoint the whole training carry and the Python loop's counters."""
    manager = _manager(run_dir / "checkpoints" / "latest")
    _save(manager, step, _pack(carry))
    # Written after the arrays: a loop state on disk always has its checkpoint beside it.
    (run_dir / LOOP_STATE_FILE).write_text(json.dumps({**loop_state, "checkpoint_step": step}))


def restore_latest(run_dir: Path, abstract_carry: Any) -> tuple[Any, dict]:
    """The carry and loop state of the latest checkpoint (ValueError if there is none)."""
    manager = _manager(run_dir / "checkpoints" / "latest")
    step = manager.latest_step()
    state_path = run_dir / LOOP_STATE_FILE
    if step is None or not state_path.is_file():
        raise ValueError(f"resume=true but {run_dir} holds no checkpoint to resume from")
    packed = manager.restore(step, args=ocp.args.StandardRestore(_pack(abstract_carry)))
    carry = _unpack(abstract_carry, packed)
    loop_state = json.loads(state_path.read_text())
    if loop_state.get("checkpoint_step") != step:
        raise ValueError(f"{state_path} does not match checkpoint step {step}")
    return carry, loop_state


def save_best(run_dir: Path, step: int, actor_params: Any, info: dict) -> None:
    """Checkpoint the best actor so far, with its evaluation numbers."""
    manager = _manager(run_dir / "checkpoints" / "best")
    _save(manager, step, actor_params)
    (run_dir / "best.json").write_text(json.dumps({**info, "step": step}))


def _abstract_actor(config: RunConfig) -> Any:
    from quadnav_jax.training.loop import learner_hparams
    from quadnav_jax import agents

    module = agents.td3 if config.agent.algo == "td3" else agents.ddpg
    learner = jax.eval_shape(lambda key: module.init(key, config.env.observation_size, 3,
                                                     learner_hparams(config)),
                             jax.random.PRNGKey(0))
    return learner.actor_params


def load_policy(run_dir: str | Path) -> tuple[Any, RunConfig]:
    """The best actor of a run and the RunConfig it was trained with."""
    run_dir = Path(run_dir)
    config = load_run_config(run_dir)
    manager = _manager(run_dir / "checkpoints" / "best")
    step = manager.latest_step()
    if step is None:
        raise FileNotFoundError(f"{run_dir} has no best checkpoint yet (no evaluation finished)")
    params = manager.restore(step, args=ocp.args.StandardRestore(_abstract_actor(config)))
    return params, config
