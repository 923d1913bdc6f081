"""`python -m quadnav_jax.video key=value ...`: film episode `video.episode` of each controller.

    python -m quadnav_jax.video experiment=goalA controllers=[pid1,pid2] out=runs/video-goalA
    python -m quadnav_jax.video experiment=goalA controllers=[agent] agent_run=RUN_DIR video.episode=3

Episode `video.episode` of the `final_eval_episodes` episodes seeded by `eval_seed`: the one the
evaluation flies under that index, so a video shows a row of its table.
"""

from __future__ import annotations

import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from quadnav_jax.runtime import configure_xla
from quadnav_jax.video.encode import require_encoder
from quadnav_jax.video.gl import NoGLBackendError, prepare_gl
from quadnav_jax.video.job import video_job
from quadnav_jax.video.recording import record_episode

PROG = "quadnav_jax.video"
KEYS = ("video", "controllers", "agent_run", "final_eval_episodes", "eval_seed", "out")
"""The keys its --help lists."""


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Compose the config from `argv`, fly each controller's episode, write one video each."""
    configure_xla()  # before the backend starts: XLA reads its flags then
    argv = list(sys.argv[1:] if argv is None else argv)
    # The config is composed before mujoco is imported: cli and config import neither.
    from quadnav_jax.cli import check_output_paths, parse_command_line

    config = parse_command_line(argv, PROG, __doc__, KEYS)
    options = config.video
    out_dir = Path(config.out) if config.out else Path("runs") / f"video-{config.name}"
    check_output_paths(config, folders={"out": out_dir})
    require_encoder(options.format)
    backend = prepare_gl()  # before the env imports mujoco: it binds its GL backend on import

    # Imported now, after the GL backend is chosen: these import mujoco.
    from quadnav_jax.controller_registry import build_controllers, check_controller_names
    from quadnav_jax.envs.quadnav_env import QuadNavEnv
    from quadnav_jax.video.render import render_video

    names = check_controller_names(config.controllers)
    env = QuadNavEnv(config.env)
    controllers = build_controllers(names, config, env)
    command = "python -m quadnav_jax.video " + shlex.join(argv)
    written = {}
    for name, controller in controllers.items():
        recording = record_episode(
            env, controller, config.eval_seed, config.final_eval_episodes, options.episode
        )
        job = video_job(
            recording,
            f"{config.name}: {name}, episode {options.episode}",
            options.fps,
            options.width,
            options.height,
            config.env.model_path,
        )
        path = out_dir / f"{config.name}_{name}_episode{options.episode}.{options.format}"
        render_video(job, path, options.fps, comment=command)
        steps = len(recording.position) - 1
        written[name] = {
            "path": str(path),
            "frames": len(job["captions"]),
            "termination": recording.termination,
            "steps": steps,
            "battery_used": recording.battery_used,
        }
        print(
            f"{name}: {recording.termination} after {steps} steps, battery used "
            f"{recording.battery_used:.1f}; wrote {path} ({len(job['captions'])} frames, MUJOCO_GL={backend})"
        )
    return {"command": command, "gl_backend": backend, "videos": written}


if __name__ == "__main__":
    # Start-up time: cli (hydra) loads here only to wrap main; main composes the config first.
    from quadnav_jax.cli import EXIT_BAD_INPUT, run_main

    try:
        run_main(main)
    except NoGLBackendError as err:
        sys.exit(f"skipped: {err}")
    except (ValueError, RuntimeError) as err:  # the encoder's and the episode index's messages
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT) from None
