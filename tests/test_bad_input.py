"""Bad command lines: each gives one `error:` line naming the key or file, exit code 2, no
traceback, and fails before anything is written or any JAX program is compiled.

One table (id, command line, entry point, expected fragment of the message). Most cases run
in-process through `cli.run_main` and the entry point's `main`; the compile check counts JAX's
backend-compile events. A handful also run as real subprocesses (`python -m ...`).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import pytest

from quadnav_jax import evaluate, train
from quadnav_jax.cli import EXIT_BAD_INPUT, apply_overrides, compose_run_config, run_main
from quadnav_jax.config import ConfigError, RunConfig, to_dict
from quadnav_jax.differentiable import gradient_health, tune_pid
from quadnav_jax.report import __main__ as report_main
from quadnav_jax.video import __main__ as video_main

MAINS = {
    "train": train.main,
    "evaluate": evaluate.main,
    "report": report_main.main,
    "video": video_main.main,
    "tune_pid": tune_pid.main,
    "gradient_health": gradient_health.main,
}
MODULES = {
    "train": "quadnav_jax.train",
    "evaluate": "quadnav_jax.evaluate",
    "report": "quadnav_jax.report",
    "video": "quadnav_jax.video",
    "tune_pid": "quadnav_jax.differentiable.tune_pid",
    "gradient_health": "quadnav_jax.differentiable.gradient_health",
}
# Added to a case's command line unless it sets the key itself: no persistent cache, small sizes.
BASE = {
    "train": ["env.physics=rigid", "compilation_cache_dir=", "progress_bar=false"],
    "evaluate": ["env.physics=rigid", "compilation_cache_dir=", "final_eval_episodes=2"],
}

# JAX's event for one XLA backend compile (jax._src.dispatch.BACKEND_COMPILE_EVENT).
BACKEND_COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"
COMPILES: list[str] = []
jax.monitoring.register_event_duration_secs_listener(
    lambda event, duration, **kwargs: (
        COMPILES.append(event) if event == BACKEND_COMPILE_EVENT else None
    )
)

BOOL = "must be true or false"
# (id, command line, entry point, fragment of the message). {file}: an existing file, {dir}: an
# empty folder, {missing}: a path that does not exist, {run}: a run folder (config.json and
# loop_state.json), {garbled_state} / {garbled_config} / {invalid_config}: runs with a broken file.
CASES = [
    ("resume=no", "resume=no", "train", f"resume='no' {BOOL}"),
    ("resume=yes", "resume=yes", "train", f"resume='yes' {BOOL}"),
    ("resume=on", "resume=on", "train", f"resume='on' {BOOL}"),
    ("resume=off", "resume=off", "train", f"resume='off' {BOOL}"),
    ("observe_battery=no", "env.observe_battery=no", "train", f"env.observe_battery='no' {BOOL}"),
    (
        "observe_battery=no on resume",
        "resume=true run_dir={run} env.observe_battery=no",
        "train",
        f"env.observe_battery='no' {BOOL}",
    ),
    ("seed=1.5", "seed=1.5", "train", "seed=1.5 must be an integer"),
    ("seed=abc", "seed=abc", "train", "seed='abc' must be an integer"),
    ("eval_seed=abc", "eval_seed=abc", "evaluate", "eval_seed='abc' must be an integer"),
    ("ou_sigma=nan", "agent.ou_sigma=nan", "train", "agent.ou_sigma=nan must be a finite number"),
    (
        "policy_noise=nan",
        "agent.policy_noise=nan",
        "train",
        "agent.policy_noise=nan must be a finite number",
    ),
    (
        "epsilon_start=nan",
        "agent.epsilon_start=nan",
        "train",
        "agent.epsilon_start=nan must be a finite number",
    ),
    (
        "target_success=nan",
        "target_success=nan",
        "train",
        "target_success=nan must be a finite number",
    ),
    (
        "target_success=2",
        "target_success=2",
        "train",
        "target_success=2.0 must be a probability in [0, 1]",
    ),
    (
        "target_battery=-1",
        "target_battery=-1",
        "train",
        "target_battery=-1.0 must be a finite number >= 0",
    ),
    (
        "critic_lr=1e30",
        "agent.critic_lr=1e30",
        "train",
        "agent.critic_lr=1e+30 must be in (0, 1.0]",
    ),
    (
        "tune_pid.lr=1e30",
        "tune_pid.lr=1e30 out={missing}.json",
        "tune_pid",
        "tune_pid.lr=1e+30 must be in (0, 1.0]",
    ),
    (
        "goal region upside down",
        "experiment=anygoal env.goal_region_low=[5,5,1] env.goal_region_high=[-5,-5,4]",
        "train",
        "env.goal_region_low=[5.0, 5.0, 1.0] must not exceed env.goal_region_high",
    ),
    (
        "noise_clip=-1",
        "agent.noise_clip=-1",
        "train",
        "agent.noise_clip=-1.0 must be a finite number >= 0",
    ),
    (
        "epsilon_decay=-1",
        "agent.epsilon_decay=-1",
        "train",
        "agent.epsilon_decay=-1.0 must be a finite number >= 0",
    ),
    (
        "max_grad_norm=-1",
        "agent.max_grad_norm=-1",
        "train",
        "agent.max_grad_norm=-1.0 must be a finite number >= 0",
    ),
    (
        "learning_starts>buffer",
        "learning_starts=1000000 buffer_size=1000",
        "train",
        "learning_starts=1000000 exceeds buffer_size=1000",
    ),
    (
        "buffer below replay minimum",
        "buffer_size=32 batch_size=16",
        "train",
        "buffer_size=32 must be at least 2 * num_envs = 128",
    ),
    (
        "goal_radius=100",
        "env.goal_radius=100",
        "train",
        "env.goal_radius=100.0 must be below env.arena_half_width=15.0",
    ),
    (
        "init_position_noise=1000",
        "env.init_position_noise=1000",
        "train",
        "env.init_position_noise=1000.0 must be at most 5",
    ),
    (
        "start outside arena",
        "env.start=[100,0,0]",
        "train",
        "env.start=[100.0, 0.0, 0.0] is outside the arena",
    ),
    (
        "goal within radius of start",
        "env.goals=[[0.2,0.2,1.0]] env.goal_radius=1.5",
        "train",
        "within env.goal_radius=1.5 of env.start",
    ),
    (
        "goal outside arena",
        "env.goals=[[0,30,2]]",
        "train",
        "goal (0.0, 30.0, 2.0) is outside the arena",
    ),
    (
        "checkpoint_every_seconds=0",
        "checkpoint_every_seconds=0",
        "train",
        "checkpoint_every_seconds=0.0 must be a positive",
    ),
    ("overwrite=yes", "overwrite=yes", "train", "overwrite='yes' must be true or false"),
    (
        "control_period=0.013",
        "env.control_period=0.013 run_dir={missing}",
        "train",
        "env.control_period=0.013 must be a whole number of the model's timestep",
    ),
    (
        "tune_pid control_period",
        "env.control_period=0.013 out={missing}.json",
        "tune_pid",
        "env.control_period=0.013 must be a whole number of the model's timestep",
    ),
    (
        "gradient_health control_period",
        "env.control_period=0.013",
        "gradient_health",
        "env.control_period=0.013 must be a whole number of the model's timestep",
    ),
    (
        "model_path missing",
        "env.model_path=/nonexistent.xml",
        "train",
        "env.model_path='/nonexistent.xml': MJCF model '/nonexistent.xml' not found",
    ),
    (
        "model_path not an MJCF",
        "env.model_path={file}",
        "evaluate",
        "env.model_path='{file}' is not an MJCF of the quadrotor: XML parse error",
    ),
    ("name=../../x", "name=../../x", "train", "name='../../x' must be a plain identifier"),
    (
        "actor_hidden_sizes=abc",
        "agent.actor_hidden_sizes=abc",
        "train",
        "agent.actor_hidden_sizes='abc' must be a list",
    ),
    ("goals=abc", "env.goals=abc", "train", "env.goals='abc' must be a list"),
    ("controllers=pid1", "controllers=pid1", "evaluate", "write controllers=[pid1]"),
    (
        "unknown controller",
        "controllers=[pid3]",
        "evaluate",
        "unknown controller(s) ['pid3']; valid choices",
    ),
    (
        "misspelled env key",
        "env.batery_capacity=3",
        "train",
        "valid keys of env.*: ['arena_half_width'",
    ),
    (
        "misspelled controller key",
        "env.controller.max_tlt=0.5",
        "train",
        "valid keys of env.controller.*: ['attitude_damping'",
    ),
    ("run_dir a file", "run_dir={file}", "train", "is an existing file; it must be a folder"),
    ("run_dir under a file", "run_dir={file}/run", "train", "cannot be created"),
    (
        "run_dir unwritable",
        "run_dir=/proc/quadnav_run",
        "train",
        "run_dir='/proc/quadnav_run' cannot be written",
    ),
    (
        "run_dir read-only",
        "run_dir=/sys/quadnav_run",
        "train",
        "run_dir='/sys/quadnav_run' cannot be written",
    ),
    (
        "compilation cache unwritable",
        "compilation_cache_dir=/proc/x",
        "train",
        "compilation_cache_dir='/proc/x' cannot be written",
    ),
    ("resume without a run", "resume=true run_dir={missing}", "train", "does not exist"),
    ("resume a non-run folder", "resume=true run_dir={dir}", "train", "config.json is missing"),
    (
        "resume garbled loop_state",
        "resume=true run_dir={garbled_state}",
        "train",
        "loop_state.json is not valid JSON",
    ),
    (
        "resume garbled config",
        "resume=true run_dir={garbled_config}",
        "train",
        "config.json is not valid JSON",
    ),
    (
        "resume invalid config",
        "resume=true run_dir={invalid_config}",
        "train",
        "config.json is not a valid run config: seed='abc' must be an integer",
    ),
    (
        "agent_run missing",
        "controllers=[nobattery] nobattery_run={missing}",
        "evaluate",
        "nobattery_run='{missing}' does not exist or is not a folder",
    ),
    ("evaluate out a file", "out={file}", "evaluate", "out='{file}' is an existing file"),
    ("report runs missing", "report.runs={missing}", "report", "is not a folder"),
    (
        "report out a file",
        "report.runs={dir} report.out={file}",
        "report",
        "report.out='{file}' is an existing file",
    ),
    ("video out a file", "out={file}", "video", "out='{file}' is an existing file"),
    (
        "tune_pid out a folder",
        "out={dir}",
        "tune_pid",
        "is an existing folder; it must be a file name",
    ),
    ("unknown option", "--seed=1", "train", "unknown option(s) ['--seed=1']"),
]
SUBPROCESS_CASES = [
    "control_period=0.013",
    "seed=abc",
    "resume a non-run folder",
    "evaluate out a file",
    "controllers=pid1",
]


def _write_run(folder: Path, config: dict | str, loop_state: str = "{}") -> Path:
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(config if isinstance(config, str) else json.dumps(config))
    (folder / "loop_state.json").write_text(loop_state)
    return folder


@pytest.fixture
def places(tmp_path: Path) -> dict[str, str]:
    """The inputs a command line names, under tmp_path/inputs (the working directory is apart)."""
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    (inputs / "file.txt").write_text("not a folder\n")
    (inputs / "empty").mkdir()
    saved = to_dict(RunConfig())
    return {
        "file": str(inputs / "file.txt"),
        "dir": str(inputs / "empty"),
        "missing": str(inputs / "missing"),
        "run": str(_write_run(inputs / "run", saved)),
        "garbled_state": str(_write_run(inputs / "garbled_state", saved, '{"iteration": 3, "epi')),
        "garbled_config": str(_write_run(inputs / "garbled_config", '{"name": "goalA", ')),
        "invalid_config": str(_write_run(inputs / "invalid_config", {**saved, "seed": "abc"})),
    }


def _command_line(entry: str, line: str, places: dict[str, str]) -> list[str]:
    argv = line.format(**places).split()
    keys = {a.split("=", 1)[0] for a in argv}
    return argv + [a for a in BASE.get(entry, []) if a.split("=", 1)[0] not in keys]


def _listing(folder: Path) -> list[tuple[str, int]]:
    return sorted(
        (str(p.relative_to(folder)), p.stat().st_size if p.is_file() else -1)
        for p in folder.rglob("*")
    )


@pytest.fixture
def in_process(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture):
    """Run an entry point as `python -m` would (run_main), in an empty working directory; return
    (exit code, stderr). The SIGTERM handler train installs is put back afterwards."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    previous = signal.getsignal(signal.SIGTERM)

    def run(entry: str, argv: list[str]) -> tuple[int, str]:
        monkeypatch.setattr(sys, "argv", [MODULES[entry], *argv])
        capsys.readouterr()
        with pytest.raises(SystemExit) as exit_info:
            run_main(MAINS[entry])
        return exit_info.value.code, capsys.readouterr().err

    yield run
    signal.signal(signal.SIGTERM, previous)
    assert list(cwd.iterdir()) == [], "a failing command line wrote into the working directory"


