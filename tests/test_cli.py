"""The command line: both paths to a RunConfig (compose and apply_overrides) read a value the same
way, unknown keys name the valid keys of their own level, and --help / --print-config exit 0."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
import yaml

from quadnav_jax.cli import (
    EXPERIMENTS_DIR,
    apply_overrides,
    compose_run_config,
    parse_command_line,
    parse_overrides,
    typed_values,
)
from quadnav_jax.config import ConfigError, EnvConfig, RunConfig, to_dict

# Each path from a command line to a RunConfig: composing experiments/, and overriding a saved config.
PATHS = {
    "compose": compose_run_config,
    "apply_overrides": lambda overrides: apply_overrides(RunConfig(), overrides),
}


class Rejected(str):
    """The expected ConfigError text of a case (a plain str is an expected value)."""


# (override, dotted key, expected value or Rejected(text)). The values are hydra's grammar: true and
# false in any case are booleans; yes/no/on/off/1/0 are not booleans, so a bool key rejects them.
VALUE_CASES = [
    ("resume=true", "resume", True),
    ("resume=false", "resume", False),
    ("resume=TRUE", "resume", True),
    ("resume=False", "resume", False),
    ("resume=no", "resume", Rejected("resume='no' must be true or false")),
    ("resume=yes", "resume", Rejected("resume='yes' must be true or false")),
    ("resume=off", "resume", Rejected("resume='off' must be true or false")),
    ("resume=1", "resume", Rejected("resume=1 must be true or false")),
    (
        "env.observe_battery=no",
        "env.observe_battery",
        Rejected("env.observe_battery='no' must be true or false"),
    ),
    ("env.observe_battery=false", "env.observe_battery", False),
    ("progress_bar=on", "progress_bar", Rejected("progress_bar='on' must be true or false")),
    ("seed=3", "seed", 3),
    ("seed=abc", "seed", Rejected("seed='abc' must be an integer")),
    ("seed=1.5", "seed", Rejected("seed=1.5 must be an integer")),
    ("seed=true", "seed", Rejected("seed=True must be an integer")),
    ("env.battery_capacity=150", "env.battery_capacity", 150.0),
    ("env.battery_capacity=1e2", "env.battery_capacity", 100.0),
    (
        "env.battery_capacity=full",
        "env.battery_capacity",
        Rejected("env.battery_capacity='full' must be a number"),
    ),
    ("name=123", "name", "123"),
    ("compilation_cache_dir=", "compilation_cache_dir", ""),
    ("controllers=[pid1,pid2]", "controllers", ("pid1", "pid2")),
    ("controllers=pid1", "controllers", Rejected("controllers='pid1' must be a list")),
    ("env.goals=[[1,2,3]]", "env.goals", ((1.0, 2.0, 3.0),)),
    ("env.goals=abc", "env.goals", Rejected("env.goals='abc' must be a list")),
    ("env.start=[1,2]", "env.start", Rejected("env.start=[1, 2] must hold 3 values")),
    ("agent.actor_hidden_sizes=[32,32]", "agent.actor_hidden_sizes", (32, 32)),
    ("agent.actor_hidden_sizes=abc", "agent.actor_hidden_sizes", Rejected("must be a list")),
    ("gradient_health.horizons=[10,1,10]", "gradient_health.horizons", (1, 10)),
    ("apg.stop_on_solve=true", "apg.stop_on_solve", True),
    (
        "apg.stop_on_solve=no",
        "apg.stop_on_solve",
        Rejected("apg.stop_on_solve='no' must be true or false"),
    ),
    ("env=3", "env", Rejected("env is a section")),
]

# (override, the level whose keys the message must list, a key of that level, the suggestion).
UNKNOWN_KEY_CASES = [
    ("env.batery_capacity=150", "env.*", "battery_capacity", "env.battery_capacity"),
    ("agent.tua=0.1", "agent.*", "tau", "agent.tau"),
    ("env.controller.max_tit=0.5", "env.controller.*", "max_tilt", "env.controller.max_tilt"),
    ("tune_pid.iteration=2", "tune_pid.*", "iterations", "tune_pid.iterations"),
    ("sed=1", "the top level", "seed", "seed"),
]


def _get(config: object, key: str) -> object:
    for part in key.split("."):
        config = getattr(config, part)
    return config


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("override, key, expected", VALUE_CASES)
def test_a_value_reads_the_same_on_both_paths(path, override, key, expected):
    build = PATHS[path]
    if isinstance(expected, Rejected):
        with pytest.raises(ConfigError, match=re.escape(expected)):
            build([override])
    else:
        assert _get(build([override]), key) == expected


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("override, level, valid_key, suggestion", UNKNOWN_KEY_CASES)
def test_an_unknown_key_lists_the_keys_of_its_own_level(
    path, override, level, valid_key, suggestion
):
    with pytest.raises(ConfigError) as err:
        PATHS[path]([override])
    message = str(err.value)
    assert f"valid keys of {level}:" in message and f"did you mean {suggestion}?" in message
    listed = message.split(f"valid keys of {level}: ")[1]
    assert f"'{valid_key}'" in listed
    # Only that level's keys: a top-level key is listed only when the level is the top level.
    assert ("'num_envs'" in listed) == (level == "the top level")


def test_a_key_below_a_value_is_an_error():
    for build in PATHS.values():
        with pytest.raises(ConfigError, match="'env.physics' is a value, not a section"):
            build(["env.physics.x=1"])


def test_both_paths_give_the_same_config():
    overrides = [
        "seed=4",
        "env.physics=rigid",
        "env.battery_capacity=150",
        "resume=true",
        "agent.actor_hidden_sizes=[32,32]",
        "tune_pid.iterations=2",
        "env.controller.max_tilt=0.5",
        "env={goal_radius: 0.75}",
    ]
    composed = compose_run_config(overrides)
    # The base of both: the composed defaults (the config groups, e.g. algo=td3, change RunConfig()'s).
    assert composed == apply_overrides(compose_run_config([]), overrides)
    assert (
        composed.env.goal_radius == 0.75 and composed.env.battery_capacity == 150.0
    )  # a merge, as hydra does
    assert dataclasses.replace(RunConfig(), seed=4) != composed


def test_apply_overrides_keeps_the_saved_groups(capsys):
    saved = compose_run_config(["experiment=goalB"])
    resumed = apply_overrides(saved, ["experiment=goalA", "total_env_steps=4096"])
    assert resumed.name == "goalB" and resumed.env.goals == ((5.0, -10.0, 2.0),)
    assert resumed.total_env_steps == 4096
    assert "ignored on resume" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="only plain key=value"):
        apply_overrides(saved, ["~seed"])


def test_print_config_prints_the_resolved_config_and_exits_0(capsys):
    overrides = ["experiment=goalB", "algo=ddpg", "seed=7", "tune_pid.iterations=2"]
    with pytest.raises(SystemExit) as exit_info:
        parse_command_line(["--print-config", *overrides], "quadnav_jax.train")
    assert exit_info.value.code == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed == to_dict(compose_run_config(overrides))
    assert (
        printed["agent"]["algo"] == "ddpg"
        and printed["seed"] == 7
        and printed["tune_pid"]["iterations"] == 2
    )


def test_print_config_shows_what_resolve_returns(capsys):
    saved = compose_run_config(["experiment=goalB"])
    with pytest.raises(SystemExit):
        parse_command_line(
            ["--print-config", "resume=true", "seed=2"],
            "quadnav_jax.train",
            resolve=lambda config, overrides: apply_overrides(saved, overrides),
        )
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["name"] == "goalB" and printed["seed"] == 2 and printed["resume"] is True


def test_without_flags_the_command_line_is_composed():
    assert parse_command_line(["seed=5"], "quadnav_jax.train") == compose_run_config(["seed=5"])
    with pytest.raises(ConfigError, match=r"unknown option\(s\) \['--goal'\]"):
        parse_command_line(["--goal", "A"], "quadnav_jax.differentiable.tune_pid")


LIBRARY_UNKNOWN_OPTION = (
    "unknown option(s) ['--goal']: the command line takes key=value overrides "
    "(e.g. experiment=goalA seed=1)"
)


@pytest.mark.parametrize("path", PATHS)
def test_an_option_is_refused_on_both_paths(path):
    with pytest.raises(ConfigError) as error:
        PATHS[path](["seed=1", "--goal"])
    assert str(error.value) == LIBRARY_UNKNOWN_OPTION


def test_the_entry_points_unknown_option_comes_from_parse_overrides(monkeypatch):
    """One rule for every command line: parse_command_line names its program and flags through
    parse_overrides' check (a stand-in with another message shows whose message arrives)."""
    from quadnav_jax.cli import command_line

    calls = []

    def recording(overrides, **names):
        calls.append(names)
        return parse_overrides(overrides, **names)

    monkeypatch.setattr(command_line, "parse_overrides", recording)
    with pytest.raises(ConfigError) as error:
        parse_command_line(["--print-config", "--goal"], "quadnav_jax.evaluate")
    assert calls == [dict(program="quadnav_jax.evaluate", flags=("--print-config", "--help"))]
    assert str(error.value) == (
        "unknown option(s) ['--goal']: quadnav_jax.evaluate takes key=value overrides "
        "(e.g. experiment=goalA seed=1), --print-config and --help"
    )
    with pytest.raises(ConfigError, match=r"x takes key=value overrides \(e.g. [^)]*\) and -v$"):
        parse_overrides(["-q"], program="x", flags=("-v",))


