"""Arm films: frames not blank, the target and trail colours where they project,
consecutive episodes, the two cameras, and the CLI end to end."""

from __future__ import annotations

import numpy as np
import pytest

from mjpath.cli import main as mjpath
from sim.arm.replay import replay_arm
from sim.arm.scene import save_arm_scene
from sim.arm.video import ARM_STYLE, arm_replay_frames, render_arm_video
from sim.render.frames import FrameRenderer
from sim.render.gl import gl_available
from sim.render.video import RenderConfig
from tests.golden_cases import arm_hand_case

_OK, _WHY = gl_available()
pytestmark = pytest.mark.skipif(not _OK, reason=f"no off-screen GL: {_WHY}")
ARM_CASE = arm_hand_case
W, H = 320, 240


@pytest.fixture(scope="module")
def executed():
    scene, path = ARM_CASE()
    arm = scene.world()
    return scene, arm, replay_arm(scene, path, arm=arm)


def _rgb(rgba) -> np.ndarray:
    return np.array(rgba[:3]) * 255


def _near_colour(frame: np.ndarray, pixel: np.ndarray, rgb: np.ndarray, radius: int = 4) -> bool:
    """Some pixel within ``radius`` of ``pixel`` (col, row) is within 60 of ``rgb`` per channel."""
    c, r = (round(float(v)) for v in pixel)
    patch = frame[max(r - radius, 0) : r + radius + 1, max(c - radius, 0) : c + radius + 1]
    return bool((np.abs(patch.astype(float) - rgb).max(axis=-1) < 60).any())


@pytest.mark.parametrize("camera", ["three_quarter", "chase"])
def test_frames_show_the_arm_and_are_not_blank(executed, camera):
    scene, arm, report = executed
    cfg = RenderConfig(width=W, height=H, fps=10, camera=camera)
    frames = list(arm_replay_frames(arm, scene, report, cfg, label="hand"))
    assert len(frames) >= report.t[-1] * 10
    for frame in (frames[0], frames[len(frames) // 2], frames[-1]):
        assert frame.shape == (H, W, 3) and frame.std() > 10  # not one flat colour
    assert not np.array_equal(frames[0], frames[len(frames) // 2])  # the arm moved


def test_target_and_trail_colours_appear_where_they_project(executed):
    scene, arm, report = executed
    cfg = RenderConfig(width=W, height=H, fps=10, caption=False)
    with FrameRenderer(arm.model, W, H, cfg.quality, far=20.0) as renderer:
        frames = list(arm_replay_frames(arm, scene, report, cfg, renderer=renderer))
        target_px, trail_px = renderer.project(
            np.array([scene.target, report.ee[len(report.ee) // 2]])
        )
    last = frames[-1]
    assert _near_colour(last, target_px, _rgb(ARM_STYLE.goal_rgba))
    assert _near_colour(last, trail_px, _rgb(ARM_STYLE.trail_rgba))
    # the sibling: the goal colour is not everywhere (a corner of the frame lacks it)
    assert not _near_colour(last, np.array([5, H - 5]), _rgb(ARM_STYLE.goal_rgba))


def test_planned_path_and_caption_show_in_the_first_frame(executed):
    """The planned path's colour where its middle projects before the arm gets there
    (the simplified line stays within a pixel of it), and the caption band; the
    siblings: no path colour in a far corner, and no band with the caption off."""
    scene, arm, report = executed
    with FrameRenderer(arm.model, W, H, RenderConfig().quality, far=20.0) as renderer:
        first = next(iter(arm_replay_frames(arm, scene, report, RenderConfig(width=W, height=H,
                                            fps=10), renderer=renderer)))  # fmt: skip
        mid = report.planned_ee[len(report.planned_ee) // 2]
        (path_px,) = renderer.project(np.array([mid]))
        bare = next(iter(arm_replay_frames(arm, scene, report, RenderConfig(width=W, height=H,
                                           fps=10, caption=False), renderer=renderer)))  # fmt: skip
    assert _near_colour(first, path_px, _rgb(ARM_STYLE.path_rgba), radius=2)
    assert not _near_colour(first, np.array([W - 5, H - 5]), _rgb(ARM_STYLE.path_rgba))
    band = first[:20, :60].astype(int)
    assert (np.abs(band - (20, 20, 24)).max(axis=-1) < 8).mean() > 0.5  # the dark band
    assert (band.min(axis=-1) > 200).sum() > 10  # and light text on it
    assert (np.abs(bare[:20, :60].astype(int) - (20, 20, 24)).max(axis=-1) < 8).mean() < 0.1


def test_two_episodes_in_a_row_both_render(executed, tmp_path):
    scene, arm, report = executed
    cfg = RenderConfig(width=W, height=H, fps=10)
    info = render_arm_video(
        arm, [("a", scene, report), ("b", scene, report)], tmp_path / "v.mp4", cfg
    )
    assert info.frames >= 2 * report.t[-1] * 10
    import imageio.v3 as iio

    video = iio.imread(tmp_path / "v.mp4")
    half = len(video) // 2
    assert video[half // 2].std() > 10 and video[half + half // 2].std() > 10


def test_cli_renders_an_arm_scene(tmp_path, capsys):
    scene, _ = ARM_CASE()
    save_arm_scene(scene, tmp_path / "a.json")
    out = tmp_path / "cmp.mp4"
    code = mjpath(["render", "--scene", str(tmp_path / "a.json"), "--compare", "lattice,rrt_connect",
                   "--out", str(out), "--width", "160", "--height", "120", "--fps", "5"])  # fmt: skip
    assert code == 0 and out.stat().st_size > 0
    assert "320x120" in capsys.readouterr().out


def test_an_arm_checkpoint_renders_alone_and_beside_a_planner(tmp_path, capsys):
    """--checkpoint on an arm policy and dqn:CKPT in --compare (a 300-step policy: the
    film, not the skill, is under test)."""
    run = tmp_path / "run"
    assert mjpath(["train", "--preset", "thesis-c-t3", "--env", "mjpath/ArmReachObstacles-v0",
                   "--steps", "300", "--set", "learning_starts=100", "--set",
                   "env_kwargs.n_boxes=1", "--eval-trials", "0", "--no-progress",
                   "--out", str(run)]) == 0  # fmt: skip
    small = ["--width", "160", "--height", "120", "--fps", "5"]
    ckpt = str(run / "checkpoint.safetensors")
    assert mjpath(["render", "--checkpoint", ckpt, "--episodes", "2",
                   "--out", str(tmp_path / "eps.mp4"), *small]) == 0  # fmt: skip
    assert "2 episodes" in capsys.readouterr().out
    scene, _ = ARM_CASE()  # one box, as the policy was trained with
    save_arm_scene(scene, tmp_path / "a.json")
    assert mjpath(["render", "--scene", str(tmp_path / "a.json"), "--compare",
                   f"rrt_connect,dqn:{ckpt}", "--out", str(tmp_path / "cmp.mp4"), *small]) == 0  # fmt: skip
    assert (tmp_path / "cmp.mp4").stat().st_size > 0
