"""The command line of every entry point: `python -m quadnav_jax.<entry> key=value ...`.

One grammar (hydra's override grammar) and one typing (against the dataclasses of quadnav_jax.config) for
both ways a RunConfig is made from a command line: `compose_run_config` (experiments/config.yaml,
its groups and the overrides) and `apply_overrides` (a saved config, e.g. on resume, and the
overrides). `parse_command_line` is what each entry point's `main` calls: it also handles
`--help` and `--print-config`. This module imports nothing of the package above `config`, so the
entry points that live inside a layer (the differentiable tools' mains) may use it.
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import inspect
import json
import sys
import tempfile
import textwrap
import types
import typing
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import jax
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from quadnav_jax.config import (
    ConfigError,
    RunConfig,
    check_value_type,
    field_types,
    run_config_from_dict,
    to_dict,
)

# Package data, so a wheel finds the configs from any working directory (the checkout's top-level
# experiments/ is a link to this folder).
EXPERIMENTS_DIR = Path(str(resources.files("quadnav_jax") / "experiments"))
PRINT_CONFIG_FLAG = "--print-config"
"""Print the resolved config as YAML and exit 0, before anything is built."""
HELP_FLAGS = ("-h", "--help")
"""Print the entry point's usage and exit 0."""


# --------------------------------------------------------------------------------------------
# The schema: dataclass fields, their types and their one-line docstrings
# --------------------------------------------------------------------------------------------
def _section_class(cls: type, key: str) -> type | None:
    """The dataclass behind `key` of `cls` if that field is a section (e.g. RunConfig.env), else None."""
    hint = field_types(cls).get(key)
    return hint if isinstance(hint, type) and dataclasses.is_dataclass(hint) else None


def _unknown_key_message(key: str, level: str, valid: Sequence[str]) -> str:
    name = key.rsplit(".", 1)[-1]
    close = difflib.get_close_matches(name, valid, n=1)
    hint = f" (did you mean {(level + close[0]) if close else ''}?)" if close else ""
    where = f"{level}*" if level else "the top level"
    return f"unknown key {key!r}{hint}; valid keys of {where}: {sorted(valid)}"


def check_key(key: str) -> None:
    """Raise ConfigError unless dotted `key` names a RunConfig field; the message lists the valid
    keys of the level where the key goes wrong (`env.*` for `env.batery_capacity`)."""
    cls: type | None = RunConfig
    parts = key.split(".")
    for depth, part in enumerate(parts):
        level = "".join(p + "." for p in parts[:depth])
        if cls is None:
            raise ConfigError(f"{level[:-1]!r} is a value, not a section: {key!r} does not exist")
        valid = [f.name for f in dataclasses.fields(cls)]
        if part not in valid:
            raise ConfigError(_unknown_key_message(key, level, valid))
        cls = _section_class(cls, part)


def _typed(hint: Any, value: Any, key: str) -> Any:
    """`value` checked against (and converted to) the field type `hint`, as hydra's grammar gave it."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(
                f"{key}={value!r}: {key} is a section; set its keys as {key}.<key>=value"
            )
        return typed_values(hint, value, f"{key}.")
    if hint in (bool, int, float):
        return check_value_type(key, hint, value)  # quadnav_jax.config's one typing of a leaf value
    if hint is str:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)  # hydra's grammar reads name=123 as an int
        if isinstance(value, str):
            return value
        raise ConfigError(f"{key}={value!r} must be a string")
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            return check_value_type(key, hint, value)  # the message: how to write a list
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_typed(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}={value!r} must hold {len(args)} values")
        return tuple(_typed(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _typed(arg, value, key)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError("; or ".join(errors))
    return value  # a type this schema does not check (Any, ...): the dataclass validates it


def typed_values(cls: type, values: dict[str, Any], level: str = "") -> dict[str, Any]:
    """`values` (a plain nested dict, as composed) typed against dataclass `cls`; an unknown key
    is an error that lists the valid keys of its own level."""
    hints = field_types(cls)  # resolved in the module of `cls`, as its own checks resolve them
    valid = [f.name for f in dataclasses.fields(cls)]
    for name in values:
        if name not in hints:
            raise ConfigError(_unknown_key_message(f"{level}{name}", level, valid))
    return {name: _typed(hints[name], value, f"{level}{name}") for name, value in values.items()}


def _run_config(values: dict[str, Any]) -> RunConfig:
    return run_config_from_dict(typed_values(RunConfig, values))


def field_docs(cls: type) -> dict[str, str]:
    """{field: its one-line docstring} of a dataclass of quadnav_jax.config (the string under each field)."""
    body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body  # type: ignore[attr-defined]
    docs = {}
    for node, after in zip(body, body[1:]):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
        ):
            docs[node.target.id] = " ".join(str(after.value.value).split())
    return docs


# --------------------------------------------------------------------------------------------
# The two paths from a command line to a RunConfig
# --------------------------------------------------------------------------------------------
def config_groups() -> dict[str, list[str]]:
    """{group: its options} read from the folders of experiments/ (e.g. experiment: goalA, ...)."""
    return {
        folder.name: sorted(p.stem for p in folder.glob("*.yaml"))
        for folder in sorted(EXPERIMENTS_DIR.iterdir())
        if folder.is_dir()
    }


def default_groups() -> dict[str, str]:
    """{group: default option} from the defaults list of experiments/config.yaml."""
    entries = yaml.safe_load((EXPERIMENTS_DIR / "config.yaml").read_text()).get("defaults", [])
    return {k: v for entry in entries if isinstance(entry, dict) for k, v in entry.items()}


def parse_overrides(overrides: Sequence[str]) -> list[Override]:
    """`key=value` strings parsed by hydra's override grammar (what `compose` itself uses)."""
    options = [o for o in overrides if o.startswith("-")]
    if options:
        raise ConfigError(
            f"unknown option(s) {options}: the command line takes key=value overrides "
            f"(e.g. experiment=goalA seed=1)"
        )
    try:
        return OverridesParser.create().parse_overrides(list(overrides))
    except HydraException as err:  # its message draws a caret under the override: one line here
        first = str(err).strip().splitlines()[0]
        raise ConfigError(
            f"bad override in {list(overrides)}: {first} (hydra's override grammar: "
            "key=value, lists as key=[a,b])"
        ) from None


