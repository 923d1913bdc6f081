"""Orbax checkpoints of a run: `latest` (the whole training carry, for exact resume), `best`
(the actor with the best periodic evaluation) and `final` (the actor at the end of training),
each with the sha256 of its files, verified on restore; plus the loader the evaluator uses and
the run's one JSON writer."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import logging
import math
import os
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import jax

from quadnav_jax.agents import actor_critic
from quadnav_jax.config import ConfigError, RunConfig, run_config_from_dict, to_dict
from quadnav_jax.evaluation.io import save_json

CONFIG_FILE = "config.json"
LOOP_STATE_FILE = "loop_state.json"
BEST_FILE = "best.json"
FINAL_FILE = "final.json"
ACTOR_FILES = {"best": BEST_FILE, "final": FINAL_FILE}

if TYPE_CHECKING:
    import orbax.checkpoint as ocp


def orbax_checkpoint() -> ModuleType:
    """orbax.checkpoint, imported on first use: a training run needs it only at its first save
    (the driver imports it on its compile thread meanwhile)."""
    # Start-up time: orbax costs ~0.3 s of CPU to import, before a run has anything to save.
    import orbax.checkpoint

    return orbax.checkpoint


"""The saved actors of a run (checkpoints/<which>) and the JSON beside each."""


class CheckpointError(ConfigError):
    """A checkpoint is missing, damaged or does not fit the run (one message, no traceback)."""


@dataclasses.dataclass
class LoopState:
    """The Python training loop's bookkeeping, saved as JSON beside the `latest` checkpoint."""

    iteration: int = 0
    transitions: int = 0
    episodes: int = 0
    successes: int = 0
    evaluations: int = 0
    best_return: float = -math.inf  # null in JSON until the first evaluation
    best_success: float = 0.0
    best_battery: float = math.inf  # null in JSON until the first evaluation
    time_to_solve_s: float | None = (
        None  # active run time (all processes) to the first solved evaluation
    )
    first_solved_transitions: int | None = None  # transitions at that evaluation
    active_s: float = (
        0.0  # wall time of this run's processes up to the checkpoint (startup to save)
    )
    recent_episodes: list[int] = dataclasses.field(
        default_factory=list
    )  # rolling window, per block
    recent_successes: list[int] = dataclasses.field(default_factory=list)  # of which successes
    startup_s: float = 0.0  # interpreter, imports, config
    setup_s: float = 0.0  # env, buffer and learner built, state initialised
    first_iteration_s: float = (
        0.0  # this process's first iteration (a block of one), with its compile wait
    )
    train_seconds: float = 0.0  # the later blocks
    timed_iterations: int = 0  # iterations of the later blocks
    eval_seconds: float = 0.0
    checkpoint_seconds: float = 0.0
    checkpoint_step: int = -1  # the `latest` checkpoint this state belongs to
    checkpoint_sha256: dict[str, str] = dataclasses.field(default_factory=dict)  # its files' hashes

    @classmethod
    def from_json(cls, values: dict[str, Any]) -> LoopState:
        """Inverse of the JSON written by `save_latest` (null best_return and best_battery: no
        evaluation yet; a state saved before best_battery was kept has none either)."""
        state = cls(**values)
        if state.best_return is None:
            state.best_return = -math.inf
        if state.best_battery is None:
            state.best_battery = math.inf
        return state

    def best_evaluation(self) -> dict[str, float]:
        """The best periodic evaluation so far, in the keys of a summary (training.selection)."""
        return dict(
            eval_return=self.best_return,
            eval_success=self.best_success,
            eval_battery=self.best_battery,
        )


def write_json(path: Path, data: Any) -> None:
    """Strict JSON (NaN and infinities as null), written atomically: a kill never leaves half a file."""
    temporary = path.with_name(f".{path.name}.tmp")
    save_json(temporary, data)
    os.replace(temporary, path)


