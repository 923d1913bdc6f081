"""From plain dicts and back: hydra's composed dict to a validated `RunConfig`, a config to a
plain dict, and a validated copy with changes."""

from __future__ import annotations

import dataclasses
from typing import Any

from quadnav_jax.config.run import RunConfig
from quadnav_jax.config.validation import ConfigError


def replace(config: Any, **changes: Any) -> Any:
    """A copy of a frozen config with `changes` applied (and validated again)."""
    return dataclasses.replace(config, **changes)


def _build(cls: type, values: Any, where: str) -> Any:
    """Build dataclass `cls` from a plain mapping, rejecting unknown keys with the valid ones."""
    if isinstance(values, cls):
        return values
    if not isinstance(values, dict):
        raise ConfigError(f"{where or 'config'} must be a mapping, got {values!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(
            f"unknown key(s) {unknown} in {where or 'the run config'}; valid keys: {sorted(fields)}"
        )
    kwargs = {}
    for name, value in values.items():
        default = (
            fields[name].default_factory()
            if fields[name].default_factory is not dataclasses.MISSING
            else fields[name].default
        )  # type: ignore[misc]
        if dataclasses.is_dataclass(default):
            value = _build(type(default), value, f"{where}{name}.")
        elif isinstance(value, list):
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        elif isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        kwargs[name] = value
    return cls(**kwargs)


def run_config_from_dict(values: dict[str, Any]) -> RunConfig:
    """Validated RunConfig from a plain nested dict (as hydra composes it)."""
    return _build(RunConfig, values, "")


def to_dict(config: Any) -> dict[str, Any]:
    """Plain nested dict (tuples as lists) of a config, for YAML/JSON."""

    def plain(value: Any) -> Any:
        if isinstance(value, (tuple, list)):
            return [plain(v) for v in value]
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        return value

    return plain(dataclasses.asdict(config))
