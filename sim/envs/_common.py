"""Pieces every mjpath env shares: the render hook and lattice shortest paths.

Rendering belongs to :mod:`sim.render.frames`; an env only keeps one long-lived
``FrameRenderer`` and asks :func:`sim.render.frames.render_frame` for frames (no GL is
one :class:`sim.render.gl.RenderError`). sim.render.frames is imported on the first frame,
so envs without a render mode never load it.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

RENDER_MODES = ("rgb_array",)


def check_render_mode(render_mode: str | None) -> str | None:
    """Refuse render modes other than None and ``"rgb_array"`` with a clear error."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
    return render_mode


class RenderHook:
    """Frames of one model through :func:`sim.render.frames.render_frame`.

    Args:
        render_mode: None (``render()`` returns None) or ``"rgb_array"``.
        camera: model camera name, or None for MuJoCo's default free camera.
        width, height: frame size (pixels).
    """

    def __init__(
        self,
        render_mode: str | None,
        camera: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.camera, self.width, self.height = camera, width, height
        self._renderer: Any = None
        self._model: mujoco.MjModel | None = None

    def frame(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray | None:
        """An RGB frame ``(height, width, 3)`` uint8, or None without a render mode."""
        if self.render_mode is None:
            return None
        from sim.render.frames import FrameRenderer, render_frame

        if self._renderer is None or self._model is not model:
            self.close()
            self._renderer = FrameRenderer(model, self.width, self.height)
            self._model = model
        camera = self.camera if self.camera and _has_camera(model, self.camera) else None
        return render_frame(
            model,
            data,
            camera=camera,
            width=self.width,
            height=self.height,
            renderer=self._renderer,
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
        self._renderer, self._model = None, None


def _has_camera(model: mujoco.MjModel, name: str) -> bool:
    try:
        model.camera(name)
    except KeyError:
        return False
    return True
