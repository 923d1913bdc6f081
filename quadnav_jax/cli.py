"""Hydra composition of the `python -m quadnav_jax.<entry> key=value ...` command lines."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from quadnav_jax.config import ConfigError, RunConfig, run_config_from_dict, to_dict

EXPERIMENTS_DIR = Path(__file__).resolve().parents[1] / "experiments"


def compose_run_config(overrides: Sequence[str] = ()) -> RunConfig:
    """The validated RunConfig of `experiments/config.yaml` with hydra-style `overrides`."""
    if not EXPERIMENTS_DIR.is_dir():
        raise ConfigError(f"experiment configs not found at {EXPERIMENTS_DIR}; install with pip install -e .")
    # The defaults come from the dataclasses: the single source of truth for every key.
    ConfigStore.instance().store(name="base", node=to_dict(RunConfig()))
    try:
        with initialize_config_dir(config_dir=str(EXPERIMENTS_DIR), version_base="1.3"):
            composed = compose(config_name="config", overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as err:
        message = f"bad command line {list(overrides)}: {err}"
        if "Could not override" in message:
            message += f"\nvalid top-level keys: {sorted(to_dict(RunConfig()))}"
        raise ConfigError(message) from None
    values = OmegaConf.to_container(composed, resolve=True)
    return run_config_from_dict(values)  # type: ignore[arg-type]
