"""Off-screen frames of a MuJoCo model and path overlays (videos: :mod:`sim.video`).

GL: ``MUJOCO_GL=egl`` is the default (set here only when unset and mujoco is not
yet imported); a context is made with MuJoCo's own ``mujoco.egl`` or
``mujoco.osmesa`` ``GLContext``, trying the other one when the first fails, and
one :class:`RenderError` names both reasons when neither works. The frame
pipeline is the one of ``mujoco.Renderer`` (``MjvScene`` -> ``mjr_render`` ->
``mjr_readPixels``), owned here because ``mujoco.Renderer`` binds its GL backend
at ``import mujoco`` time and so cannot fall back, and because MSAA is fixed when
the ``MjrContext`` is made.

Looks (:class:`Quality`): ``fast`` (default) switches off the skybox, shadows,
reflections and MSAA -- on this machine's software GL (llvmpipe) the skybox alone
costs ~4x and MSAA ~3x -- and paints a sky gradient into the background pixels
instead; ``high`` turns everything on.

Overlays are user geoms appended to the ``MjvScene`` after ``mjv_updateScene``
(never baked into the model): the planned path as capsule connectors with
waypoint spheres, the flown trail, start and goal markers. The caption is drawn
into the frame with Pillow.

Every :class:`FrameRenderer` owns a fresh GL context and ``MjrContext`` and makes
its context current before each frame, so consecutive episodes (or several
renderers in one process) never render into a stale context -- the cause of
"black after the first episode" videos.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

if "mujoco" not in sys.modules:
    os.environ.setdefault("MUJOCO_GL", "egl")

import itertools

import mujoco
import numpy as np

from sim.control import simplify_polyline

_BACKENDS = ("egl", "osmesa")
_working_backend: str | None = None

RGBA = tuple[float, float, float, float]


class RenderError(RuntimeError):
    """Off-screen rendering is impossible (no GL context) or was asked something impossible."""


class Quality(StrEnum):
    FAST = "fast"
    HIGH = "high"


class CameraMode(StrEnum):
    THREE_QUARTER = "three_quarter"  # fixed, the whole workspace from above-front-left
    CHASE = "chase"  # follows the UAV from behind its direction of travel


def _gl_context(width: int, height: int) -> object:
    """A current GL context from the first backend that works (see module doc)."""
    global _working_backend
    wanted = os.environ.get("MUJOCO_GL", "egl").lower().strip()
    order = [wanted] if wanted in _BACKENDS else []
    order += [b for b in _BACKENDS if b not in order]
    if _working_backend is not None:
        order = [_working_backend]
    errors = []
    for backend in order:
        try:
            context = importlib.import_module(f"mujoco.{backend}").GLContext(width, height)
            context.make_current()
        except Exception as exc:  # every backend failure is reported together below
            reason = " ".join(f"{type(exc).__name__}: {exc}".split())  # one line
            errors.append(f"{backend}: {reason}")
            continue
        _working_backend = backend
        return context
    raise RenderError(
        f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: no OpenGL context for off-screen "
        f"rendering (tried {'; '.join(errors)}). Install Mesa EGL (libegl1) or OSMesa "
        "(libosmesa6) and set MUJOCO_GL=egl or osmesa before Python starts."
    )


def gl_available() -> tuple[bool, str]:
    """``(True, backend)`` if a GL context can be made here, else ``(False, reason)``."""
    try:
        context = _gl_context(16, 16)
    except RenderError as exc:
        return False, str(exc)
    context.free()
    return True, str(_working_backend)


# -- cameras -----------------------------------------------------------------------


def three_quarter_camera(
    workspace: Sequence[float], azimuth: float = 60.0, elevation: float = -32.0
) -> mujoco.MjvCamera:
    """Fixed free camera that frames the box ``[0, workspace]`` (m) from the -y, -x side."""
    size = np.asarray(workspace, dtype=np.float64)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    # the box's centre, from far enough that its nearest bottom corner stays in frame
    cam.lookat[:] = size / 2
    cam.distance = 1.35 * float(np.linalg.norm(size))
    cam.azimuth, cam.elevation = azimuth, elevation
    return cam


class ChaseCamera:
    """Free camera ``distance`` (m) behind the UAV's smoothed direction of travel."""

    def __init__(self, distance: float = 1.4, elevation: float = -25.0, smoothing: float = 0.15):
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.elevation = distance, elevation
        self.camera.azimuth = 0.0
        self._smoothing = smoothing
        self._heading: float | None = None

    def follow(self, position: np.ndarray, velocity: np.ndarray) -> mujoco.MjvCamera:
        """Aim at ``position`` (m); turn towards the horizontal ``velocity`` (m/s)."""
        self.camera.lookat[:] = position
        if math.hypot(velocity[0], velocity[1]) > 0.05:
            target = math.degrees(math.atan2(velocity[1], velocity[0]))
            if self._heading is None:
                self._heading = target
            else:
                turn = (target - self._heading + 180.0) % 360.0 - 180.0
                self._heading += self._smoothing * turn
        self.camera.azimuth = 0.0 if self._heading is None else self._heading
        return self.camera