def read_json(path: Path) -> Any:
    """A JSON file of the run, or CheckpointError naming it."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise CheckpointError(f"cannot read {path}: {err}") from None


@contextlib.contextmanager
def _one_message(what: Path) -> Iterator[None]:
    """Any failure of orbax (and its loggers' tracebacks) as one CheckpointError naming `what`."""
    loggers = [logging.getLogger(name) for name in ("absl", "orbax", "jax")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    except CheckpointError:
        raise
    except Exception as err:  # noqa: BLE001 - orbax, tensorstore and the OS raise many kinds
        first = str(err).strip().splitlines()[0] if str(err).strip() else ""
        raise CheckpointError(
            f"cannot restore {what}: {type(err).__name__}: {first[:300]}"
        ) from None
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


def _manager(directory: Path) -> ocp.CheckpointManager:
    # Synchronous: the carry is donated to the next iteration right after a save returns. Old
    # steps are deleted by `_keep_only` once the JSON naming the new step is written, so a kill
    # at any moment leaves the step that JSON names (orbax's max_to_keep would keep the highest
    # steps, and a resumed run may save below a step its killed process left behind).
    options = orbax_checkpoint().CheckpointManagerOptions(
        max_to_keep=None, enable_async_checkpointing=False
    )
    return orbax_checkpoint().CheckpointManager(directory.resolve(), options=options)


def _pack(tree: Any) -> dict:
    """Non-empty leaves keyed by position: orbax refuses zero-size arrays (mjx.Data has some)."""
    return {f"{i:05d}": leaf for i, leaf in enumerate(jax.tree_util.tree_leaves(tree)) if leaf.size}


def _unpack(abstract: Any, packed: dict) -> Any:
    """Inverse of `_pack` against the abstract tree (zero-size leaves rebuilt as zeros)."""
    leaves, treedef = jax.tree_util.tree_flatten(abstract)
    full = [
        packed[f"{i:05d}"] if leaf.size else jax.numpy.zeros(leaf.shape, leaf.dtype)
        for i, leaf in enumerate(leaves)
    ]
    return jax.tree_util.tree_unflatten(treedef, full)


def _step_dir(manager: ocp.CheckpointManager, step: int) -> Path:
    return Path(str(manager.directory)) / str(step)


def _hashes(step_dir: Path) -> dict[str, str]:
    """sha256 of every file of a saved step, by path relative to it."""
    out = {}
    for path in sorted(p for p in step_dir.rglob("*") if p.is_file()):
        digest = hashlib.sha256()
        with path.open("rb") as handle:
            for chunk in iter(lambda: handle.read(1 << 20), b""):
                digest.update(chunk)
        out[str(path.relative_to(step_dir))] = digest.hexdigest()
    return out


def _verify(step_dir: Path, expected: dict[str, str]) -> None:
    """CheckpointError naming the first file whose content differs from its recorded hash."""
    if not expected:
        raise CheckpointError(f"{step_dir} has no recorded sha256: it cannot be verified")
    found = _hashes(step_dir)
    for name, digest in expected.items():
        if name not in found:
            raise CheckpointError(f"checkpoint file {step_dir / name} is missing")
        if found[name] != digest:
            raise CheckpointError(
                f"checkpoint file {step_dir / name} is corrupted (sha256 mismatch)"
            )


def _keep_only(manager: ocp.CheckpointManager, step: int) -> None:
    """Delete every saved step but `step` (called once the JSON naming `step` is on disk)."""
    for other in manager.all_steps():
        if other != step:
            manager.delete(other)


def _save(manager: ocp.CheckpointManager, step: int, tree: Any) -> dict[str, str]:
    """Save `tree` as `step` (kept if that step exists: a step's carry is always the same) and
    return its files' hashes."""
    if step not in manager.all_steps():
        manager.save(step, args=orbax_checkpoint().args.StandardSave(tree), force=True)
        manager.wait_until_finished()
    return _hashes(_step_dir(manager, step))


def save_run_config(run_dir: Path, config: RunConfig) -> None:
    """Write the resolved config (JSON) that `load_policy` and `resume` read back."""
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / CONFIG_FILE, to_dict(config))


def load_run_config(run_dir: str | Path) -> RunConfig:
    """The RunConfig a run was trained with."""
    path = Path(run_dir) / CONFIG_FILE
    if not path.is_file():
        raise CheckpointError(f"{path} not found: {run_dir} is not a quadnav_jax training run")
    return run_config_from_dict(read_json(path))


def save_latest(run_dir: Path, step: int, carry: Any, loop_state: LoopState) -> None:
    """Checkpoint the whole training carry, then the loop's counters with the carry's hashes."""
    manager = _manager(run_dir / "checkpoints" / "latest")
    loop_state.checkpoint_sha256 = _save(manager, step, _pack(carry))
    # Written after the arrays: a loop state on disk always has its checkpoint beside it.
    loop_state.checkpoint_step = step
    write_json(run_dir / LOOP_STATE_FILE, dataclasses.asdict(loop_state))
    _keep_only(manager, step)


def verified_loop_state(run_dir: Path) -> LoopState:
    """The loop state of the latest checkpoint, its files checked against their hashes
    (CheckpointError, one message, if there is none or it is damaged): cheap, before compiling."""
    state_path = run_dir / LOOP_STATE_FILE
    if not state_path.is_file():
        raise CheckpointError(f"resume=true but {run_dir} holds no checkpoint to resume from")
    try:
        loop_state = LoopState.from_json(read_json(state_path))
    except TypeError as err:
        raise CheckpointError(f"{state_path} is not a loop state of this version: {err}") from None
    manager = _manager(run_dir / "checkpoints" / "latest")
    step_dir = _step_dir(manager, loop_state.checkpoint_step)
    if loop_state.checkpoint_step not in manager.all_steps():
        raise CheckpointError(
            f"{state_path} names checkpoint step {loop_state.checkpoint_step}, "
            f"but {step_dir} does not exist"
        )
    _verify(step_dir, loop_state.checkpoint_sha256)
    return loop_state


def restore_latest(run_dir: Path, abstract_carry: Any) -> tuple[Any, LoopState]:
    """The carry and loop state of the latest checkpoint, verified against its hashes
    (CheckpointError, one message, if there is none or it is damaged or does not fit)."""
    loop_state = verified_loop_state(run_dir)
    manager = _manager(run_dir / "checkpoints" / "latest")
    with _one_message(_step_dir(manager, loop_state.checkpoint_step)):
        packed = manager.restore(
            loop_state.checkpoint_step,
            args=orbax_checkpoint().args.StandardRestore(_pack(abstract_carry)),
        )
        carry = _unpack(abstract_carry, packed)
    _keep_only(manager, loop_state.checkpoint_step)  # steps a killed process saved after it
    return carry, loop_state


def _actor_file(which: str) -> str:
    """The JSON file of the saved actor `which` ('best' or 'final'); ValueError otherwise."""
    if which not in ACTOR_FILES:
        raise ValueError(f"unknown saved actor {which!r}; valid choices: {list(ACTOR_FILES)}")
    return ACTOR_FILES[which]


def save_actor(run_dir: Path, which: str, step: int, actor_params: Any, info: dict) -> None:
    """Checkpoint an actor ('best' so far, or 'final'), with its numbers and its files' hashes."""
    file_name = _actor_file(which)
    manager = _manager(run_dir / "checkpoints" / which)
    if step in manager.all_steps():  # another actor of the same step (the final evaluation)
        manager.delete(step)
    sha256 = _save(manager, step, actor_params)
    write_json(run_dir / file_name, {**info, "step": step, "sha256": sha256})
    _keep_only(manager, step)


def save_best(run_dir: Path, step: int, actor_params: Any, info: dict) -> None:
    """Checkpoint the best actor so far, with its evaluation numbers and its files' hashes."""
    save_actor(run_dir, "best", step, actor_params, info)


def save_final(run_dir: Path, step: int, actor_params: Any, info: dict) -> None:
    """Checkpoint the actor at the end of training (beside the best one, to see any collapse)."""
    save_actor(run_dir, "final", step, actor_params, info)


def has_actor(run_dir: str | Path, which: str) -> bool:
    """Whether `run_dir` holds the saved actor `which` (runs of earlier versions have no final)."""
    return (Path(run_dir) / _actor_file(which)).is_file()


def abstract_actor(config: RunConfig) -> Any:
    """The shapes and dtypes of a run's actor parameters (`jax.ShapeDtypeStruct`s)."""
    learner = jax.eval_shape(
        lambda key: actor_critic.init(key, config.env.observation_size, 3, config.agent),
        jax.random.PRNGKey(0),
    )
    return learner.actor_params


def load_policy(run_dir: str | Path, which: str = "best") -> tuple[Any, RunConfig]:
    """A saved actor of a run ('best' or 'final', verified against its hashes) and the RunConfig
    it was trained with."""
    run_dir = Path(run_dir)
    file_name = _actor_file(which)
    config = load_run_config(run_dir)
    manager = _manager(run_dir / "checkpoints" / which)
    info = read_json(run_dir / file_name) if (run_dir / file_name).is_file() else {}
    step = info.get("step", manager.latest_step())
    if step is None or step not in manager.all_steps():
        missing = "no evaluation finished" if which == "best" else "training did not finish"
        raise CheckpointError(f"{run_dir} has no {which} checkpoint yet ({missing})")
    if "sha256" in info:  # runs of earlier versions recorded none
        _verify(_step_dir(manager, step), info["sha256"])
    with _one_message(_step_dir(manager, step)):
        params = manager.restore(
            step, args=orbax_checkpoint().args.StandardRestore(abstract_actor(config))
        )
    return params, config
