"""The checks every config section runs in `__post_init__`: types, ranges, choices, and the
one error they raise."""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Sequence
from typing import Any

Vec3 = tuple[float, float, float]


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the value and the valid choices."""


LEARNING_RATE_MAX = 1.0
"""Upper bound of every learning rate: Adam's step is about lr per update, in parameter units."""


@functools.cache
def field_types(cls: type) -> dict[str, Any]:
    """The field annotations of dataclass `cls`, resolved in its own module."""
    return typing.get_type_hints(cls)


def check_value_type(name: str, hint: Any, value: Any) -> Any:
    """`value` checked against annotation `hint` (an int is accepted for a float and converted)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}={value!r} must be true or false")
    elif hint is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(f"{name}={value!r} must be an integer")
    elif hint is float:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise ConfigError(f"{name}={value!r} must be a number")
        if not math.isfinite(value):
            raise ConfigError(f"{name}={value!r} must be a finite number")
        return float(value)
    elif hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}={value!r} must be a string")
    elif origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(
                f"{name}={value!r} must be a list: write {name}=[{value}]"
                if args and args[0] is str
                else f"{name}={value!r} must be a list in brackets: {name}=[...]"
            )
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(check_value_type(f"{name}[{i}]", args[0], v) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{name}={value!r} must hold {len(args)} values")
        return tuple(
            check_value_type(f"{name}[{i}]", a, v) for i, (a, v) in enumerate(zip(args, value))
        )
    return value


def check_types(config: Any, section: str) -> None:
    """Every field of dataclass `config` of its annotated type, every float finite (in place)."""
    for field_name, hint in field_types(type(config)).items():
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            continue  # a section validates itself
        value = check_value_type(f"{section}{field_name}", hint, getattr(config, field_name))
        object.__setattr__(config, field_name, value)


def check_learning_rate(name: str, value: float) -> None:
    if not 0 < value <= LEARNING_RATE_MAX:
        raise ConfigError(f"{name}={value!r} must be in (0, {LEARNING_RATE_MAX}]")


def check_probability(name: str, value: float) -> None:
    if not 0 <= value <= 1:
        raise ConfigError(f"{name}={value!r} must be a probability in [0, 1]")


def check_at_least_zero(name: str, value: float) -> None:
    if not value >= 0:
        raise ConfigError(f"{name}={value!r} must be a finite number >= 0")


def check_choice(name: str, value: Any, choices: Sequence[Any]) -> None:
    if value not in choices:
        raise ConfigError(f"{name}={value!r} is not valid; valid choices: {list(choices)}")


def check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ConfigError(f"{name}={value!r} must be a positive finite number")


def as_vec3(name: str, value: Any) -> Vec3:
    try:
        vec = tuple(float(v) for v in value)
    except TypeError as err:
        raise ConfigError(f"{name}={value!r} must be three numbers") from err
    if len(vec) != 3 or not all(math.isfinite(v) for v in vec):
        raise ConfigError(f"{name}={value!r} must be three finite numbers")
    return vec  # type: ignore[return-value]


def check_positive_ints(section: str, config: Any, names: Sequence[str]) -> None:
    for name in names:
        value = getattr(config, name)
        if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
            raise ConfigError(f"{section}.{name}={value!r} must be a positive int")