# -- overlays ----------------------------------------------------------------------


@dataclass(frozen=True)
class OverlayStyle:
    """Colours (RGBA in [0, 1]) and sizes of the drawn path, trail and markers.

    Radii are metres. In ``fast`` quality the path and trail are GL lines whose
    width is in pixels (``*_line_px``): a capsule costs ~1000 triangles, which on
    software GL made a 200-segment trail cost 30 ms a frame.
    """

    path_rgba: RGBA = (1.0, 0.82, 0.0, 1.0)
    path_radius: float = 0.012
    path_line_px: float = 4.0
    waypoint_rgba: RGBA = (0.95, 0.45, 0.0, 1.0)
    waypoint_radius: float = 0.03
    trail_rgba: RGBA = (0.0, 0.75, 0.95, 1.0)
    trail_radius: float = 0.008
    trail_line_px: float = 3.0
    start_rgba: RGBA = (0.15, 0.35, 1.0, 1.0)
    goal_rgba: RGBA = (0.1, 0.85, 0.2, 1.0)
    endpoint_radius: float = 0.08
    grid_rgba: RGBA = (0.45, 0.47, 0.52, 1.0)
    grid_step: float = 0.5
    max_trail_segments: int = 120


@dataclass
class Overlay:
    """What to draw on top of the model: any field may be empty.

    Attributes:
        path: ``(N, 3)`` planned waypoints (m).
        trail: ``(M, 3)`` flown positions so far (m).
        start, goal: marker positions (m).
        workspace: sides (m) of the box ``[0, w]``: its edges and a floor grid.
        style: colours and sizes.
    """

    path: np.ndarray | None = None
    trail: np.ndarray | None = None
    start: Sequence[float] | None = None
    goal: Sequence[float] | None = None
    workspace: Sequence[float] | None = None
    style: OverlayStyle = field(default_factory=OverlayStyle)


_EYE = np.eye(3).reshape(9)
_ZERO3 = np.zeros(3)


def _add_geom(scene: mujoco.MjvScene, gtype: int, size, pos, rgba) -> mujoco.MjvGeom:
    if scene.ngeom >= scene.maxgeom:
        raise RenderError(f"too many overlay geoms for the scene (maxgeom {scene.maxgeom})")
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom, gtype, np.asarray(size, float), np.asarray(pos, float), _EYE, np.asarray(rgba, "f4")
    )
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return geom


def _add_polyline(
    scene: mujoco.MjvScene, points: np.ndarray, width: float, rgba, gtype: int
) -> None:
    """Connectors along ``points``; ``width`` is a radius (m) or, for lines, pixels."""
    for a, b in itertools.pairwise(np.asarray(points, dtype=np.float64)):
        if float(np.linalg.norm(b - a)) < 1e-9:
            continue
        geom = _add_geom(scene, gtype, _ZERO3, _ZERO3, rgba)
        mujoco.mjv_connector(geom, gtype, width, a, b)


