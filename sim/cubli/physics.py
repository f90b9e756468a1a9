"""The one-wheel Cubli's action ids, observation bounds and attitude, shared by the
``mjpath/Cubli-v0`` adapter (:mod:`sim.envs.cubli`) and the scripted controllers
(:mod:`sim.cubli.scripted`), so neither reads the other's file for them.

The model is ``models/cubli/`` (a 0.15 m cube, one momentum wheel, a wheel-speed servo and
a brake actuator).
"""

from __future__ import annotations

import math

import numpy as np

#: The thesis' five actions: set the wheel's turn direction (cw, ccw), brake it to rest,
#: raise or lower the servo's speed set point by one ``speed_step``.
CW, CCW, BRAKE, SPEED_UP, SLOW_DOWN = range(5)

#: Observation bounds. The servo caps the wheel at 350 rad/s (plus the cube's own
#: turn rate, ~10 rad/s while tipping); a tip reaches ~1 m/s; an episode ends
#: within one control step (< 0.1 m of travel) of y_goal or y_min.
WHEEL_MARGIN, VY_MAX, CUBE_EDGE = 50.0, 5.0, 0.15


def euler_zyx(quat: np.ndarray) -> tuple[float, float, float]:
    """(phi, theta, psi) (rad): roll about x, pitch about y, yaw about z of ``quat`` (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quat)
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi
