"""Wind on a replayed flight: the sensing task's gusts (:mod:`sim.sensing.wind`) for ``fly``.

:class:`FlightWind` pushes one body of a flight with the seeded steady wind plus
Ornstein-Uhlenbeck gusts of :class:`sim.sensing.wind.WindProcess`, held over
``interval`` seconds (0.1 s, the sensing task's control interval) and advanced
between intervals, through the linear drag ``F = k (w - v)``: ``k w`` as the body's
``xfrc_applied`` force, ``-k v`` as the translational ``dof_damping`` (MuJoCo
computes it at every ``mj_step``). :meth:`start` sets both, :meth:`stop` puts the
model's damping back (a World's model is reused across flights). So "free on the
lattice, clipped in flight" can be measured for any planned path at the gust levels
of the sensing table (``mjpath replay --wind``, ``sim.flight.reliability``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sim.sensing.wind import WindProcess, wind_wrench

#: seconds the wind is held between two advances of its gust process
INTERVAL = 0.1


def check_wind(wind: float) -> float:
    """``wind`` (a gust intensity, m/s) if it is a finite number >= 0; ValueError naming it."""
    if not (math.isfinite(wind) and wind >= 0):
        raise ValueError(f"wind: must be a finite number >= 0 m/s, got {wind}")
    return float(wind)


class FlightWind:
    """Gusts of ``intensity`` (m/s) on ``body`` through drag ``coefficient`` (N s/m).

    Args:
        intensity: gust intensity sigma (m/s; the steady part is sigma / 2).
        seed: the wind's own random stream (the same seed, the same gusts).
        coefficient: linear drag (N s/m), e.g. :data:`sim.sensing.wind.POINT_DRAG`.
        body: the pushed body's id; dofs: its three translational dof addresses.
    """

    def __init__(self, intensity: float, seed: int, coefficient: float, body: int,
                 dofs: np.ndarray) -> None:  # fmt: skip
        if not (math.isfinite(coefficient) and coefficient >= 0):
            raise ValueError(f"wind drag: must be a finite number >= 0 N s/m, got {coefficient}")
        self.process = WindProcess(intensity, INTERVAL)
        self.rng = np.random.default_rng([int(seed), 7411])
        self.coefficient = float(coefficient)
        self.body, self.dofs = int(body), np.asarray(dofs, dtype=np.int64)
        self.every = 1
        self._saved: np.ndarray | None = None

    def start(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Draw the wind, set the drag's damping, apply the first interval's force."""
        self.every = max(1, round(INTERVAL / float(model.opt.timestep)))
        self._saved = model.dof_damping[self.dofs].copy()
        model.dof_damping[self.dofs] = self.coefficient
        self.process.reset(self.rng)
        data.xfrc_applied[self.body] = wind_wrench(self.process.velocity, self.coefficient)

    def before_step(self, step: int, data: mujoco.MjData) -> None:
        """Advance the gusts at every interval boundary (physics step ``step`` > 0)."""
        if step > 0 and step % self.every == 0:
            self.process.advance(self.rng)
            data.xfrc_applied[self.body] = wind_wrench(self.process.velocity, self.coefficient)

    def stop(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Put the model's damping back and take the force off."""
        if self._saved is not None:
            model.dof_damping[self.dofs] = self._saved
            self._saved = None
        data.xfrc_applied[self.body] = 0.0


def free_body_wind(intensity: float, seed: int, coefficient: float,
                   model: mujoco.MjModel) -> FlightWind | None:  # fmt: skip
    """The wind on the body of ``model``'s free joint (the quadrotor), or None in still air."""
    if intensity <= 0:
        return None
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    joints = [j for j in range(model.njnt) if int(model.jnt_type[j]) == free]
    if len(joints) != 1:
        raise ValueError(f"wind: the flown model needs one free joint, it has {len(joints)}")
    j = joints[0]
    dofs = int(model.jnt_dofadr[j]) + np.arange(3)  # a free joint's dofs: linear, world frame
    return FlightWind(intensity, seed, coefficient, int(model.jnt_bodyid[j]), dofs)