def test_the_compile_counter_sees_a_compile():
    """The reference the cases below rely on: a fresh jitted function shows up as a compile."""
    before = len(COMPILES)
    jax.jit(lambda x: x * 3.0 + 1.0)(jnp.arange(7.0)).block_until_ready()
    assert len(COMPILES) > before


@pytest.mark.parametrize("case_id, line, entry, fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_message_and_exit_code_2(
    case_id, line, entry, fragment, places, in_process, tmp_path
):
    if case_id == "run_dir read-only" and not _unwritable("/sys"):
        pytest.skip("/sys is writable here")
    inputs = tmp_path / "inputs"
    before = _listing(inputs)
    compiles = len(COMPILES)
    code, err = in_process(entry, _command_line(entry, line, places))
    lines = err.strip().splitlines()
    assert code == EXIT_BAD_INPUT, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert fragment.format(**places) in lines[0]
    assert len(COMPILES) == compiles, "the command line was rejected only after a JAX compile"
    assert _listing(inputs) == before, "a failing command line changed its inputs"


def _unwritable(folder: str) -> bool:
    try:
        os.rmdir(os.path.join(folder, ".probe"))
    except OSError:
        pass
    try:
        os.mkdir(os.path.join(folder, ".probe"))
    except OSError:
        return True
    os.rmdir(os.path.join(folder, ".probe"))
    return False


