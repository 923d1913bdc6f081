"""quadnav_jax.video: the recorded episode is the evaluator's episode; the camera keeps the goal and
the vehicle in the image (checked against MuJoCo's own camera geometry, no GL needed); frames
render where an OpenGL backend exists (EGL, OSMesa, GLFW), and a clear message says why not where
none does."""

from __future__ import annotations

import os
import subprocess
import sys

import jax
import numpy as np
import pytest
from PIL import Image

from quadnav_jax import video
from quadnav_jax.cli import compose_run_config
from quadnav_jax.config import ConfigError
from quadnav_jax.video import gl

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
    monkeypatch.setattr(gl, "probe", lambda backend, timeout_s=120.0: "cannot open display")
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    video.find_gl_backend.cache_clear()
    try:
        with pytest.raises(video.NoGLBackendError, match=video.NO_GL_MESSAGE) as err:
            video.find_gl_backend()
    finally:
        video.find_gl_backend.cache_clear()
    assert "MUJOCO_GL=egl: cannot open display" in str(err.value)
    assert "MUJOCO_GL=osmesa: cannot open display" in str(err.value)


def test_video_options_are_config_overrides():
    config = compose_run_config(
        ["experiment=goalB", "video.episode=4", "video.fps=10", "video.format=mp4"]
    )
    assert config.name == "goalB"
    assert (config.video.episode, config.video.fps, config.video.format) == (4, 10, "mp4")
    assert (config.video.width, config.video.height) == (480, 360)  # defaults from config/tools.py
    with pytest.raises(ConfigError, match="valid choices"):
        compose_run_config(["video.format=avi"])
    with pytest.raises(ConfigError):
        compose_run_config(["video.episode=first"])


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
    from quadnav_jax.controller_registry import build_controllers
    from quadnav_jax.envs.quadnav_env import QuadNavEnv
    from quadnav_jax.evaluation import evaluate_controllers

    config = compose_run_config([*TINY, "env.max_episode_steps=10"])
    env = QuadNavEnv(config.env)
    controller = build_controllers(["straight_line"], config, env)["straight_line"]
    batch = evaluate_controllers(
        env,
        {"straight_line": controller},
        jax.random.PRNGKey(config.eval_seed),
        num_episodes=config.final_eval_episodes,
    )["straight_line"]
    episode = 2
    recording = video.record_episode(env, controller, config.eval_seed, 3, episode)
    length = int(batch.length[episode])
    assert len(recording.position) == length + 1
    np.testing.assert_allclose(
        recording.position, np.asarray(batch.position[episode, : length + 1]), atol=1e-4
    )
    np.testing.assert_allclose(
        recording.battery_used, float(batch.battery_used[episode]), rtol=1e-5
    )
    np.testing.assert_allclose(np.linalg.norm(recording.quat, axis=1), 1.0, atol=1e-5)
    with pytest.raises(ValueError, match="final_eval_episodes"):
        video.record_episode(env, controller, config.eval_seed, 3, 3)


def _inside_image(model, lookat, distance, azimuth, elevation, points, width, height) -> np.ndarray:
    """[P] bool: each point in front of MuJoCo's free camera and inside its image, from the camera
    frame and frustum mjv_updateScene computes (MuJoCo's own geometry; no rendering)."""
    import mujoco

    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:], camera.distance, camera.azimuth, camera.elevation = (
        lookat,
        distance,
        azimuth,
        elevation,
    )
    scene = mujoco.MjvScene(model, maxgeom=100)
    mujoco.mjv_updateScene(
        model,
        data,
        mujoco.MjvOption(),
        mujoco.MjvPerturb(),
        camera,
        mujoco.mjtCatBit.mjCAT_ALL,
        scene,
    )
    eye = scene.camera[0]
    forward, up = np.asarray(eye.forward), np.asarray(eye.up)
    right = np.cross(forward, up)
    relative = np.asarray(points) - np.asarray(eye.pos)
    depth = relative @ forward
    half_height = eye.frustum_top / eye.frustum_near
    half_width = half_height * width / height
    return (
        (depth > 0)
        & (np.abs(relative @ up) < 0.95 * half_height * depth)
        & (np.abs(relative @ right) < 0.95 * half_width * depth)
    )


def test_camera_frames_goal_and_vehicle_in_every_frame():
    """A whole goal-A clip: the goal and the vehicle project inside the image in every frame (the
    old camera, following the vehicle at 5 m, lost the goal for part of this clip)."""
    import mujoco

    from quadnav_jax.controller_registry import build_controllers
    from quadnav_jax.envs.quadnav_env import QuadNavEnv
    from quadnav_jax.physics.model import resolve_model_path

    config = compose_run_config(["experiment=goalA", "env.physics=rigid", "final_eval_episodes=1"])
    env = QuadNavEnv(config.env)
    controller = build_controllers(["straight_line"], config, env)["straight_line"]
    recording = video.record_episode(env, controller, config.eval_seed, 1, 0)
    width, height = 160, 120
    job = video.video_job(recording, "framing", fps=8, width=width, height=height)
    model = mujoco.MjModel.from_xml_path(resolve_model_path(config.env.model_path))
    model.vis.global_.fovy = video.camera.FIELD_OF_VIEW_DEG  # as the render model is given
    lost_by_old_camera = 0
    for index, position in enumerate(job["position"]):
        points = [job["goal"], position]
        inside = _inside_image(
            model,
            job["camera_lookat"][index],
            job["camera_distance"][index],
            job["camera_azimuth"],
            job["camera_elevation"],
            points,
            width,
            height,
        )
        assert inside.all(), (index, inside)
        old = _inside_image(
            model, position, 5.0, job["camera_azimuth"], -20.0, points, width, height
        )
        lost_by_old_camera += not old.all()
    assert len(job["position"]) > 20 and lost_by_old_camera > 0
    assert recording.termination == "success"


def test_cli_writes_a_gif(tmp_path):
    backend = _gl_backend_or_skip()
    command = [
        sys.executable,
        "-m",
        "quadnav_jax.video",
        *TINY,
        "controllers=[straight_line]",
        "video.width=96",
        "video.height=72",
        "video.fps=8",
        f"out={tmp_path}",
    ]
    env = dict(os.environ, JAX_PLATFORMS="cpu", MUJOCO_GL=backend)
    result = subprocess.run(
        command, capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path
    )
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
        position=np.hstack([-t, t, 0.1 + t]),
        quat=np.tile([1.0, 0, 0, 0], (3, 1)),
        battery=np.array([200.0, 198.2, 196.4]),
        distance=np.array([3.0, 2.0, 1.0]),
        goal=np.array([-2.0, 2.0, 1.5]),
        termination="time_limit",
        battery_used=3.6,
        control_period=0.25,
        goal_radius=0.5,
        battery_capacity=200.0,
    )
    job = video.video_job(recording, "synthetic", fps=8, width=64, height=48)
    assert (
        len(job["captions"]) == len(job["position"]) == 2 * 2 + 1 + 8
    )  # 2 frames a step, 1 s held
    from quadnav_jax.video.render import render_video

    path = render_video(job, tmp_path / "synthetic.gif", fps=8, comment="test")
    with Image.open(path) as gif:
        assert gif.size == (64, 48) and gif.n_frames >= 5