def _workspace_lines(workspace: Sequence[float], step: float) -> list[np.ndarray]:
    wx, wy, wz = (float(v) for v in workspace)
    lines = []
    z = 0.002  # just above the floor plane
    for x in np.arange(0.0, wx + 1e-9, step):
        lines.append(np.array([[x, 0, z], [x, wy, z]]))
    for y in np.arange(0.0, wy + 1e-9, step):
        lines.append(np.array([[0, y, z], [wx, y, z]]))
    for x, y in ((0, 0), (wx, 0), (0, wy), (wx, wy)):
        lines.append(np.array([[x, y, 0], [x, y, wz]]))
    lines.append(np.array([[0, 0, wz], [wx, 0, wz], [wx, wy, wz], [0, wy, wz], [0, 0, wz]]))
    return lines


def add_overlay(scene: mujoco.MjvScene, overlay: Overlay, *, lines: bool = True) -> None:
    """Append ``overlay``'s user geoms to ``scene`` (after ``mjv_updateScene``).

    ``lines``: draw the path and trail as pixel-wide GL lines (fast) instead of
    capsules (high quality).
    """
    st = overlay.style
    sphere = mujoco.mjtGeom.mjGEOM_SPHERE
    line, capsule = mujoco.mjtGeom.mjGEOM_LINE, mujoco.mjtGeom.mjGEOM_CAPSULE
    if overlay.workspace is not None:
        for poly in _workspace_lines(overlay.workspace, st.grid_step):
            _add_polyline(scene, poly, 1.0, st.grid_rgba, line)
    if overlay.path is not None and len(overlay.path):
        path = np.asarray(overlay.path, dtype=np.float64)
        # one connector per straight run: a lattice path's collinear steps look the
        # same and every connector costs GL time (the markers still show each waypoint)
        corners = simplify_polyline(path)
        if lines:
            _add_polyline(scene, corners, st.path_line_px, st.path_rgba, line)
        else:
            _add_polyline(scene, corners, st.path_radius, st.path_rgba, capsule)
        # fast: cubes (12 triangles) instead of spheres (~250) mark the waypoints
        marker = mujoco.mjtGeom.mjGEOM_BOX if lines else sphere
        half = st.waypoint_radius * (0.8 if lines else 1.0)
        for p in path[1:-1]:
            _add_geom(scene, marker, (half,) * 3, p, st.waypoint_rgba)
    if overlay.trail is not None and len(overlay.trail) > 1:
        trail = np.asarray(overlay.trail, dtype=np.float64)
        if len(trail) > st.max_trail_segments + 1:
            keep = np.linspace(0, len(trail) - 1, st.max_trail_segments + 1).round().astype(int)
            trail = trail[keep]
        if lines:
            _add_polyline(scene, trail, st.trail_line_px, st.trail_rgba, line)
        else:
            _add_polyline(scene, trail, st.trail_radius, st.trail_rgba, capsule)
    for point, rgba in ((overlay.start, st.start_rgba), (overlay.goal, st.goal_rgba)):
        if point is not None:
            _add_geom(scene, sphere, (st.endpoint_radius,) * 3, point, rgba)


# -- frames ------------------------------------------------------------------------


def _sky(height: int, width: int) -> np.ndarray:
    top, bottom = np.array([140, 178, 225.0]), np.array([235, 240, 248.0])
    ramp = np.linspace(0.0, 1.0, height)[:, None]
    column = (top * (1 - ramp) + bottom * ramp).astype(np.uint8)
    return np.ascontiguousarray(np.broadcast_to(column[:, None, :], (height, width, 3)))


def _paint_background(frame: np.ndarray, sky: np.ndarray, stride: int = 4) -> None:
    """Paint ``sky`` where GL left the background black (the skybox is off).

    Lit geometry is never exactly black. Only rows where a sample every
    ``stride`` pixels is black are masked, so a frame full of floor costs ~0.1 ms
    instead of ~2 ms; background slivers narrower than ``stride`` stay black.
    """
    probe = frame[:, ::stride]
    rows = np.flatnonzero(((probe[..., 0] | probe[..., 1] | probe[..., 2]) == 0).any(axis=1))
    if len(rows) == 0:
        return
    lo, hi = rows[0], rows[-1] + 1
    part = frame[lo:hi]
    empty = (part[..., 0] | part[..., 1] | part[..., 2]) == 0
    np.copyto(part, sky[lo:hi], where=empty[..., None])