def test_a_read_only_folder_is_refused(tmp_path, in_process):
    """A folder without write permission (root may write anyway: then the OS allows the run)."""
    read_only = tmp_path / "read_only"
    read_only.mkdir()
    read_only.chmod(0o555)
    try:
        if not _unwritable(str(read_only)):
            pytest.skip("running as a user that writes into mode 555 folders (root)")
        code, err = in_process("train", _command_line("train", f"run_dir={read_only}/run", {}))
        assert code == EXIT_BAD_INPUT and f"run_dir='{read_only}/run' cannot be written" in err
    finally:
        read_only.chmod(0o755)


@pytest.mark.parametrize(
    "override",
    ["resume=no", "env.observe_battery=no", "seed=1.5", "agent.ou_sigma=nan", "controllers=pid1"],
)
def test_a_value_is_refused_alike_on_both_paths(override):
    """Composition and resume (a saved config plus overrides) give one message."""
    with pytest.raises(ConfigError) as composed:
        compose_run_config([override])
    with pytest.raises(ConfigError) as resumed:
        apply_overrides(RunConfig(), [override])
    assert str(composed.value) == str(resumed.value)


def test_observe_battery_no_reads_alike_from_train_and_resume(places, in_process):
    fresh = in_process("train", _command_line("train", "env.observe_battery=no", places))
    resumed = in_process(
        "train", _command_line("train", "resume=true run_dir={run} env.observe_battery=no", places)
    )
    assert fresh == resumed and fresh[0] == EXIT_BAD_INPUT


