"""Off-screen frames, overlays where they project, videos that decode, fresh state per episode."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim.core.scene import save_scene
from sim.core.world import World
from sim.flight.replay import replay
from sim.render import frames as render
from sim.render import gl, video
from sim.render.cameras import three_quarter_camera
from sim.render.frames import FrameRenderer
from sim.render.gl import RenderError, gl_available
from sim.render.overlays import Overlay
from sim.render.plots import plot_path_3d
from sim.render.video import RenderConfig, render_path_video
from tests.golden_cases import d4_hand_case

REPO = Path(__file__).resolve().parents[1]

_OK, _WHY = gl_available()
needs_gl = pytest.mark.skipif(not _OK, reason=f"no OpenGL context for off-screen rendering: {_WHY}")


@pytest.fixture(scope="module")
def case():
    scene, path = d4_hand_case()
    world = World(scene)
    world.reset_physics()
    return scene, path, world


def _near(frame: np.ndarray, pixel: np.ndarray, r: int = 2) -> np.ndarray:
    c, row = round(float(pixel[0])), round(float(pixel[1]))
    return frame[max(row - r, 0) : row + r + 1, max(c - r, 0) : c + r + 1].reshape(-1, 3)


@needs_gl
def test_frame_is_not_blank_and_obstacles_and_markers_appear_where_they_project(case):
    scene, _, world = case
    with FrameRenderer(world.model, 640, 480) as rd:
        frame = rd.frame(
            world.data,
            three_quarter_camera(scene.workspace),
            Overlay(start=scene.start, goal=scene.goal),
        )
        assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
        assert frame.std() > 10 and frame.max() > 0
        start_px, goal_px, cyl_px = rd.project([scene.start, scene.goal, scene.obstacles[0].center])
    for px in (start_px, goal_px, cyl_px):
        assert 0 <= px[0] < 640 and 0 <= px[1] < 480
    start = _near(frame, start_px).astype(int)
    goal = _near(frame, goal_px).astype(int)
    cyl = _near(frame, cyl_px).astype(int)
    assert np.all(start[:, 2] > start[:, 0] + 60), start  # blue marker
    assert np.all(goal[:, 1] > goal[:, 0] + 60), goal  # green marker
    assert np.all(cyl.max(axis=1) < 110), cyl  # dark obstacle
    assert np.all(np.ptp(cyl, axis=1) < 30), cyl  # ... and grey


@needs_gl
def test_path_overlay_changes_pixels_along_the_projected_path(case):
    scene, path, world = case
    # from straight above nothing can hide the path (it never enters a cylinder's footprint)
    cam = three_quarter_camera(scene.workspace, azimuth=90.0, elevation=-89.0)
    with FrameRenderer(world.model, 640, 480) as rd:
        bare = rd.frame(world.data, cam)
        drawn = rd.frame(world.data, cam, Overlay(path=path))
        mids = rd.project((path[:-1] + path[1:]) / 2)
        corners = rd.project(path[1:-1])
    yellow = np.array([255, 209, 0])
    for px in mids:
        patch_drawn, patch_bare = _near(drawn, px), _near(bare, px)
        assert np.abs(patch_drawn.astype(int) - patch_bare).sum() > 0
        assert np.min(np.abs(patch_drawn.astype(int) - yellow).sum(axis=1)) < 90
    for px in corners:  # orange waypoint spheres
        assert np.any(np.abs(_near(drawn, px).astype(int) - _near(bare, px)).sum(axis=1) > 60)


@needs_gl
def test_mp4_decodes_with_expected_frames_and_size_and_two_episodes_both_render(case, tmp_path):
    import imageio.v3 as iio

    scene, path, world = case
    report = replay(scene, path, world=world)
    cfg = RenderConfig(width=320, height=240, fps=10, speed=4.0, tail_s=0.0)
    expected = int(np.floor(report.sim_time / cfg.speed * cfg.fps)) + 1
    means = []
    for episode in range(2):
        out = tmp_path / f"ep{episode}.mp4"
        info = render_path_video(scene, path, out, cfg, label="hand", report=report, world=world)
        assert info.frames == expected
        frames = iio.imread(out, plugin="pyav") if _has_pyav() else _read_ffmpeg(out)
        assert frames.shape == (expected, 240, 320, 3)
        means.append(frames.reshape(len(frames), -1).mean(axis=1))
    for m in means:
        assert np.all(m > 40), "a black frame"
    np.testing.assert_allclose(means[0], means[1], atol=3)  # same episode, same look


def _has_pyav() -> bool:
    return importlib.util.find_spec("av") is not None


def _read_ffmpeg(path: Path) -> np.ndarray:
    import imageio.v2 as iio2

    with iio2.get_reader(path, format="FFMPEG") as reader:
        return np.stack([frame for frame in reader.iter_data()])


@needs_gl
def test_gif_and_chase_camera(case, tmp_path):
    import imageio.v3 as iio

    scene, path, world = case
    cfg = RenderConfig(width=160, height=120, fps=5, speed=8.0, camera="chase", tail_s=0.0)
    info = render_path_video(scene, path, tmp_path / "v.gif", cfg, world=world)
    frames = iio.imread(tmp_path / "v.gif", index=None)
    assert frames.shape[0] == info.frames and frames.shape[1:3] == (120, 160)


@needs_gl
def test_renderers_in_a_row_and_side_by_side_are_not_black(case):
    scene, _, world = case
    cam = three_quarter_camera(scene.workspace)
    a = FrameRenderer(world.model, 160, 120)
    b = FrameRenderer(world.model, 160, 120)
    fa, fb = a.frame(world.data, cam), b.frame(world.data, cam)
    a.close()
    fb2 = b.frame(world.data, cam)
    b.close()
    c = FrameRenderer(world.model, 160, 120)
    fc = c.frame(world.data, cam)
    c.close()
    for f in (fa, fb, fb2, fc):
        assert f.mean() > 40
    np.testing.assert_array_equal(fa, fc)
    with pytest.raises(RenderError):
        a.render()


@needs_gl
def test_render_frame_for_envs_uses_model_cameras():
    model = mujoco.MjModel.from_xml_path(str(REPO / "models" / "uav" / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
    mujoco.mj_forward(model, data)
    frame = render.render_frame(model, data, camera="three_quarter", width=64, height=48)
    assert frame.shape == (48, 64, 3) and frame.std() > 1


def test_missing_gl_is_one_clear_error(monkeypatch):
    monkeypatch.setattr(gl, "OFFSCREEN", ("no_such_backend",))
    monkeypatch.setattr(gl, "_working_backend", None)
    monkeypatch.setenv("MUJOCO_GL", "no_such_backend")
    with pytest.raises(RenderError, match="no OpenGL context"):
        gl.gl_context(16, 16)


def test_bad_video_settings_are_refused():
    with pytest.raises(RenderError, match="even"):
        RenderConfig(width=641)
    with pytest.raises(RenderError, match=r"\.mp4 or \.gif"):
        video.VideoWriter("x.avi", 30)


@needs_gl
def test_render_cli(tmp_path, case, capsys):
    scene, path, _ = case
    from mjpath.commands import render as cli

    save_scene(scene, tmp_path / "s.json")
    (tmp_path / "p.json").write_text(
        json.dumps(
            {
                "waypoints": path.tolist(),
                "planner": "hand",
                "success": True,
                "scene_sha256": scene.digest(),
            }
        )
    )
    out = tmp_path / "v.mp4"
    args = [
        "--scene",
        str(tmp_path / "s.json"),
        "--path",
        str(tmp_path / "p.json"),
        "--out",
        str(out),
        "--width",
        "160",
        "--height",
        "120",
        "--fps",
        "5",
        "--speed",
        "8",
    ]
    assert cli.main(args) == 0 and out.stat().st_size > 0
    bad = tmp_path / "bad.mp4"
    (tmp_path / "p.json").write_text("[]")
    args[3], args[5] = str(tmp_path / "p.json"), str(bad)
    assert cli.main(args) == 1
    assert capsys.readouterr().err.startswith("mjpath render: error:")
    assert not bad.exists() and not list(tmp_path.glob(".*tmp*"))


def test_plot_path_3d_writes_png(tmp_path, case):
    scene, path, _ = case
    out = plot_path_3d(scene, {"hand": path}, tmp_path / "plot.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@needs_gl
def test_render_cli_films_a_policy_of_an_env_without_a_uav_scene(tmp_path, capsys):
    # the Cubli, the arm, the cart-pole: a checkpoint is filmed through the env's own render()
    import dataclasses

    import imageio.v2 as iio

    from learning.dqn.presets import get_preset
    from learning.dqn.train import train
    from mjpath.commands import render as cli

    cfg = dataclasses.replace(get_preset("thesis-a").config, total_steps=300, total_episodes=None,
                              learning_starts=100, checkpoint_interval=300, hidden=(8,))  # fmt: skip
    train(cfg, tmp_path / "run")
    out = tmp_path / "cartpole.mp4"
    argv = ["--checkpoint", str(tmp_path / "run" / "checkpoint.safetensors"), "--episodes", "2",
            "--fps", "10", "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 0
    steps = [
        int(x.split()[2]) for x in capsys.readouterr().err.splitlines() if x.startswith("episode ")
    ]
    assert len(steps) == 2 and all(s > 0 for s in steps)
    frames = [f for f in iio.get_reader(out)]  # (list() asks the reader for an infinite length)
    assert len(frames) == sum(steps)  # one frame per step of each episode
    assert frames[0].ndim == 3 and frames[0].std() > 1.0  # not blank