class FrameRenderer:
    """One off-screen GL context + ``MjrContext`` for ``model``; renders RGB frames.

    Args:
        model: the model to draw (its obstacle geoms may move between frames).
        width, height: frame size in pixels (at most the model's offscreen buffer,
            ``<visual><global offwidth/offheight>``).
        quality: ``fast`` or ``high`` (see the module doc).
        max_geom: capacity of the ``MjvScene`` (model geoms plus overlays).
        near, far: clipping distances (m). MuJoCo derives them from the model's
            extent, which is 5 m for the bare UAV model and ~1 km for a World
            (parked obstacle slots), so they are set here.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 640,
        height: int = 480,
        quality: Quality | str = Quality.FAST,
        *,
        max_geom: int = 4000,
        near: float = 0.02,
        far: float = 60.0,
    ) -> None:
        self.model, self.width, self.height = model, int(width), int(height)
        self.quality = Quality(quality)
        self.near, self.far = near, far
        buf_w, buf_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if not (0 < self.width <= buf_w and 0 < self.height <= buf_h):
            raise RenderError(
                f"frame size {self.width}x{self.height} is outside 1..{buf_w}x{buf_h}, the "
                "model's offscreen buffer (<visual><global offwidth offheight>)"
            )
        self._context = _gl_context(self.width, self.height)
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self.option = mujoco.MjvOption()
        fast = self.quality is Quality.FAST
        # MSAA and the primitives' tessellation are fixed when the MjrContext is
        # made: set them on the model for that moment only
        q = model.vis.quality
        saved = (q.offsamples, q.numslices, q.numstacks)
        if fast:
            q.offsamples, q.numslices, q.numstacks = 0, min(saved[1], 16), min(saved[2], 8)
        else:
            q.offsamples = max(4, saved[0])
        try:
            self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        finally:
            q.offsamples, q.numslices, q.numstacks = saved
        # a textured floor that fills the view costs more than the rest of the frame;
        # the overlay's floor grid gives the depth cue instead
        self.option.flags[mujoco.mjtVisFlag.mjVIS_TEXTURE] = not fast
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._buffer = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._sky = _sky(self.height, self.width) if fast else None
        flags = mujoco.mjtRndFlag
        self._flags = {
            flags.mjRND_SKYBOX: not fast,
            flags.mjRND_SHADOW: not fast,
            flags.mjRND_REFLECTION: not fast,
        }

    def update(
        self, data: mujoco.MjData, camera: mujoco.MjvCamera, overlay: Overlay | None = None
    ) -> None:
        """Build the scene for ``data`` seen from ``camera``, plus ``overlay``."""
        mujoco.mjv_updateScene(
            self.model, data, self.option, None, camera, mujoco.mjtCatBit.mjCAT_ALL, self.scene
        )
        for flag, on in self._flags.items():
            self.scene.flags[flag] = on
        for cam in self.scene.camera:
            # MuJoCo scales near/far with the model's extent, which the World's parked
            # obstacle slots (1 km away) make huge; the frustum's sides are given at
            # the near plane, so they scale with it
            near = self.near
            scale = near / cam.frustum_near
            cam.frustum_bottom *= scale
            cam.frustum_top *= scale
            cam.frustum_center *= scale
            cam.frustum_width *= scale
            cam.frustum_near = near
            cam.frustum_far = self.far
        if overlay is not None:
            add_overlay(self.scene, overlay, lines=self.quality is Quality.FAST)

    def render(self, caption: str | None = None) -> np.ndarray:
        """Draw the current scene -> ``(height, width, 3)`` uint8 RGB, row 0 at the top."""
        if self._mjr is None:
            raise RenderError("render() after close()")
        self._context.make_current()
        mujoco.mjr_render(self._rect, self.scene, self._mjr)
        mujoco.mjr_readPixels(self._buffer, None, self._rect, self._mjr)
        frame = self._buffer[::-1].copy()
        if self._sky is not None:
            _paint_background(frame, self._sky)
        if caption:
            draw_caption(frame, caption)
        return frame

    def frame(
        self,
        data: mujoco.MjData,
        camera: mujoco.MjvCamera,
        overlay: Overlay | None = None,
        caption: str | None = None,
    ) -> np.ndarray:
        """:meth:`update` then :meth:`render`."""
        self.update(data, camera, overlay)
        return self.render(caption)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel ``(column, row)`` ``(N, 2)`` of world points (m) in the last frame.

        Uses the scene's GL camera (the average of MuJoCo's two eyes); rows count
        from the top. Points behind the camera give NaN.
        """
        left, right = self.scene.camera[0], self.scene.camera[1]
        pos = (np.array(left.pos) + np.array(right.pos)) / 2
        forward, up = np.array(left.forward, float), np.array(left.up, float)
        side = np.cross(forward, up)
        rel = np.atleast_2d(np.asarray(points, dtype=np.float64)) - pos
        depth = rel @ forward
        near, bottom, top = left.frustum_near, left.frustum_bottom, left.frustum_top
        half_h = (top - bottom) / 2
        half_w = (
            left.frustum_width / 2
            if left.frustum_width > 0
            else half_h * (self.width / self.height)
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            x = near * (rel @ side) / depth
            y = near * (rel @ up) / depth
        ndc_x = (x - left.frustum_center) / half_w
        ndc_y = (y - (top + bottom) / 2) / half_h
        pixels = np.column_stack([(ndc_x + 1) / 2 * self.width, (1 - ndc_y) / 2 * self.height])
        pixels[depth <= 0] = np.nan
        return pixels

    def close(self) -> None:
        """Free the MjrContext and the GL context (idempotent)."""
        if self._mjr is not None:
            self._context.make_current()
            self._mjr.free()
            self._mjr = None
        if self._context is not None:
            self._context.free()
            self._context = None

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: GL may already be gone
            pass


def render_frame(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    *,
    camera: mujoco.MjvCamera | str | int | None = None,
    width: int = 640,
    height: int = 480,
    renderer: FrameRenderer | None = None,
    overlay: Overlay | None = None,
    caption: str | None = None,
) -> np.ndarray:
    """One RGB frame ``(height, width, 3)`` uint8 -- what ``env.render()`` returns.

    ``camera`` is an ``MjvCamera``, a model camera name or id, or None for MuJoCo's
    default free camera. Pass a long-lived ``renderer`` (an env keeps one and
    closes it in ``env.close()``); without one a renderer is made and freed here.
    """
    if isinstance(camera, str | int):
        cam_id = camera if isinstance(camera, int) else model.camera(camera).id
        camera = mujoco.MjvCamera()
        camera.type, camera.fixedcamid = mujoco.mjtCamera.mjCAMERA_FIXED, cam_id
    elif camera is None:
        camera = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, camera)
    if renderer is not None:
        return renderer.frame(data, camera, overlay, caption)
    with FrameRenderer(model, width, height) as own:
        return own.frame(data, camera, overlay, caption)


# -- caption -----------------------------------------------------------------------

_FONTS: dict[int, object] = {}


def draw_caption(frame: np.ndarray, text: str, size: int = 16) -> None:
    """Write ``text`` on a dark band at the top-left of ``frame`` (in place)."""
    from PIL import Image, ImageDraw, ImageFont

    font = _FONTS.get(size)
    if font is None:
        try:
            font = ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1: fixed bitmap font
            font = ImageFont.load_default()
        _FONTS[size] = font
    band_h = min(frame.shape[0], size + 10)
    band = Image.fromarray(frame[:band_h])
    draw = ImageDraw.Draw(band)
    width = min(frame.shape[1], int(draw.textlength(text, font=font)) + 14)
    draw.rectangle((0, 0, width, band_h), fill=(20, 20, 24))
    draw.text((7, 4), text, fill=(245, 245, 245), font=font)
    frame[:band_h] = np.asarray(band)
