"""The command line of every entry point: `python -m quadnav_jax.<entry> key=value ...`.

One grammar (hydra's override grammar) and one typing (against the dataclasses of
quadnav_jax.config) for both ways a RunConfig is made from a command line. The package imports
nothing of quadnav_jax above `config`, so the entry points that live inside a layer (the
differentiable tools' mains) may use it.

Its modules, one job each (every name below is importable from `quadnav_jax.cli`):
    schema        the dataclasses' field types and docstrings; a key checked, a dict typed
    compose       compose_run_config (experiments/ and overrides), apply_overrides (a saved config)
                  and parse_overrides (the grammar, and the one unknown-option check)
    command_line  parse_command_line (overrides, --help, --print-config) and run_main (exit 2)
    outputs       the entry points' checks of their files, and JAX's compilation cache
"""

from __future__ import annotations

from quadnav_jax.cli.command_line import (
    EXIT_BAD_INPUT,
    EXPECTED_FAILURES,
    HELP_FLAGS,
    PRINT_CONFIG_FLAG,
    config_yaml,
    parse_command_line,
    run_main,
    usage,
)
from quadnav_jax.cli.compose import (
    EXPERIMENTS_DIR,
    apply_overrides,
    compose_run_config,
    config_groups,
    default_groups,
    parse_overrides,
)
from quadnav_jax.cli.outputs import check_output_paths, check_run_folder, enable_compilation_cache
from quadnav_jax.cli.schema import check_key, field_docs, section_class, typed_values

__all__ = [
    "EXIT_BAD_INPUT",
    "EXPECTED_FAILURES",
    "EXPERIMENTS_DIR",
    "HELP_FLAGS",
    "PRINT_CONFIG_FLAG",
    "apply_overrides",
    "check_key",
    "check_output_paths",
    "check_run_folder",
    "compose_run_config",
    "config_groups",
    "config_yaml",
    "default_groups",
    "enable_compilation_cache",
    "field_docs",
    "parse_command_line",
    "parse_overrides",
    "run_main",
    "section_class",
    "typed_values",
    "usage",
]
