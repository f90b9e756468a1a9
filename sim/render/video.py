"""Videos of replays: frames from :mod:`sim.render.frames`, H.264 mp4 or gif on disk.

:func:`render_path_video` flies a path (:func:`sim.flight.replay.replay`) and records
it; :func:`render_compare_video` puts several flights of one scene side by side.
Files are written through a temporary name and renamed, never half-written.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from sim.render.cameras import CameraMode, ChaseCamera, three_quarter_camera
from sim.render.frames import FrameRenderer, Quality
from sim.render.gl import RenderError
from sim.render.overlays import Overlay, OverlayStyle


@dataclass(frozen=True)
class RenderConfig:
    """How a replay becomes a video.

    Attributes:
        width, height: frame size (pixels; even, for H.264's 4:2:0 chroma).
        fps: frames per second of the video.
        speed: simulated seconds per video second.
        camera: fixed three-quarter view or chase camera.
        quality: ``fast`` or ``high``.
        style: overlay colours and sizes.
        caption: draw the caption band.
        tail_s: extra video time (s) holding the last state.
    """

    width: int = 640
    height: int = 480
    fps: int = 30
    speed: float = 1.0
    camera: CameraMode = CameraMode.THREE_QUARTER
    quality: Quality = Quality.FAST
    style: OverlayStyle = field(default_factory=OverlayStyle)
    caption: bool = True
    tail_s: float = 0.5

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0 or self.width % 2 or self.height % 2:
            raise RenderError(
                f"width and height must be even and > 0, got {self.width}x{self.height}"
            )
        if self.fps <= 0 or self.speed <= 0:
            raise RenderError(f"fps and speed must be > 0, got {self.fps} and {self.speed}")
        object.__setattr__(self, "camera", CameraMode(self.camera))
        object.__setattr__(self, "quality", Quality(self.quality))


@dataclass(frozen=True)
class VideoInfo:
    """A written video: where, how many frames, and where the time went (s)."""

    path: Path
    frames: int
    fps: int
    width: int
    height: int
    render_s: float
    encode_s: float

    @property
    def seconds(self) -> float:
        return self.frames / self.fps


class VideoWriter:
    """Streams RGB frames to ``.mp4`` (H.264 via imageio-ffmpeg) or ``.gif``, atomically.

    Frames go to a hidden temporary file next to ``out``, renamed onto ``out`` by
    :meth:`close`; :meth:`abort` (or an exception inside ``with``) removes it, so
    a failed run never leaves a half-written video.
    """

    def __init__(self, out: str | os.PathLike[str], fps: int) -> None:
        import imageio.v2 as iio

        self.out = Path(out)
        suffix = self.out.suffix.lower()
        if suffix not in (".mp4", ".gif"):
            raise RenderError(f"{self.out}: video must end in .mp4 or .gif")
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.out.with_name(f".{self.out.stem}.{os.getpid()}.tmp{suffix}")
        self.frames = 0
        self.encode_s = 0.0
        if suffix == ".mp4":
            self._writer = iio.get_writer(
                self._tmp,
                format="FFMPEG",
                mode="I",
                fps=fps,
                codec="libx264",
                pixelformat="yuv420p",
                macro_block_size=2,
                ffmpeg_log_level="error",
                output_params=["-preset", "veryfast", "-crf", "23"],
            )
        else:
            self._writer = iio.get_writer(
                self._tmp, format="GIF", mode="I", duration=1000 / fps, loop=0
            )

    def append(self, frame: np.ndarray) -> None:
        t0 = time.perf_counter()
        self._writer.append_data(frame)
        self.encode_s += time.perf_counter() - t0
        self.frames += 1

    def close(self) -> Path:
        t0 = time.perf_counter()
        self._writer.close()
        self.encode_s += time.perf_counter() - t0
        if self.frames == 0:
            self._tmp.unlink(missing_ok=True)
            raise RenderError(f"{self.out}: no frames to write")
        os.replace(self._tmp, self.out)
        return self.out

    def abort(self) -> None:
        try:
            self._writer.close()
        finally:
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, *rest: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def replay_frames(
    world_model: mujoco.MjModel,
    scene,
    report,
    cfg: RenderConfig = RenderConfig(),
    *,
    label: str = "",
    renderer: FrameRenderer | None = None,
) -> Iterable[np.ndarray]:
    """Frames of a :class:`~sim.flight.report.ReplayReport` flown in ``scene``.

    ``world_model`` is the World's physics model (its obstacles placed for
    ``scene``). A fresh :class:`FrameRenderer` is made for the episode unless one
    is given, and freed when the generator finishes.
    """
    data = mujoco.MjData(world_model)
    quat = getattr(report, "quat", None)  # a quadrotor flight: a free joint, and attitude
    if quat is None:
        qadr = np.array([world_model.jnt_qposadr[world_model.joint(n).id] for n in "xyz"])
    else:
        root = int(world_model.jnt_qposadr[world_model.joint("root").id])
        qadr, qadr_quat = np.arange(root, root + 3), np.arange(root + 3, root + 7)
    own = renderer is None
    renderer = renderer or FrameRenderer(world_model, cfg.width, cfg.height, cfg.quality)
    # the 0.13 m quadrotor needs the camera closer than the point mass's 1.4 m
    chase = ChaseCamera() if quat is None else ChaseCamera(distance=0.6, elevation=-20.0)
    fixed = three_quarter_camera(scene.workspace)
    sim_end = float(report.t[-1])
    n_frames = math.floor((sim_end / cfg.speed + cfg.tail_s) * cfg.fps) + 1
    trail: list[np.ndarray] = []
    try:
        for k in range(n_frames):
            t = min(k * cfg.speed / cfg.fps, sim_end)
            i = min(int(np.searchsorted(report.t, t, side="right")) - 1, len(report.t) - 1)
            i = max(i, 0)
            data.qpos[qadr] = report.qpos[i]
            if quat is not None:
                data.qpos[qadr_quat] = quat[i]
            mujoco.mj_kinematics(world_model, data)
            mujoco.mj_camlight(world_model, data)
            trail.append(report.qpos[i])
            if cfg.camera is CameraMode.CHASE:
                camera = chase.follow(report.qpos[i], report.qvel[i])
            else:
                camera = fixed
            overlay = Overlay(
                report.planned, np.array(trail), scene.start, scene.goal, scene.workspace, cfg.style
            )
            hits = sum(1 for c in report.contacts if c.t <= t)
            caption = None
            if cfg.caption:
                name = f"{label} | " if label else ""
                caption = f"{name}t = {t:5.2f} s | contacts {hits}"
            yield renderer.frame(data, camera, overlay, caption)
    finally:
        if own:
            renderer.close()


def model_for(world, scene, report) -> mujoco.MjModel:
    """The model that draws ``report``: the World's for the point mass, and for a
    quadrotor flight the World's quadrotor twin (:func:`sim.quadrotor.physics.physics_for`)
    with ``scene``'s obstacles placed."""
    if getattr(report, "quat", None) is None:
        return world.model
    from sim.quadrotor.model import QuadrotorModelConfig
    from sim.quadrotor.physics import physics_for

    phys = physics_for(world, QuadrotorModelConfig())
    phys.place(scene)
    return phys.model