def compose_run_config(overrides: Sequence[str] = ()) -> RunConfig:
    """The validated RunConfig of `experiments/config.yaml` with hydra-style `overrides`."""
    if not EXPERIMENTS_DIR.is_dir():
        raise ConfigError(
            f"experiment configs not found at {EXPERIMENTS_DIR}; the installed package is incomplete"
        )
    groups = config_groups()
    for override in parse_overrides(overrides):
        if override.key_or_group not in groups and not override.is_add():
            check_key(override.key_or_group)
    # The defaults come from the dataclasses: the single source of truth for every key.
    ConfigStore.instance().store(name="base", node=to_dict(RunConfig()))
    try:
        with initialize_config_dir(config_dir=str(EXPERIMENTS_DIR), version_base="1.3"):
            composed = compose(config_name="config", overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(f"bad command line {list(overrides)}: {err}") from None
    return _run_config(OmegaConf.to_container(composed, resolve=True))  # type: ignore[arg-type]


def _merge(values: dict[str, Any], parts: Sequence[str], value: Any) -> None:
    """Set dotted `parts` in nested `values`, merging a mapping into a section as hydra does."""
    for part in parts[:-1]:
        values = values[part]
    old = values.get(parts[-1])
    if isinstance(old, dict) and isinstance(value, dict):
        for name, item in value.items():
            _merge(old, [name], item)
    else:
        values[parts[-1]] = value


def apply_overrides(config: RunConfig, overrides: Sequence[str]) -> RunConfig:
    """`config` with plain `key=value` overrides applied (no group selection): used on resume,
    where the saved config is the base and only budgets and switches may change. Values are read
    and typed exactly as `compose_run_config` reads them."""
    groups = config_groups()
    parsed = parse_overrides(overrides)
    ignored = [o.input_line for o in parsed if o.key_or_group in groups]
    if ignored:
        print(
            f"note: {ignored} ignored on resume: the run keeps its saved experiment, algo and preset"
        )
    values = to_dict(config)
    for override in (o for o in parsed if o.key_or_group not in groups):
        if override.is_delete() or override.is_add() or override.is_sweep_override():
            raise ConfigError(f"{override.input_line!r}: only plain key=value overrides apply here")
        check_key(override.key_or_group)
        _merge(values, override.key_or_group.split("."), override.value())
    return _run_config(values)


# --------------------------------------------------------------------------------------------
# What every entry point's main calls
# --------------------------------------------------------------------------------------------
class _ConfigDumper(yaml.SafeDumper):
    """Sections as blocks, lists of plain values on one line ([-10.0, 10.0, 3.0])."""


def _represent_list(dumper: yaml.SafeDumper, value: list) -> yaml.Node:
    flat = not any(isinstance(v, (list, dict)) for v in value)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flat)


_ConfigDumper.add_representer(list, _represent_list)


