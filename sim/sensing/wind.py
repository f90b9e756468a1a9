"""Wind: a steady part plus Ornstein-Uhlenbeck gusts, pushing a vehicle through linear drag.

Wind velocity ``w(t) = w_steady + g(t)`` (m/s), for a gust intensity ``sigma`` (m/s):

* steady part: horizontal, magnitude ``sigma / 2``, heading uniform in [0, 2 pi),
  drawn once per episode;
* gusts: an Ornstein-Uhlenbeck process per axis with time constant ``tau`` (s,
  default 1 s) and stationary std ``sigma`` on x and y, ``sigma / 2`` on z (a
  Dryden-like spectrum, first order, with length scale ``L = V tau``). It is held
  over each control interval ``dt`` and advanced exactly:
  ``g_{k+1} = a g_k + s sqrt(1 - a^2) xi``, ``a = exp(-dt / tau)``, ``xi ~ N(0, 1)``;
  ``g_0`` is drawn from the stationary law, so the gusts start in steady state.

Drag model: linear in the air-relative velocity, ``F = k (w - v)`` (N), with a per-
vehicle coefficient ``k`` (N s/m). MuJoCo applies it in two exact parts: ``k w`` as
a constant force ``xfrc_applied`` on the body over the interval, ``-k v`` as the
translational ``dof_damping`` (a passive force computed in every ``mj_step``), so
the drag follows the vehicle's velocity at every substep without Python.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

#: gust time constant (s)
GUST_TAU = 1.0
#: linear drag coefficients (N s/m): 4 m/s of air speed pushes the point mass with 2 N
#: (a fifth of a motor's 10 N) and the quadrotor with 0.04 N (15 % of its weight)
POINT_DRAG = 0.5
QUADROTOR_DRAG = 0.01


class WindProcess:
    """Seeded wind for one episode: :meth:`reset` draws it, :meth:`advance` steps it.

    Args:
        intensity: gust intensity ``sigma`` (m/s); 0 = still air (``velocity`` stays 0).
        dt: control interval (s) the gusts are held over.
        tau: gust time constant (s).
    """

    def __init__(self, intensity: float, dt: float, tau: float = GUST_TAU) -> None:
        if not (intensity >= 0 and math.isfinite(intensity)):
            raise ValueError(f"wind: must be a finite number >= 0 (m/s), got {intensity}")
        if not (dt > 0 and tau > 0):
            raise ValueError(f"wind: dt and tau must be > 0, got {dt} and {tau}")
        self.intensity = float(intensity)
        self.std = self.intensity * np.array([1.0, 1.0, 0.5])
        self.a = math.exp(-dt / tau)
        self.b = math.sqrt(1.0 - self.a * self.a)
        self.steady = np.zeros(3)
        self.gust = np.zeros(3)

    @property
    def velocity(self) -> np.ndarray:
        """Wind velocity ``(3,)`` (m/s) over the current interval."""
        return self.steady + self.gust

    def reset(self, rng: np.random.Generator) -> None:
        """Draw the steady part and a stationary first gust (no draws when still)."""
        if self.intensity == 0.0:
            self.steady[:] = 0.0
            self.gust[:] = 0.0
            return
        heading = rng.uniform(0.0, 2.0 * math.pi)
        half = 0.5 * self.intensity
        self.steady[:] = (half * math.cos(heading), half * math.sin(heading), 0.0)
        self.gust[:] = self.std * rng.standard_normal(3)

    def advance(self, rng: np.random.Generator) -> None:
        """Step the gusts by one interval."""
        if self.intensity == 0.0:
            return
        self.gust[:] = self.a * self.gust + self.b * self.std * rng.standard_normal(3)


def set_drag(model: mujoco.MjModel, dofs: np.ndarray, coefficient: float) -> None:
    """The ``-k v`` half of the drag: ``dof_damping`` ``k`` (N s/m) on translational ``dofs``."""
    model.dof_damping[dofs] = coefficient


def wind_wrench(velocity: np.ndarray, coefficient: float) -> np.ndarray:
    """The ``k w`` half of the drag as an ``xfrc_applied`` row ``(6,)`` (force N, torque 0)."""
    out = np.zeros(6)
    out[:3] = coefficient * np.asarray(velocity, dtype=np.float64)
    return out