def _subprocess_env() -> dict[str, str]:
    root = str(Path(__file__).resolve().parents[1])
    return dict(
        os.environ,
        JAX_PLATFORMS="cpu",
        PYTHONPATH=os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]),
    )


@pytest.mark.parametrize("case_id", SUBPROCESS_CASES)
def test_bad_input_in_a_real_process(case_id, places, tmp_path):
    _, line, entry, fragment = next(c for c in CASES if c[0] == case_id)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    result = subprocess.run(
        [sys.executable, "-m", MODULES[entry], *_command_line(entry, line, places)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env=_subprocess_env(),
    )
    assert result.returncode == EXIT_BAD_INPUT, result.stdout + result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    assert fragment.format(**places) in result.stderr.strip().splitlines()[-1]
    assert list(cwd.iterdir()) == [] and not Path(places["missing"]).exists()


def test_sigterm_during_set_up_is_not_silent(tmp_path):
    """A SIGTERM before training's own handler: a line on stderr and a non-zero exit."""
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "quadnav_jax.train",
            "env.physics=rigid",
            "compilation_cache_dir=",
            f"run_dir={tmp_path / 'run'}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env=_subprocess_env(),
    )
    time.sleep(1.0)  # inside the imports and the composition: seconds before training starts
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == train.EXIT_TERMINATED_EARLY, err
    assert "terminated by signal 15 before training started" in err