def config_yaml(config: RunConfig) -> str:
    """The resolved config as YAML (the keys in quadnav_jax.config's order)."""
    return yaml.dump(to_dict(config), Dumper=_ConfigDumper, sort_keys=False)


def usage(prog: str, description: str = "", keys: Sequence[str] = ()) -> str:
    """The help text of entry point `prog`: its command line, the config groups of experiments/
    and the keys `keys` (fields or whole sections of RunConfig) with their defaults."""
    defaults = default_groups()
    lines = [f"usage: python -m {prog} [-h] [{PRINT_CONFIG_FLAG}] [key=value ...]", ""]
    if description:
        lines += [description.strip(), ""]
    lines += [
        "overrides (hydra's grammar): key=value for a key of RunConfig (seed=3), section.key=value",
        "for a key of a section (env.physics=rigid), lists as key=[a,b], an empty string as key=,",
        "and group=option to pick a config group's file (experiment=goalB)",
        "",
    ]
    lines.append(f"config groups (one file of {EXPERIMENTS_DIR}/<group>/ each, * = default):")
    for group, options in config_groups().items():
        lines.append(
            f"  {group}="
            + " | ".join(o + ("*" if o == defaults.get(group) else "") for o in options)
        )
    lines += [
        "",
        "keys: every field of quadnav_jax/config/ (RunConfig and its sections "
        + ", ".join(
            f"{f.name}.*"
            for f in dataclasses.fields(RunConfig)
            if _section_class(RunConfig, f.name)
        )
        + "), each with its default and a one-line description there;",
        f"{PRINT_CONFIG_FLAG} prints them all with the values this command line resolves to.",
    ]
    if keys:
        lines += ["", f"keys {prog} reads (default values):"]
        base = RunConfig()
        for key in keys:
            section = _section_class(RunConfig, key)
            owner, names, prefix = (
                (section, [f.name for f in dataclasses.fields(section)], f"{key}.")
                if section
                else (RunConfig, [key], "")
            )
            docs = field_docs(owner)
            values = to_dict(getattr(base, key)) if section else {key: to_dict(base)[key]}
            for name in names:
                lines.append(
                    f"  {prefix}{name}={_override_text(values[name])}  {docs.get(name, '')}"
                )
    return "\n".join(lines)


def _override_text(value: Any) -> str:
    """`value` as it is written on the command line (true, [1,2], '' for the empty string)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return "[" + ",".join(_override_text(v) for v in value) + "]"
    return "''" if value == "" else str(value)


def parse_command_line(
    argv: Sequence[str] | None,
    prog: str,
    description: str = "",
    keys: Sequence[str] = (),
    resolve: Callable[[RunConfig, list[str]], RunConfig] | None = None,
) -> RunConfig:
    """The RunConfig of entry point `prog`'s command line (sys.argv[1:] when `argv` is None).
    `-h`/`--help` prints `usage(prog, description, keys)`; `--print-config` prints the resolved
    config as YAML; both exit 0 before anything is built. `resolve(config, overrides)`, if given,
    turns the composed config into the one the entry point runs (e.g. a saved one on resume)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in HELP_FLAGS for a in argv):
        print(usage(prog, description, keys))
        raise SystemExit(0)
    overrides = [a for a in argv if a != PRINT_CONFIG_FLAG]
    unknown = [a for a in overrides if a.startswith("-")]
    if unknown:
        raise ConfigError(
            f"unknown option(s) {unknown}: {prog} takes key=value overrides "
            f"(e.g. experiment=goalA seed=1), {PRINT_CONFIG_FLAG} and --help"
        )
    config = compose_run_config(overrides)
    if resolve is not None:
        config = resolve(config, overrides)
    if PRINT_CONFIG_FLAG in argv:
        print(config_yaml(config), end="")
        raise SystemExit(0)
    return config


EXIT_BAD_INPUT = 2
"""Exit code of an expected failure (a bad config, a missing input, an unusable output path)."""
EXPECTED_FAILURES = (
    ConfigError,
    FileNotFoundError,
    PermissionError,
    NotADirectoryError,
    IsADirectoryError,
    FileExistsError,
)
"""What a user's input causes (as opposed to a bug): one message, no traceback."""


def run_main(main: Callable[[list[str]], Any]) -> None:
    """`main(sys.argv[1:])` with an expected failure (EXPECTED_FAILURES: a bad config, a missing
    input file, a run folder that is not a run, an output path that cannot be written) turned
    into one line `error: ...` on stderr and exit code 2 (EXIT_BAD_INPUT), no traceback: the
    `if __name__ == "__main__"` of every entry point."""
    try:
        main(sys.argv[1:])
    except EXPECTED_FAILURES as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT) from None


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