def test_the_unknown_option_check_is_written_once():
    package = Path(parse_overrides.__code__.co_filename).parent
    holders = [p.name for p in sorted(package.glob("*.py")) if "unknown option" in p.read_text()]
    assert holders == ["compose.py"]


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_lists_the_groups_of_the_experiments_folder_and_the_keys(flag, capsys):
    with pytest.raises(SystemExit) as exit_info:
        parse_command_line(
            [flag, "seed=abc"],
            "quadnav_jax.differentiable.tune_pid",
            "Tune the PID.",
            keys=("tune_pid", "seed"),
        )
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: python -m quadnav_jax.differentiable.tune_pid")
    assert "Tune the PID." in text and "--print-config" in text and "quadnav_jax/config/" in text
    defaults = yaml.safe_load((EXPERIMENTS_DIR / "config.yaml").read_text())["defaults"]
    for group in ("experiment", "algo", "preset"):
        line = next(line for line in text.splitlines() if line.strip().startswith(f"{group}="))
        options = sorted(p.stem for p in Path(EXPERIMENTS_DIR, group).glob("*.yaml"))
        default = next(d[group] for d in defaults if isinstance(d, dict) and group in d)
        assert line.strip() == f"{group}=" + " | ".join(o + "*" * (o == default) for o in options)
    assert "  tune_pid.iterations=40  Adam steps." in text
    assert "  seed=0  Seed of the whole run" in text


