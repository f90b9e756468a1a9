"""Videos of quadrotor flights: the vehicle is drawn where it flew, the point mass has its marker."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.core.world import World
from sim.flight.replay import replay
from sim.render.cameras import ChaseCamera
from sim.render.frames import FrameRenderer
from sim.render.gl import gl_available
from sim.render.video import RenderConfig, model_for, replay_frames
from tests.golden_cases import d4_hand_case, d4_quadrotor_case

REPO = Path(__file__).resolve().parents[1]

_OK, _WHY = gl_available()
pytestmark = pytest.mark.skipif(not _OK, reason=f"no OpenGL context: {_WHY}")


@pytest.fixture(scope="module")
def flight():
    scene, path = d4_quadrotor_case()
    world = World(scene)
    return scene, world, replay(scene, path, world=world, vehicle="quadrotor")


def _frame_at(model, scene, report, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Frame ``k`` of the chase-camera video and the pixel the vehicle projects to."""
    cfg = RenderConfig(width=320, height=240, caption=False, camera="chase")
    with FrameRenderer(model, cfg.width, cfg.height) as rd:
        frames = replay_frames(model, scene, report, cfg, renderer=rd)
        for i, frame in enumerate(frames):
            if i == k:
                t = k * cfg.speed / cfg.fps
                j = int(np.searchsorted(report.t, t, side="right")) - 1
                return frame, rd.project([report.qpos[j]])[0]
    raise AssertionError("video too short")


def test_quadrotor_is_drawn_with_its_model_and_props(flight):
    scene, world, report = flight
    model = model_for(world, scene, report)
    assert model is not world.model and model.body("quadrotor") is not None
    frame, px = _frame_at(model, scene, report, 15)
    c, r = round(float(px[0])), round(float(px[1]))
    patch = frame[max(r - 25, 0) : r + 26, max(c - 25, 0) : c + 26].reshape(-1, 3).astype(int)
    # both prop colours (spin directions) within 25 px of the projected centre
    blue = (patch[:, 2] > patch[:, 0] + 60) & (patch[:, 2] > 150)
    orange = (patch[:, 0] > patch[:, 2] + 60) & (patch[:, 0] > 150)
    assert blue.sum() > 10 and orange.sum() > 10
    assert ChaseCamera().camera.distance > 1.0  # the point mass's farther camera is unchanged


def test_point_mass_has_a_magenta_marker_and_no_extra_collision(flight):
    scene, world, _ = flight
    report = replay(scene, d4_hand_case()[1], world=world)
    frame, _ = _frame_at(world.model, scene, report, 15)
    px = frame.reshape(-1, 3).astype(int)
    magenta = (px[:, 0] > 180) & (px[:, 2] > 160) & (px[:, 1] < 90)
    assert magenta.sum() > 50
    marker = [
        g for g in range(world.model.ngeom) if world.model.geom(g).name.startswith("uav_marker")
    ]
    assert len(marker) == 6
    assert (
        not world.model.geom_contype[marker].any()
        and not world.model.geom_conaffinity[marker].any()
    )


def test_render_cli_puts_point_mass_and_quadrotor_side_by_side(tmp_path, capsys):
    import json

    import imageio.v3 as iio

    from sim.core.scene import save_scene

    scene, path = d4_quadrotor_case()
    save_scene(scene, tmp_path / "s.json")
    (tmp_path / "p.json").write_text(
        json.dumps({"waypoints": path.tolist(), "planner": "hand", "scene_sha256": scene.digest()})
    )
    from mjpath.commands import render

    out = tmp_path / "both.mp4"
    argv = ["--scene", str(tmp_path / "s.json"), "--path", str(tmp_path / "p.json")]
    small = ["--width", "160", "--height", "120", "--fps", "4", "--speed", "8"]
    assert render.main([*argv, *small, "--vehicle", "both", "--out", str(out)]) == 0
    assert iio.imread(out, index=0).shape == (120, 320, 3)  # two panels
    assert "wrote" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        render.main([*argv, "--vehicle", "glider", "--out", str(tmp_path / "x.mp4")])
    assert not (tmp_path / "x.mp4").exists()