def render_path_video(
    scene,
    path: np.ndarray,
    out: str | os.PathLike[str],
    cfg: RenderConfig = RenderConfig(),
    *,
    label: str = "",
    report=None,
    replay_cfg=None,
    world=None,
    vehicle: str = "point",
) -> VideoInfo:
    """Fly ``path`` (m) in ``scene`` (unless ``report`` is given) and write the video.

    Args:
        scene: the scene.
        path: ``(N, 3)`` waypoints (m).
        out: ``.mp4`` or ``.gif`` file, written atomically.
        cfg: size, fps, camera, quality.
        label: planner or policy name for the caption.
        report: a :class:`~sim.flight.report.ReplayReport` already flown for this path.
        replay_cfg: :class:`~sim.flight.replay.ReplayConfig` when flying here.
        world: a :class:`~sim.core.world.World` to reuse.
        vehicle: ``"point"`` or ``"quadrotor"`` when flying here.
    """
    from sim.core.world import World
    from sim.flight.replay import ReplayConfig, replay

    world = world or World(scene)
    if world.scene is not scene:
        world.set_obstacles(scene)
    if report is None:
        report = replay(scene, path, replay_cfg or ReplayConfig(), world=world, vehicle=vehicle)
    model = model_for(world, scene, report)
    return write_video(out, cfg, replay_frames(model, scene, report, cfg, label=label))