def test_every_field_of_every_section_is_typed():
    """The schema walk knows every field type in quadnav_jax.config (a new type must be taught to it)."""

    def walk(cls: type, level: str) -> None:
        values = to_dict(cls())
        config = compose_run_config(
            [
                f"{level}{name}={_text(value)}"
                for name, value in values.items()
                if not isinstance(value, dict)
            ]
        )
        leaves = {k: v for k, v in values.items() if not isinstance(v, dict)}
        composed = to_dict(_get(config, level[:-1]) if level else config)
        assert {k: composed[k] for k in leaves} == leaves  # sections: walked below
        for field in dataclasses.fields(cls):
            if dataclasses.is_dataclass(getattr(cls(), field.name)):
                walk(type(getattr(cls(), field.name)), f"{level}{field.name}.")

    walk(RunConfig, "")
    assert EnvConfig().controller == compose_run_config([]).env.controller


def _text(value: object) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return "[" + ",".join(_text(v) for v in value) + "]"
    return f"'{value}'" if isinstance(value, str) else str(value)


# Names of this module only (quadnav_jax.config exports none of them): the schema must resolve a
# class's annotations in the class's own module, as a section added to a config submodule would be.
GainPair = tuple[float, float]


@dataclasses.dataclass(frozen=True)
class _Gains:
    pair: GainPair = (1.0, 2.0)
    label: str = "a"


@dataclasses.dataclass(frozen=True)
class _Tuning:
    gains: _Gains = dataclasses.field(default_factory=_Gains)
    steps: int = 3


def test_field_types_are_resolved_in_the_module_of_each_class():
    typed = typed_values(_Tuning, {"steps": 5, "gains": {"pair": [3, 4], "label": 12}})
    assert typed == {"steps": 5, "gains": {"pair": (3.0, 4.0), "label": "12"}}
    assert all(type(v) is float for v in typed["gains"]["pair"])  # GainPair's float, not int
    with pytest.raises(ConfigError, match=re.escape("gains.pair=[1] must hold 2 values")):
        typed_values(_Tuning, {"gains": {"pair": [1]}})
    with pytest.raises(ConfigError, match="gains is a section"):
        typed_values(_Tuning, {"gains": 3})
