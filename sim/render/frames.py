"""Off-screen RGB frames of a MuJoCo model: :class:`FrameRenderer` and :func:`render_frame`.

The frame pipeline is the one of ``mujoco.Renderer`` (``MjvScene`` ->
``mjr_render`` -> ``mjr_readPixels``), owned here because ``mujoco.Renderer``
binds its GL backend at ``import mujoco`` time and so cannot fall back
(:func:`sim.render.gl.gl_context` does), and because MSAA is fixed when the
``MjrContext`` is made. Cameras are in :mod:`sim.render.cameras`, path overlays in
:mod:`sim.render.overlays`, the caption band in :mod:`sim.render.captions`, videos in
:mod:`sim.render.video`.

Looks (:class:`Quality`): ``fast`` (default) switches off the skybox, shadows,
reflections and MSAA -- on this machine's software GL (llvmpipe) the skybox alone
costs ~4x and MSAA ~3x -- and paints a sky gradient into the background pixels
instead; ``high`` turns everything on.

Every :class:`FrameRenderer` owns a fresh GL context and ``MjrContext`` and makes
its context current before each frame, so consecutive episodes (or several
renderers in one process) never render into a stale context -- the cause of
"black after the first episode" videos.
"""

from __future__ import annotations

from enum import StrEnum

import mujoco
import numpy as np

from sim.render.cameras import as_camera
from sim.render.captions import draw_caption
from sim.render.gl import RenderError, gl_context
from sim.render.overlays import Overlay, add_overlay


class Quality(StrEnum):
    FAST = "fast"
    HIGH = "high"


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
        self._context = gl_context(self.width, self.height)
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
    camera = as_camera(model, camera)
    if renderer is not None:
        return renderer.frame(data, camera, overlay, caption)
    with FrameRenderer(model, width, height) as own:
        return own.frame(data, camera, overlay, caption)
