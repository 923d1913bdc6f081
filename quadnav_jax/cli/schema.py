"""The schema of the command line: RunConfig's dataclasses, their field types (each resolved in
its own class's module) and one-line docstrings; a dotted key checked, a composed dict typed."""

from __future__ import annotations

import ast
import dataclasses
import difflib
import inspect
import textwrap
import types
import typing
from collections.abc import Sequence
from typing import Any

from quadnav_jax.config import (
    ConfigError,
    RunConfig,
    check_value_type,
    field_types,
    run_config_from_dict,
)


def section_class(cls: type, key: str) -> type | None:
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
        cls = section_class(cls, part)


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


def typed_run_config(values: dict[str, Any]) -> RunConfig:
    """The validated RunConfig of `values` (a plain nested dict, as composed), typed first."""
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
