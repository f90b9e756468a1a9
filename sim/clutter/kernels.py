"""The clutter task's per-interval hot paths compiled with numba.

* :func:`fill_observation` -- a step's own arithmetic is a few dozen floats; as NumPy
  calls each costs more in call overhead than in work, and it runs once per world per
  control interval. This kernel does it in one call (under a microsecond);
  ``tests/test_clutter_task.py`` holds it to the observation table of
  :class:`sim.envs.uav_clutter.UavClutterEnv`, written there in NumPy.
* :func:`fly_held` and :func:`fly_quadrotor` -- one control interval, with no Python
  per substep: MuJoCo's ``mj_step`` (:mod:`sim.core.mjnative`) and the contact sensor at
  every substep; the point mass's controls held (its PD is MuJoCo's actuators), the
  quadrotor's set at every substep by the SE(3) law
  (:func:`sim.quadrotor.se3.control_kernel`). ``tests/test_clutter_kernels.py`` holds
  them bit for bit to ``mujoco.rollout`` and to the same loop in Python.
"""

from __future__ import annotations

import numba
import numpy as np

from sim.quadrotor.se3 import control_kernel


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


@numba.njit(cache=True)
def _contact(sensordata: np.ndarray, hit_adr: int, tolerance: float, min_dist: np.ndarray) -> bool:
    """Read the contact sensor (count, distance at ``hit_adr``): lower ``min_dist[0]``;
    a real contact?"""
    if sensordata[hit_adr] <= 0:
        return False
    dist = sensordata[hit_adr + 1]
    min_dist[0] = min(min_dist[0], dist)
    return dist < -tolerance


@numba.njit(cache=True)
def fly_held(
    mj_step,
    model: int,
    data: int,
    substeps: int,
    sensordata: np.ndarray,
    hit_adr: int,
    tolerance: float,
    min_dist: np.ndarray,
    warnings: np.ndarray,
) -> int:
    """``substeps`` physics steps with the data's controls as they are. The return codes,
    the contact reading and the other arguments are :func:`fly_quadrotor`'s."""
    before = warnings.sum()
    hit = False
    for _ in range(substeps):
        mj_step(model, data)
        hit |= _contact(sensordata, hit_adr, tolerance, min_dist)
    if warnings.sum() > before:
        return -1
    return 1 if hit else 0


@numba.njit(cache=True)
def fly_quadrotor(
    mj_step,
    model: int,
    data: int,
    substeps: int,
    setpoint: np.ndarray,
    zero: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    ctrl: np.ndarray,
    sensordata: np.ndarray,
    rotors: np.ndarray,
    hit_adr: int,
    tolerance: float,
    prm: np.ndarray,
    inverse: np.ndarray,
    thrust: np.ndarray,
    min_dist: np.ndarray,
    warnings: np.ndarray,
) -> int:
    """``substeps`` physics steps toward ``setpoint`` (m) at rest; returns 1 on a real
    contact, 0 without, -1 if MuJoCo counted a warning (it then resets the data rather
    than carry a NaN, so the caller must raise).

    ``mj_step`` is :data:`sim.core.mjnative.MJ_STEP`; ``model`` and ``data`` their
    ``_address``; ``qpos`` .. ``sensordata`` and ``warnings`` (``data.warning.number``)
    that data's own arrays (views, so the stepping shows in them). A contact-sensor
    reading at ``hit_adr`` with a count > 0 lowers ``min_dist[0]`` to its distance; one
    below ``-tolerance`` is a contact. ``thrust`` ``(4,)`` is scratch for the law's output.
    """
    before = warnings.sum()
    hit = False
    for _ in range(substeps):
        control_kernel(setpoint, zero, zero, zero, qpos, qvel, prm, inverse, thrust)
        for i in range(4):
            ctrl[rotors[i]] = thrust[i]
        mj_step(model, data)
        hit |= _contact(sensordata, hit_adr, tolerance, min_dist)
    if warnings.sum() > before:
        return -1
    return 1 if hit else 0