def render_compare_video(
    scene,
    runs: Sequence[tuple[str, object]],
    out: str | os.PathLike[str],
    cfg: RenderConfig = RenderConfig(),
    *,
    world=None,
) -> VideoInfo:
    """Several flights of one scene side by side: ``runs`` is ``[(label, ReplayReport)]``.

    Each panel is ``cfg.width x cfg.height``; the video is ``len(runs)`` panels wide.
    Shorter flights hold their last frame.
    """
    from sim.core.world import World

    if not runs:
        raise RenderError("nothing to compare")
    world = world or World(scene)
    if world.scene is not scene:
        world.set_obstacles(scene)
    longest = max(float(r.t[-1]) for _, r in runs)
    t0 = time.perf_counter()
    models = [model_for(world, scene, r) for _, r in runs]  # point mass or quadrotor
    renderers = [FrameRenderer(m, cfg.width, cfg.height, cfg.quality) for m in models]
    try:
        streams = [
            iter(replay_frames(m, scene, r, cfg, label=name, renderer=rd))
            for (name, r), rd, m in zip(runs, renderers, models, strict=True)
        ]
        n_frames = math.floor((longest / cfg.speed + cfg.tail_s) * cfg.fps) + 1
        last: list[np.ndarray | None] = [None] * len(runs)
        with VideoWriter(out, cfg.fps) as writer:
            for _ in range(n_frames):
                for j, stream in enumerate(streams):
                    last[j] = next(stream, last[j])
                writer.append(np.concatenate(last, axis=1))
    finally:
        for rd in renderers:
            rd.close()
    total = time.perf_counter() - t0
    return VideoInfo(
        Path(out),
        writer.frames,
        cfg.fps,
        cfg.width * len(runs),
        cfg.height,
        total - writer.encode_s,
        writer.encode_s,
    )


def render_episodes_video(
    episodes: Sequence[tuple[str, object, object]],
    out: str | os.PathLike[str],
    cfg: RenderConfig = RenderConfig(),
    *,
    world=None,
) -> VideoInfo:
    """Several flights one after another in one video: ``[(label, scene, ReplayReport)]``.

    Each episode gets its own :class:`FrameRenderer` (a fresh GL state), and the
    world is re-placed for its scene.
    """
    from sim.core.world import World

    if not episodes:
        raise RenderError("no episodes to record")
    world = world or World(episodes[0][1])

    def frames() -> Iterable[np.ndarray]:
        for label, scene, report in episodes:
            world.set_obstacles(scene)
            model = model_for(world, scene, report)
            yield from replay_frames(model, scene, report, cfg, label=label)

    return write_video(out, cfg, frames())


def write_video(
    out: str | os.PathLike[str], cfg: RenderConfig, frames: Iterable[np.ndarray]
) -> VideoInfo:
    """Encode ``frames`` to ``out`` (atomically) and say where the time went."""
    t0 = time.perf_counter()
    with VideoWriter(out, cfg.fps) as writer:
        for frame in frames:
            writer.append(frame)
    total = time.perf_counter() - t0
    return VideoInfo(
        Path(out),
        writer.frames,
        cfg.fps,
        cfg.width,
        cfg.height,
        total - writer.encode_s,
        writer.encode_s,
    )
