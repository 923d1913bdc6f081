"""`--help` / `-h` of every entry point: exit 0 with the call's syntax, the config groups and their
options as the experiments folder holds them, where the keys are documented, and examples; a real
unknown option is still a one-line error with exit code 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from quadnav_jax import evaluate
from quadnav_jax.apps import train_brax
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import ConfigError, replace, to_dict
from quadnav_jax.differentiable import apg, gradient_health, lower_bound, tune_pid
from quadnav_jax.report import __main__ as report_main
from quadnav_jax.training import checkpoint
from quadnav_jax.video import __main__ as video_main

REPO = Path(__file__).resolve().parents[1]
# Read from the files, not from the package's own listing: the help must follow the folder.
EXPERIMENTS = REPO / "quadnav_jax" / "experiments"

# Entry points called in-process (module, its main). quadnav_jax.train runs as a real process
# below: its main changes process-wide JAX settings (runtime.unroll_threefry_on_cpu).
MAINS = {
    "quadnav_jax.evaluate": evaluate.main,
    "quadnav_jax.report": report_main.main,
    "quadnav_jax.video": video_main.main,
    "quadnav_jax.apps.train_brax": train_brax.main,
    "quadnav_jax.differentiable.apg": apg.main,
    "quadnav_jax.differentiable.tune_pid": tune_pid.main,
    "quadnav_jax.differentiable.lower_bound": lower_bound.main,
    "quadnav_jax.differentiable.gradient_health": gradient_health.main,
}


def _group_options() -> dict[str, tuple[list[str], str]]:
    """{group: (its yaml files' stems, the default of config.yaml)} read from the folder."""
    defaults = yaml.safe_load((EXPERIMENTS / "config.yaml").read_text())["defaults"]
    default = {k: v for d in defaults if isinstance(d, dict) for k, v in d.items()}
    return {
        group: (sorted(p.stem for p in (EXPERIMENTS / group).glob("*.yaml")), default[group])
        for group in ("experiment", "algo", "preset")
    }


def _check_help_text(prog: str, text: str) -> None:
    assert text.startswith(f"usage: python -m {prog} [-h] [--print-config] [key=value ...]")
    lines = [line.strip() for line in text.splitlines()]
    for group, (options, default) in _group_options().items():
        assert len(options) >= 2 and default in options
        expected = f"{group}=" + " | ".join(o + "*" * (o == default) for o in options)
        assert expected in lines, f"{prog}: {group} options missing or stale"
    assert "key=value" in text and "env.physics=rigid" in text and "key=[a,b]" in text
    assert "quadnav_jax/config/" in text  # where every key, its default and description live
    examples = [line for line in lines if line.startswith(f"python -m {prog} ")]
    assert examples and all("=" in line for line in examples)  # the description's examples
    assert f"keys {prog} reads (default values):" in text


@pytest.mark.parametrize("flag", ["--help", "-h"])
@pytest.mark.parametrize("prog", MAINS)
def test_help_prints_the_call_and_exits_0(prog, flag, capsys):
    with pytest.raises(SystemExit) as exit_info:
        MAINS[prog]([flag, "seed=not-a-number"])  # help wins over a bad override
    assert exit_info.value.code == 0
    _check_help_text(prog, capsys.readouterr().out)


@pytest.mark.parametrize("prog", MAINS)
def test_an_unknown_option_is_an_error(prog):
    with pytest.raises(ConfigError, match=r"unknown option\(s\) \['--helpme'\].*--help"):
        MAINS[prog](["--helpme"])


def _train(*args: str) -> subprocess.CompletedProcess:
    """`python -m quadnav_jax.train *args` in a process of its own."""
    return subprocess.run(
        [sys.executable, "-m", "quadnav_jax.train", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=REPO,
    )


def test_train_help_as_a_process():
    done = _train("--help")
    assert done.returncode == 0, done.stderr
    _check_help_text("quadnav_jax.train", done.stdout)
    assert "  total_env_steps=200000  Training budget" in done.stdout
    assert "resume=true" in done.stdout  # the resume example
    bad = _train("--goal", "A")
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.strip().splitlines() == [
        "error: unknown option(s) ['--goal']: quadnav_jax.train takes key=value overrides "
        "(e.g. experiment=goalA seed=1), --print-config and --help"
    ]


def test_train_print_config_of_a_resume_is_the_saved_config(tmp_path):
    """--print-config with resume=true prints the run's saved config with the command line's
    budgets, and writes nothing (the run folder: a saved config and loop state, as training
    leaves them)."""
    saved = compose_run_config(["experiment=goalA", "env.physics=rigid", "seed=4"])
    checkpoint.save_run_config(tmp_path, saved)
    checkpoint.write_json(tmp_path / checkpoint.LOOP_STATE_FILE, {"iteration": 3})
    before = sorted(p.name for p in tmp_path.iterdir())
    done = _train(
        "--print-config",
        "resume=true",
        f"run_dir={tmp_path}",
        "total_env_steps=4096",
        "experiment=goalB",
    )
    assert done.returncode == 0, done.stderr
    assert "ignored on resume" in done.stdout
    printed = yaml.safe_load(done.stdout.split("\n", 1)[1])  # after the note's line
    expected = to_dict(replace(saved, resume=True, run_dir=str(tmp_path), total_env_steps=4096))
    assert printed == expected
    assert printed["name"] == "goalA" and printed["env"]["physics"] == "rigid"
    assert sorted(p.name for p in tmp_path.iterdir()) == before
