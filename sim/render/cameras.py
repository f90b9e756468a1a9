"""Cameras of off-screen frames: the fixed three-quarter view, the chase camera.

Both are MuJoCo free cameras (``MjvCamera`` of type ``mjCAMERA_FREE``) placed in
world coordinates (m, degrees); :func:`as_camera` turns a model camera name or id
(or None, MuJoCo's default free camera) into the ``MjvCamera`` a frame is drawn from.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import StrEnum

import mujoco
import numpy as np


class CameraMode(StrEnum):
    THREE_QUARTER = "three_quarter"  # fixed, the whole workspace from above-front-left
    CHASE = "chase"  # follows the UAV from behind its direction of travel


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


def as_camera(
    model: mujoco.MjModel, camera: mujoco.MjvCamera | str | int | None
) -> mujoco.MjvCamera:
    """``camera`` as an ``MjvCamera``: kept as is, a model camera (name or id), or
    MuJoCo's default free camera for ``model`` when None."""
    if isinstance(camera, str | int):
        cam_id = camera if isinstance(camera, int) else model.camera(camera).id
        fixed = mujoco.MjvCamera()
        fixed.type, fixed.fixedcamid = mujoco.mjtCamera.mjCAMERA_FIXED, cam_id
        return fixed
    if camera is None:
        free = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, free)
        return free
    return camera
