"""The Crazyflie-class quadrotor: its model, its parameters and its mixer.

``models/quadrotor/quadrotor.xml`` is the vehicle (figures and sources in its
header). This module

* builds the physics model (:func:`quadrotor_spec`): the quadrotor scene, the
  optional first-order motor lag of :class:`QuadrotorModelConfig`, and obstacle
  slots, the same ones :class:`sim.core.world.World` gives the point mass;
* reads every parameter the controller needs back from the compiled model
  (:class:`QuadrotorParams`), so the MJCF stays the one source of truth;
* maps collective thrust and body moments to the four rotor thrusts
  (:class:`Mixer`), keeping collective thrust first when the rotors saturate.

Body frame: x forward, y left, z up (thrust along +z). A rotor at ``(x_i, y_i)``
with thrust ``T_i`` and yaw coefficient ``c_i`` (the gear's torque entry, m) gives::

    f  = sum T_i          Mx = sum y_i T_i          My = -sum x_i T_i
    Mz = sum c_i T_i
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from sim.core.obstacles import add_obstacle_slots, disable_midphase
from sim.core.paths import model_path

ROTORS = ("thrust1", "thrust2", "thrust3", "thrust4")
BODY = "quadrotor"
COLLISION_GEOM = "quad_collision"


@dataclass(frozen=True)
class QuadrotorModelConfig:
    """Compile-time options of the quadrotor model.

    Attributes:
        motor_tau: first-order motor lag time constant (s); 0 = thrust follows the
            command at once. About 0.015-0.03 s for Crazyflie-class motors. With a lag
            the rotor thrusts are MuJoCo activations (``dyntype="filterexact"``).
    """

    motor_tau: float = 0.0

    def __post_init__(self) -> None:
        if not (self.motor_tau >= 0 and math.isfinite(self.motor_tau)):
            raise ValueError(f"QuadrotorModelConfig.motor_tau must be >= 0, got {self.motor_tau}")


def quadrotor_spec(
    cfg: QuadrotorModelConfig = QuadrotorModelConfig(), n_boxes: int = 0, n_cylinders: int = 0
) -> mujoco.MjSpec:
    """The quadrotor scene as an MjSpec, with motor lag and obstacle slots added."""
    spec = mujoco.MjSpec.from_file(str(model_path("quadrotor/scene.xml")))
    if cfg.motor_tau > 0:
        for name in ROTORS:
            act = spec.actuator(name)
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            act.dynprm[0] = cfg.motor_tau
        for key in spec.keys:
            # the keyframe's rotors already spin at its ctrl: no spin-up transient
            key.act = list(key.ctrl)
    add_obstacle_slots(spec, n_boxes, n_cylinders)
    return spec


def compile_quadrotor(
    cfg: QuadrotorModelConfig = QuadrotorModelConfig(), n_boxes: int = 0, n_cylinders: int = 0
) -> mujoco.MjModel:
    """Compile :func:`quadrotor_spec`; the midphase is off as for every obstacle model."""
    model = quadrotor_spec(cfg, n_boxes, n_cylinders).compile()
    disable_midphase(model)
    return model


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters, read from a compiled model.

    Attributes:
        mass: kg.  inertia: ``(3,)`` principal moments (kg m^2), body axes.
        gravity: m/s^2 (positive).
        rotor_xy: ``(4, 2)`` rotor positions in the body frame (m).
        yaw_coeff: ``(4,)`` reaction torque per newton of thrust (m), signed.
        thrust_min, thrust_max: per-rotor thrust limits (N).
        radius: collision sphere radius (m).
        motor_tau: motor lag (s), 0 without.
    """

    mass: float
    inertia: np.ndarray
    gravity: float
    rotor_xy: np.ndarray
    yaw_coeff: np.ndarray
    thrust_min: float
    thrust_max: float
    radius: float
    motor_tau: float

    @classmethod
    def of(cls, model: mujoco.MjModel) -> QuadrotorParams:
        body = model.body(BODY)
        ids = [model.actuator(n).id for n in ROTORS]
        sites = model.actuator_trnid[ids, 0]
        low, high = model.actuator_ctrlrange[ids].T
        if np.ptp(low) > 0 or np.ptp(high) > 0:
            raise ValueError("quadrotor: every rotor needs the same ctrlrange")
        dyn = model.actuator_dyntype[ids]
        tau = float(model.actuator_dynprm[ids[0], 0]) if dyn[0] != 0 else 0.0
        return cls(
            mass=float(body.subtreemass[0]),
            inertia=model.body_inertia[body.id].copy(),
            gravity=float(-model.opt.gravity[2]),
            rotor_xy=model.site_pos[sites, :2].copy(),
            yaw_coeff=model.actuator_gear[ids, 5].copy(),
            thrust_min=float(low[0]),
            thrust_max=float(high[0]),
            radius=float(model.geom_size[model.geom(COLLISION_GEOM).id, 0]),
            motor_tau=tau,
        )

    @property
    def hover_thrust(self) -> float:
        """Per-rotor thrust (N) that holds the vehicle still: m g / 4."""
        return self.mass * self.gravity / 4

    @property
    def thrust_to_weight(self) -> float:
        return 4 * self.thrust_max / (self.mass * self.gravity)

    def allocation(self) -> np.ndarray:
        """``(4, 4)`` matrix A with ``[f, Mx, My, Mz] = A @ T`` (N, N m)."""
        x, y = self.rotor_xy.T
        return np.vstack([np.ones(4), y, -x, self.yaw_coeff])


