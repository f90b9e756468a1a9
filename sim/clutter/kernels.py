"""The clutter task's observation compiled with numba.

A step's own arithmetic is a few dozen floats; as NumPy calls each costs more in call
overhead than in work, and it runs once per world per control interval. This kernel
does it in one call (under a microsecond); ``tests/test_clutter_task.py`` holds it to
the observation table of :class:`sim.envs.uav_clutter.UavClutterEnv`, written there in NumPy.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def fill_observation(
    qpos: np.ndarray,
    adr: int,
    qvel: np.ndarray,
    dof: int,
    goal: np.ndarray,
    setpoint: np.ndarray,
    yaw: float,
    ranges: np.ndarray,
    inv_range: float,
    low: np.ndarray,
    high: np.ndarray,
    out: np.ndarray,
) -> float:
    """Write the observation into ``out`` (9 + R,) float32; returns |goal - position| (m).

    Goal, velocity and setpoint error are rotated into the yaw frame (``R(yaw)^T w``),
    then every entry is clipped to ``[low, high]``.
    """
    c, s = np.cos(yaw), np.sin(yaw)
    px, py, pz = qpos[adr], qpos[adr + 1], qpos[adr + 2]
    gx, gy, gz = goal[0] - px, goal[1] - py, goal[2] - pz
    vectors = (
        (gx, gy, gz),
        (qvel[dof], qvel[dof + 1], qvel[dof + 2]),
        (setpoint[0] - px, setpoint[1] - py, setpoint[2] - pz),
    )
    k = 0
    for x, y, z in vectors:
        out[k] = c * x + s * y
        out[k + 1] = -s * x + c * y
        out[k + 2] = z
        k += 3
    for i in range(ranges.shape[0]):
        out[9 + i] = ranges[i] * inv_range
    for i in range(out.shape[0]):
        out[i] = min(max(out[i], low[i]), high[i])
    return np.sqrt(gx * gx + gy * gy + gz * gz)
