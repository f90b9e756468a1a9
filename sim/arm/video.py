"""Films of arm executions: the arm, the target marker, the planned end-effector path,
the flown end-effector trail and a caption: the arm's own film.

:func:`arm_replay_frames` draws an :class:`sim.arm.replay.ArmReplayReport` with the same
:class:`sim.render.frames.FrameRenderer`, overlays and captions as the UAV's films
(:mod:`sim.render.video`), on the model the execution ran on. Two cameras
(:class:`sim.render.cameras.CameraMode`): ``three_quarter``, a fixed view of the arm's whole
reach from the front-left and above; ``chase``, a camera that follows the end-effector
at 0.6 m so it stays large in frame.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence

import mujoco
import numpy as np

from sim.arm.replay import ArmReplayReport
from sim.arm.scene import ArmScene
from sim.arm.world import ARM_JOINTS, ArmWorld
from sim.render.cameras import CameraMode, ChaseCamera
from sim.render.frames import FrameRenderer
from sim.render.overlays import Overlay, OverlayStyle
from sim.render.video import RenderConfig, VideoInfo, write_video

#: arm-sized overlay: the UAV's markers are 8 cm spheres on a 3 m workspace
ARM_STYLE = OverlayStyle(
    path_radius=0.004,
    path_line_px=3.0,
    waypoint_radius=0.002,
    trail_radius=0.004,
    trail_line_px=3.0,
    endpoint_radius=0.025,
    # a pixel is 2.6 mm at the three-quarter camera's 1.5 m and 1 mm at the chase
    # camera's 0.6 m (45 degrees over 480 rows). The smooth end-effector curves then
    # need a third of their line geoms, each of which costs GL time; the path is
    # simplified more than the trail so that, where the arm tracks it, the trail
    # stays in front as before (see OverlayStyle)
    path_tolerance=0.002,
    trail_tolerance=0.0005,
)
_DEFAULT = RenderConfig()  # frozen: one shared default is safe
MAX_PATH_POINTS = 60  #: the planned ee curve is drawn through at most this many points


def arm_three_quarter_camera(azimuth: float = 135.0, elevation: float = -25.0) -> mujoco.MjvCamera:
    """Fixed free camera on the arm's reach (0.55 m about the shoulder), from the front-left, above."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (0.0, 0.0, 0.3)
    cam.distance, cam.azimuth, cam.elevation = 1.5, azimuth, elevation
    return cam


def _decimate(points: np.ndarray, n: int) -> np.ndarray:
    if len(points) <= n:
        return points
    return points[np.linspace(0, len(points) - 1, n).round().astype(int)]


def arm_replay_frames(
    arm: ArmWorld,
    scene: ArmScene,
    report: ArmReplayReport,
    cfg: RenderConfig = _DEFAULT,
    *,
    label: str = "",
    renderer: FrameRenderer | None = None,
) -> Iterable[np.ndarray]:
    """Frames of ``report`` (executed on ``arm``, whose boxes are ``scene``'s)."""
    model = arm.model
    data = mujoco.MjData(model)
    qadr = np.array([model.joint(n).qposadr[0] for n in ARM_JOINTS])
    own = renderer is None
    renderer = renderer or FrameRenderer(model, cfg.width, cfg.height, cfg.quality, far=20.0)
    chase = ChaseCamera(distance=0.6, elevation=-20.0)
    fixed = arm_three_quarter_camera()
    planned = _decimate(report.planned_ee, MAX_PATH_POINTS)
    style = cfg.style if cfg.style != OverlayStyle() else ARM_STYLE
    sim_end = float(report.t[-1])
    n_frames = math.floor((sim_end / cfg.speed + cfg.tail_s) * cfg.fps) + 1
    times = np.minimum(np.arange(n_frames) * cfg.speed / cfg.fps, sim_end)
    steps = np.clip(np.searchsorted(report.t, times, side="right") - 1, 0, len(report.t) - 1)
    hit_times = np.sort([c.t for c in report.contacts])
    try:
        for k, (t, i) in enumerate(zip(times.tolist(), steps.tolist(), strict=True)):
            data.qpos[qadr] = report.qpos[i]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            if cfg.camera is CameraMode.CHASE:
                j = max(i - 25, 0)  # ee velocity over the last 50 ms steers the chase
                dt = max(float(report.t[i] - report.t[j]), 1e-9)
                camera = chase.follow(report.ee[i], (report.ee[i] - report.ee[j]) / dt)
            else:
                camera = fixed
            trail = report.ee[steps[: k + 1]]  # the end-effector where each frame so far saw it
            overlay = Overlay(planned, trail, report.ee[0], scene.target, None, style)
            caption = None
            if cfg.caption:
                hits = int(np.searchsorted(hit_times, t, side="right"))
                dist = float(np.linalg.norm(report.ee[i] - np.asarray(scene.target)))
                name = f"{label} | " if label else ""
                caption = f"{name}t = {t:5.2f} s | to target {100 * dist:4.1f} cm | contacts {hits}"
            yield renderer.frame(data, camera, overlay, caption)
    finally:
        if own:
            renderer.close()


def render_arm_video(
    arm: ArmWorld,
    runs: Sequence[tuple[str, ArmScene, ArmReplayReport]],
    out: str | os.PathLike[str],
    cfg: RenderConfig = _DEFAULT,
    *,
    side_by_side: bool = False,
) -> VideoInfo:
    """Write the executions ``[(label, scene, report)]``: one after another, or side by
    side (one scene, panels ``cfg.width`` wide, shorter runs hold their last frame)."""
    if not side_by_side:

        def frames() -> Iterable[np.ndarray]:
            for label, scene, report in runs:
                arm.set_boxes(scene.boxes)
                yield from arm_replay_frames(arm, scene, report, cfg, label=label)

        return write_video(out, cfg, frames())
    arm.set_boxes(runs[0][1].boxes)
    streams = [iter(arm_replay_frames(arm, s, r, cfg, label=n)) for n, s, r in runs]
    longest = max(float(r.t[-1]) for _, _, r in runs)
    n_frames = math.floor((longest / cfg.speed + cfg.tail_s) * cfg.fps) + 1
    last: list[np.ndarray | None] = [None] * len(runs)

    def panels() -> Iterable[np.ndarray]:
        for _ in range(n_frames):
            for j, stream in enumerate(streams):
                last[j] = next(stream, last[j])
            yield np.concatenate(last, axis=1)

    info = write_video(out, cfg, panels())
    for stream in streams:
        stream.close()  # type: ignore[attr-defined]
    return VideoInfo(
        info.path, info.frames, info.fps, cfg.width * len(runs), cfg.height, info.render_s,
        info.encode_s,
    )  # fmt: skip
