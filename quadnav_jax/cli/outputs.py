"""The entry points' checks of their files before anything is written or compiled (output
folders and files writable, a run folder readable), and JAX's persistent compilation cache."""

from __future__ import annotations

import json
import tempfile
from collections.abc import Sequence
from pathlib import Path

import jax

from quadnav_jax.config import ConfigError, RunConfig


def _check_output_folder(key: str, path: Path) -> None:
    """ConfigError unless folder `path` (the value of `key`) exists or can be created, and is
    writable; the probe is a temporary folder made and removed in its nearest existing ancestor
    (os.access says yes to root on a read-only or virtual file system)."""
    if path.exists() and not path.is_dir():
        raise ConfigError(
            f"{key}={str(path)!r} is an existing file; it must be a folder (or not exist yet)"
        )
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(
            f"{key}={str(path)!r} cannot be created: {existing} is a file, not a folder"
        )
    try:
        tempfile.TemporaryDirectory(dir=existing, prefix=".quadnav_write_probe_").cleanup()
    except OSError as err:
        raise ConfigError(
            f"{key}={str(path)!r} cannot be written: {existing} is not writable "
            f"({err.strerror or err})"
        ) from None


def check_output_paths(
    config: RunConfig,
    folders: dict[str, str | Path] | None = None,
    files: dict[str, str | Path] | None = None,
) -> None:
    """Raise ConfigError naming the key and value of any output path the entry point cannot write
    (an existing file where a folder goes, an unwritable or virtual folder), before anything is
    written or compiled: `compilation_cache_dir` (if set), the `folders` ({key: path}) and the
    `files` ({key: path}; their parent folders) an entry point will write."""
    checks = dict(folders or {})
    if config.compilation_cache_dir:
        checks["compilation_cache_dir"] = config.compilation_cache_dir
    for key, path in checks.items():
        _check_output_folder(key, Path(path).expanduser())
    for key, path in (files or {}).items():
        path = Path(path).expanduser()
        if path.is_dir():
            raise ConfigError(f"{key}={str(path)!r} is an existing folder; it must be a file name")
        _check_output_folder(key, path.parent)


def check_run_folder(key: str, run_dir: str | Path, json_files: Sequence[str]) -> None:
    """Raise ConfigError saying what is missing or unreadable unless `run_dir` (the value of `key`)
    is a folder holding each of `json_files` as a JSON object (a run's config.json, ...)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(
            f"{key}={str(run_dir)!r} does not exist or is not a folder: "
            "give the folder of a quadnav_jax training run"
        )
    for name in json_files:
        path = run_dir / name
        if not path.is_file():
            raise ConfigError(
                f"{key}={str(run_dir)!r} is not a quadnav_jax training run (with a "
                f"checkpoint): {path} is missing"
            )
        try:
            saved = json.loads(path.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise ConfigError(
                f"{path} is not valid JSON ({err}): {key}={str(run_dir)!r} cannot be read"
            ) from None
        if not isinstance(saved, dict):
            raise ConfigError(
                f"{path} holds a JSON {type(saved).__name__}, not an object: "
                f"{key}={str(run_dir)!r} cannot be read"
            )


def enable_compilation_cache(config: RunConfig) -> None:
    """Point JAX's persistent compilation cache at `config.compilation_cache_dir` (if set):
    compiled training and evaluation functions are then reused by the next run of the same shapes."""
    if not config.compilation_cache_dir:
        return
    path = Path(config.compilation_cache_dir).expanduser()
    path.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(path))
    # Every compile, not only those over JAX's default 1 s: on a GPU the small ones add up too.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
