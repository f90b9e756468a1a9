"""Pieces every mjpath env shares: the render hook and lattice shortest paths.

Rendering belongs to :mod:`sim.render`; an env only keeps one long-lived
``FrameRenderer`` and asks :func:`sim.render.render_frame` for frames, so this
module is a small hook that fails with one clear message when that module (or
OpenGL) is missing.
"""

from __future__ import annotations

import importlib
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
    """Frames of one model through :func:`sim.render.render_frame`.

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
        try:
            render = importlib.import_module("sim.render")
            render_frame = render.render_frame
        except (ImportError, AttributeError) as exc:
            raise RuntimeError(
                "render_mode='rgb_array' needs sim.render.render_frame, which is not "
                f"available ({exc})"
            ) from None
        if self._renderer is None or self._model is not model:
            self.close()
            maker = getattr(render, "FrameRenderer", None)
            if maker is not None:
                self._renderer = maker(model, self.width, self.height)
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


def lattice_steps(plus: np.ndarray, start: tuple[int, int, int], goal: tuple[int, int, int]) -> int:
    """Fewest thesis moves from ``start`` to ``goal`` (lattice indices); -1 if unreachable.

    ``plus`` is ``World.edges_free(THESIS_MOVES[[0, 2, 4]])``, shape ``(nx, ny, nz, 3)``:
    the legal +z, +y, +x moves; a -axis move from ``i`` is the +axis move from
    ``i - e_axis`` (the same swept segment). Breadth-first search by wavefronts,
    so the answer is exact on this lattice -- also where a move between two free
    points is blocked by a thin obstacle, which an occupancy-grid A* would miss.
    """
    shape = plus.shape[:3]
    if tuple(start) == tuple(goal):
        return 0
    up = np.zeros((*shape, 3), dtype=bool)  # up[i, k]: move +axis_k from i
    down = np.zeros((*shape, 3), dtype=bool)  # down[i, k]: move -axis_k from i
    up[...] = plus
    down[..., 0][:, :, 1:] = plus[..., 0][:, :, :-1]
    down[..., 1][:, 1:, :] = plus[..., 1][:, :-1, :]
    down[..., 2][1:, :, :] = plus[..., 2][:-1, :, :]
    seen = np.zeros(shape, dtype=bool)
    front = np.zeros(shape, dtype=bool)
    seen[tuple(start)] = front[tuple(start)] = True
    goal = tuple(goal)
    steps = 0
    while front.any():
        steps += 1
        nxt = np.zeros(shape, dtype=bool)
        nxt[:, :, 1:] |= (front & up[..., 0])[:, :, :-1]
        nxt[:, :, :-1] |= (front & down[..., 0])[:, :, 1:]
        nxt[:, 1:, :] |= (front & up[..., 1])[:, :-1, :]
        nxt[:, :-1, :] |= (front & down[..., 1])[:, 1:, :]
        nxt[1:, :, :] |= (front & up[..., 2])[:-1, :, :]
        nxt[:-1, :, :] |= (front & down[..., 2])[1:, :, :]
        nxt &= ~seen
        if nxt[goal]:
            return steps
        seen |= nxt
        front = nxt
    return -1
