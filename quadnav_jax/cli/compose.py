"""The two paths from a command line to a RunConfig: `compose_run_config` (hydra composes
experiments/config.yaml, its groups and the overrides) and `apply_overrides` (a saved config,
e.g. on resume, and plain overrides), both typed by `cli.schema`."""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from quadnav_jax.cli.schema import check_key, typed_run_config
from quadnav_jax.config import ConfigError, RunConfig, to_dict

# Package data, so a wheel finds the configs from any working directory (the checkout's top-level
# experiments/ is a link to this folder).
EXPERIMENTS_DIR = Path(str(resources.files("quadnav_jax") / "experiments"))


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


def parse_overrides(
    overrides: Sequence[str], *, program: str = "the command line", flags: Sequence[str] = ()
) -> list[Override]:
    """`key=value` strings parsed by hydra's override grammar (what `compose` itself uses). An
    argument starting with '-' is refused as an unknown option, the message naming `program`
    and the `flags` it takes besides overrides: the one such check of every command line."""
    options = [o for o in overrides if o.startswith("-")]
    if options:
        raise ConfigError(
            f"unknown option(s) {options}: {program} takes key=value overrides "
            "(e.g. experiment=goalA seed=1)"
            + "".join(f", {f}" for f in flags[:-1])
            + (f" and {flags[-1]}" if flags else "")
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
    return typed_run_config(OmegaConf.to_container(composed, resolve=True))  # type: ignore[arg-type]


def merged_config(base: Any, over: Any) -> Any:
    """`over` on top of `base` as hydra merges configs: mappings key by key (recursively),
    anything else replaced by `over`. Neither argument is changed."""
    if not (isinstance(base, dict) and isinstance(over, dict)):
        return over
    merged = dict(base)
    for key, value in over.items():
        merged[key] = merged_config(base.get(key), value)
    return merged


def _merge(values: dict[str, Any], parts: Sequence[str], value: Any) -> None:
    """Set dotted `parts` in nested `values`, merging a mapping into a section as hydra does."""
    for part in parts[:-1]:
        values = values[part]
    values[parts[-1]] = merged_config(values.get(parts[-1]), value)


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
    return typed_run_config(values)
