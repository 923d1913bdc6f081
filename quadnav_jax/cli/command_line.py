"""What every entry point's `main` calls: `parse_command_line` (its overrides, `--help` and
`--print-config`) and `run_main` (an expected failure as one `error:` line and exit code 2)."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable, Sequence
from typing import Any

import yaml

from quadnav_jax.cli.compose import (
    EXPERIMENTS_DIR,
    compose_run_config,
    config_groups,
    default_groups,
    parse_overrides,
)
from quadnav_jax.cli.schema import field_docs, section_class
from quadnav_jax.config import ConfigError, RunConfig, to_dict

PRINT_CONFIG_FLAG = "--print-config"
"""Print the resolved config as YAML and exit 0, before anything is built."""
HELP_FLAGS = ("-h", "--help")
"""Print the entry point's usage and exit 0."""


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
            f"{f.name}.*" for f in dataclasses.fields(RunConfig) if section_class(RunConfig, f.name)
        )
        + "), each with its default and a one-line description there;",
        f"{PRINT_CONFIG_FLAG} prints them all with the values this command line resolves to.",
    ]
    if keys:
        lines += ["", f"keys {prog} reads (default values):"]
        base = RunConfig()
        for key in keys:
            section = section_class(RunConfig, key)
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
    # Refused here, before composing, so that the message names the entry point and its flags.
    parse_overrides(overrides, program=prog, flags=(PRINT_CONFIG_FLAG, "--help"))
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
