"""quadnav_jax.video: the recorded episode is the evaluator's episode; frames render where an
OpenGL backend exists (EGL, OSMesa, GLFW), and a clear message says why not where none does."""

from __future__ import annotations

import os
import subprocess
import sys

import jax
import numpy as np
import pytest
from PIL import Image

from quadnav_jax import video

TINY = ["experiment=goalA", "env.physics=rigid", "env.max_episode_steps=6", "final_eval_episodes=3"]


def _gl_backend_or_skip() -> str:
    try:
        return video.find_gl_backend()
    except video.NoGLBackendError as err:
        message = str(err)
        assert message.startswith(video.NO_GL_MESSAGE) and "MUJOCO_GL=" in message
        assert "libosmesa6" in message  # says how to get one
        pytest.skip(message)


def test_no_backend_gives_a_clear_message(monkeypatch):
    monkeypatch.setattr(video, "_probe", lambda backend, timeout_s=120.0: "cannot open display")
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    video.find_gl_backend.cache_clear()
    try:
        with pytest.raises(video.NoGLBackendError, match=video.NO_GL_MESSAGE) as err:
            video.find_gl_backend()
    finally:
        video.find_gl_backend.cache_clear()
    assert "MUJOCO_GL=egl: cannot open display" in str(err.value)
    assert "MUJOCO_GL=osmesa: cannot open display" in str(err.value)


def test_video_arguments():
    options, rest = video.split_video_arguments(["experiment=goalB", "episode=4", "fps=10", "format=mp4"])
    assert rest == ["experiment=goalB"]
    assert options == {"episode": 4, "fps": 10, "format": "mp4", "width": 480, "height": 360}
    with pytest.raises(ValueError, match="valid choices"):
        video.split_video_arguments(["format=avi"])
    with pytest.raises(ValueError, match="must be a int"):
        video.split_video_arguments(["episode=first"])


def test_interpolated_poses_keep_the_control_steps():
    position = np.array([[0.0, 0, 0], [1, 0, 0], [1, 2, 0]])
    half_turn = np.array([np.cos(0.5), 0, 0, np.sin(0.5)])
    quat = np.stack([[1.0, 0, 0, 0], -half_turn, -half_turn])  # -q: the same attitude as q
    positions, quats = video.interpolate_poses(position, quat, 4)
    assert positions.shape == (9, 3) and quats.shape == (9, 4)
    np.testing.assert_allclose(positions[::4], position)
    np.testing.assert_allclose(positions[2], [0.5, 0, 0])
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0)
    assert np.all(quats[1:4, 0] > 0.8)  # the short way from identity, not through a flip


def test_recorded_episode_is_the_evaluators_episode():
    from quadnav_jax.cli import compose_run_config
    from quadnav_jax.envs.quadnav_env import QuadNavEnv
    from quadnav_jax.evaluation import build_controllers, evaluate_controllers

    config = compose_run_config([*TINY, "env.max_episode_steps=10"])
    env = QuadNavEnv(config.env)
    controller = build_controllers(["straight_line"], config, env)["straight_line"]
    batch = evaluate_controllers(env, {"straight_line": controller}, jax.random.PRNGKey(config.eval_seed),
                                 num_episodes=config.final_eval_episodes)["straight_line"]
    episode = 2
    recording = video.record_episode(env, controller, *video.episode_keys(config.eval_seed, 3, episode))
    length = int(batch.length[episode])
    assert len(recording.position) == length + 1
    np.testing.assert_allclose(recording.position, np.asarray(batch.position[episode, : length + 1]), atol=1e-4)
    np.testing.assert_allclose(recording.battery_used, float(batch.battery_used[episode]), rtol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(recording.quat, axis=1), 1.0, atol=1e-5)
    with pytest.raises(ValueError, match="final_eval_episodes"):
        video.episode_keys(config.eval_seed, 3, 3)


def test_cli_writes_a_gif(tmp_path):
    backend = _gl_backend_or_skip()
    command = [sys.executable, "-m", "quadnav_jax.video", *TINY, "controllers=[straight_line]",
               "width=96", "height=72", "fps=8", f"out={tmp_path}"]
    env = dict(os.environ, JAX_PLATFORMS="cpu", MUJOCO_GL=backend)
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    path = tmp_path / "goalA_straight_line_episode0.gif"
    assert f"wrote {path}" in result.stdout
    with Image.open(path) as gif:
        assert gif.size == (96, 72) and gif.n_frames > 6
        assert b"quadnav_jax.video" in gif.info["comment"]
        first = np.asarray(gif.convert("RGB"), float)
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"), float)
    assert first.std() > 10  # a scene, not a blank buffer
    assert np.abs(first - last).mean() > 1  # the camera followed the vehicle


def test_render_video_from_a_process_bound_to_another_backend(tmp_path):
    """In this pytest process mujoco may already be bound to a GL backend that cannot render;
    render_video then renders in a child process."""
    _gl_backend_or_skip()
    t = np.linspace(0, 1, 3)[:, None]
    recording = video.EpisodeRecording(
        position=np.hstack([-t, t, 0.1 + t]), quat=np.tile([1.0, 0, 0, 0], (3, 1)),
        battery=np.array([200.0, 198.2, 196.4]), distance=np.array([3.0, 2.0, 1.0]),
        goal=np.array([-2.0, 2.0, 1.5]), termination="time_limit", battery_used=3.6,
        control_period=0.25, goal_radius=0.5, battery_capacity=200.0)
    job = video.video_job(recording, "synthetic", fps=8, width=64, height=48)
    assert len(job["captions"]) == len(job["position"]) == 2 * 2 + 1 + 8  # 2 frames a step, 1 s held
    path = video.render_video(job, tmp_path / "synthetic.gif", fps=8, comment="test")
    with Image.open(path) as gif:
        assert gif.size == (64, 48) and gif.n_frames >= 5