@lru_cache(maxsize=1)
def _default_params() -> QuadrotorParams:
    return QuadrotorParams.of(compile_quadrotor())


def default_params() -> QuadrotorParams:
    """Parameters of ``models/quadrotor`` without lag (compiled once per process)."""
    return _default_params()


def quadrotor_radius() -> float:
    """The collision radius (m) of ``models/quadrotor``: the ``robot_radius`` to plan with."""
    return default_params().radius


def _max_step(base: np.ndarray, step: np.ndarray, low: float, high: float) -> float:
    """Largest s in [0, 1] with ``low <= base + s * step <= high`` element-wise."""
    s = 1.0
    for b, d in zip(base, step, strict=True):
        if d > 1e-15:
            s = min(s, (high - b) / d)
        elif d < -1e-15:
            s = min(s, (low - b) / d)
    return max(0.0, s)


class Mixer:
    """Collective thrust and body moments -> four rotor thrusts, with priorities.

    Saturation keeps, in this order: collective thrust (clipped to what four rotors
    give), then roll/pitch moments (scaled down together, so the moment keeps its
    direction), then yaw moment (scaled down in what is left). Yaw comes last
    because a quadrotor's yaw authority is small (c ~ 0.025 m against an arm of
    0.028 m) and losing yaw briefly never endangers a path.
    """

    def __init__(self, params: QuadrotorParams) -> None:
        self.params = params
        self.inverse = np.linalg.inv(params.allocation())
        self._rp = self.inverse[:, 1:3].copy()
        self._yaw = self.inverse[:, 3].copy()
        self._lo, self._hi = params.thrust_min, params.thrust_max

    def mix(self, thrust: float, moment: np.ndarray) -> tuple[np.ndarray, bool]:
        """Rotor thrusts ``(4,)`` (N) for collective ``thrust`` (N) and ``moment`` ``(3,)`` (N m).

        Returns the thrusts and whether anything had to be given up (saturation).
        """
        lo, hi = self._lo, self._hi
        f = min(max(thrust, 4 * lo), 4 * hi)
        base = np.full(4, f / 4)
        d_rp = self._rp @ moment[:2]
        s_rp = _max_step(base, d_rp, lo, hi)
        base += s_rp * d_rp
        d_y = self._yaw * moment[2]
        s_y = _max_step(base, d_y, lo, hi)
        base += s_y * d_y
        saturated = f != thrust or s_rp < 1.0 or s_y < 1.0
        # rounding can leave a thrust a few ulp outside the range
        return np.minimum(np.maximum(base, lo), hi), saturated

    def wrench(self, thrusts: np.ndarray) -> np.ndarray:
        """``[f, Mx, My, Mz]`` (N, N m) produced by rotor ``thrusts`` ``(4,)``."""
        return self.params.allocation() @ np.asarray(thrusts, dtype=np.float64)
