"""Geometric tracking control of a quadrotor on SE(3).

T. Lee, M. Leok and N. H. McClamroch, "Geometric tracking control of a quadrotor
UAV on SE(3)", IEEE CDC 2010, written for z up (thrust along the body +z axis)::

    e_x = x - x_d,   e_v = v - v_d
    F   = m (-kx e_x - kv e_v + g e3 + a_d)                   desired force (N)
    f   = F . R e3                                            collective thrust (N)
    b3d = F / |F|,  b1d from the yaw heading psi_d,  R_d = [b1d, b2d, b3d]
    e_R = 1/2 vee(R_d^T R - R^T R_d),  e_W = W - R^T w_d
    M   = J (-kR e_R - kW e_W) + W x J W                      body moment (N m)

Gains are per unit mass and inertia (1/s^2, 1/s), so they read as natural
frequencies: kx = w_x^2, kv = 2 zeta w_x. The desired angular velocity comes from
the reference's jerk ``j_d`` (differential flatness, Mellinger & Kumar 2011):
b3d turns at ``w_d = b3d x j_d / |F / m|`` (world frame; the heading is held, so
no yaw rate). Its derivative, the paper's remaining feed-forward term, is left
out: next to the 30 rad/s attitude loop it is small at the accelerations our time
allocation allows. Without ``j_ref`` (zeros) this is Lee's law with w_d = 0, and
so it is while the tilt limit below reshapes F: b3d then no longer follows the
reference, and its jerk would ask for the wrong turn (flights squeezed to a third
of their time flipped past 90 deg with it).

Two practical additions, both config: the horizontal part of F is scaled so the
commanded tilt stays below ``max_tilt_deg`` (a commanded flip never helps a path),
and the collective thrust has a floor ``min_thrust`` * m g so that the rotors keep
the differential thrust that makes moments even when the vehicle is upside down
(where Lee's f = F . R e3 is negative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from sim.quadrotor.model import Mixer, QuadrotorParams


@dataclass(frozen=True)
class Se3Gains:
    """Gains and limits of :class:`Se3Controller` (defaults tuned for models/quadrotor).

    Attributes:
        kx: position gain per unit mass (1/s^2); 49 is a 7 rad/s outer loop.
        kv: velocity gain per unit mass (1/s); 14 is critical damping (a 1 m step
            does not overshoot, even with the tilt limit active).
        kR: attitude gain per unit inertia (1/s^2); 900 is a 30 rad/s inner loop.
        kW: angular-rate gain per unit inertia (1/s); 54 gives a damping ratio of 0.9.
        kyaw: scale of the yaw component of kR and kW (yaw authority is small).
        max_tilt_deg: bound on the commanded tilt of b3d (deg).
        min_thrust: floor on collective thrust as a fraction of m g.
        max_collective: ceiling on collective thrust as a fraction of the four
            rotors' maximum, so that some differential thrust (attitude authority)
            is always left; the mixer would otherwise give moments up first.
        yaw: commanded heading psi_d (rad).
    """

    kx: float = 49.0
    kv: float = 14.0
    kR: float = 900.0
    kW: float = 54.0
    kyaw: float = 0.3
    max_tilt_deg: float = 45.0
    min_thrust: float = 0.2
    max_collective: float = 0.85
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kx", "kv", "kR", "kW", "kyaw"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Se3Gains.{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.max_tilt_deg < 90:
            raise ValueError(f"Se3Gains.max_tilt_deg must be in (0, 90), got {self.max_tilt_deg}")
        if not 0 <= self.min_thrust < 1:
            raise ValueError(f"Se3Gains.min_thrust must be in [0, 1), got {self.min_thrust}")
        if not 0 < self.max_collective <= 1:
            raise ValueError(
                f"Se3Gains.max_collective must be in (0, 1], got {self.max_collective}"
            )


class Se3Controller:
    """Lee-Leok-McClamroch tracking controller plus :class:`~sim.quadrotor.model.Mixer`.

    Args:
        params: the vehicle (:meth:`QuadrotorParams.of` a compiled model).
        gains: :class:`Se3Gains`.
    """

    def __init__(self, params: QuadrotorParams, gains: Se3Gains = Se3Gains()) -> None:
        self.params = params
        self.gains = gains
        self.mixer = Mixer(params)
        self._J = params.inertia.copy()
        s = np.array([1.0, 1.0, gains.kyaw])
        self._kR = gains.kR * s
        self._kW = gains.kW * np.sqrt(s)  # same damping ratio on the slower yaw axis
        self._tan_tilt = math.tan(math.radians(gains.max_tilt_deg))
        self._b1c = np.array([math.cos(gains.yaw), math.sin(gains.yaw), 0.0])
        self._f_min = gains.min_thrust * params.mass * params.gravity
        self._f_max = gains.max_collective * 4 * params.thrust_max
        self._prm = np.array(
            [
                params.mass, params.gravity, gains.kx, gains.kv, *self._kR, *self._kW,
                *self._J, self._tan_tilt, self._b1c[0], self._b1c[1], self._f_min,
                self._f_max, params.thrust_min, params.thrust_max,
            ]
        )  # fmt: skip
        self._out = np.zeros(4)
        self._zero = np.zeros(3)
        # load (or compile) the kernel now, not inside a timed flight
        hover = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        self.step(np.zeros(3), np.zeros(3), np.zeros(3), hover, np.zeros(6))

    def step(
        self,
        p_ref: np.ndarray,
        v_ref: np.ndarray,
        a_ref: np.ndarray,
        qpos: np.ndarray,
        qvel: np.ndarray,
        j_ref: np.ndarray | None = None,
    ) -> tuple[np.ndarray, bool]:
        """Rotor thrusts ``(4,)`` (N) and whether the mixer saturated, from a free joint's
        ``qpos`` ``(7,)`` and ``qvel`` ``(6,)`` (MuJoCo's order: position, quaternion
        ``(w, x, y, z)``; world velocity, body angular velocity).

        Args:
            p_ref, v_ref, a_ref: reference position (m), velocity (m/s), accel (m/s^2).
            j_ref: reference jerk (m/s^3) for the angular-velocity feed-forward.

        The replay's hot path: the law compiled with numba (about 2 us a call; the tests
        hold it to a NumPy oracle, ``tests/oracles.py``). The returned array is reused by
        the next call.
        """
        jerk = self._zero if j_ref is None else j_ref
        sat = control_kernel(
            p_ref, v_ref, a_ref, jerk, qpos, qvel, self._prm, self.mixer.inverse, self._out
        )
        return self._out, sat

    @property
    def packed(self) -> tuple[np.ndarray, np.ndarray]:
        """The arguments :func:`control_kernel` takes after the state: the packed gains and
        limits ``prm`` and the mixer's inverse ``(4, 4)``, for kernels that call the law
        inside their own compiled loop (``sim.clutter.kernels.fly_quadrotor``)."""
        return self._prm, self.mixer.inverse


@numba.njit(cache=True)
def _max_step(b: np.ndarray, d: np.ndarray, lo: float, hi: float) -> float:
    s = 1.0
    for i in range(4):
        if d[i] > 1e-15:
            s = min(s, (hi - b[i]) / d[i])
        elif d[i] < -1e-15:
            s = min(s, (lo - b[i]) / d[i])
    return max(0.0, s)


@numba.njit(cache=True)
def control_kernel(p_ref, v_ref, a_ref, j_ref, qpos, qvel, prm, inv, out):
    """Scalar form of the law (module docstring) + :meth:`Mixer.mix`; writes ``out``. Its NumPy
    oracle is ``tests/oracles.py``."""
    mass, g, kx, kv = prm[0], prm[1], prm[2], prm[3]
    ax = kx * (p_ref[0] - qpos[0]) + kv * (v_ref[0] - qvel[0]) + a_ref[0]
    ay = kx * (p_ref[1] - qpos[1]) + kv * (v_ref[1] - qvel[1]) + a_ref[1]
    az = kx * (p_ref[2] - qpos[2]) + kv * (v_ref[2] - qvel[2]) + a_ref[2] + g
    tan_tilt = prm[13]
    horiz = math.sqrt(ax * ax + ay * ay)
    vert = max(az, 1e-3)
    clamped = horiz > tan_tilt * vert
    if clamped:
        k = tan_tilt * vert / horiz
        ax *= k
        ay *= k
        az = vert
    w, x, y, z = qpos[3], qpos[4], qpos[5], qpos[6]
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n
    # R (row-major) from the quaternion, as mju_quat2Mat
    r00 = 1 - s * (y * y + z * z)
    r01 = s * (x * y - w * z)
    r02 = s * (x * z + w * y)
    r10 = s * (x * y + w * z)
    r11 = 1 - s * (x * x + z * z)
    r12 = s * (y * z - w * x)
    r20 = s * (x * z - w * y)
    r21 = s * (y * z + w * x)
    r22 = 1 - s * (x * x + y * y)
    thrust = mass * (ax * r02 + ay * r12 + az * r22)
    thrust = min(max(thrust, prm[16]), prm[17])
    na = math.sqrt(ax * ax + ay * ay + az * az)
    b3x, b3y, b3z = ax / na, ay / na, az / na
    c1x, c1y = prm[14], prm[15]
    # b2d = b3d x b1c (b1c has no z component)
    b2x, b2y, b2z = -b3z * c1y, b3z * c1x, b3x * c1y - b3y * c1x
    nb = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    b2x, b2y, b2z = b2x / nb, b2y / nb, b2z / nb
    b1x = b2y * b3z - b2z * b3y
    b1y = b2z * b3x - b2x * b3z
    b1z = b2x * b3y - b2y * b3x
    # E = Rd^T R; only the off-diagonal entries enter e_R
    e10 = b2x * r00 + b2y * r10 + b2z * r20
    e01 = b1x * r01 + b1y * r11 + b1z * r21
    e20 = b3x * r00 + b3y * r10 + b3z * r20
    e02 = b1x * r02 + b1y * r12 + b1z * r22
    e21 = b3x * r01 + b3y * r11 + b3z * r21
    e12 = b2x * r02 + b2y * r12 + b2z * r22
    ex, ey, ez = 0.5 * (e21 - e12), 0.5 * (e02 - e20), 0.5 * (e10 - e01)
    wx, wy, wz = qvel[3], qvel[4], qvel[5]
    # w_d = b3d x j_ref / |a| (world), compared in the body frame: R^T w_d
    dx = dy = dz = 0.0
    if not clamped:
        dx = (b3y * j_ref[2] - b3z * j_ref[1]) / na
        dy = (b3z * j_ref[0] - b3x * j_ref[2]) / na
        dz = (b3x * j_ref[1] - b3y * j_ref[0]) / na
    ux = wx - (r00 * dx + r10 * dy + r20 * dz)
    uy = wy - (r01 * dx + r11 * dy + r21 * dz)
    uz = wz - (r02 * dx + r12 * dy + r22 * dz)
    jx, jy, jz = prm[10], prm[11], prm[12]
    mx = jx * (-prm[4] * ex - prm[7] * ux) + (wy * jz * wz - wz * jy * wy)
    my = jy * (-prm[5] * ey - prm[8] * uy) + (wz * jx * wx - wx * jz * wz)
    mz = jz * (-prm[6] * ez - prm[9] * uz) + (wx * jy * wy - wy * jx * wx)
    lo, hi = prm[18], prm[19]
    f = min(max(thrust, 4 * lo), 4 * hi)
    d = np.empty(4)
    for i in range(4):
        out[i] = 0.25 * f
        d[i] = inv[i, 1] * mx + inv[i, 2] * my
    s_rp = _max_step(out, d, lo, hi)
    for i in range(4):
        out[i] += s_rp * d[i]
        d[i] = inv[i, 3] * mz
    s_y = _max_step(out, d, lo, hi)
    for i in range(4):
        out[i] = min(max(out[i] + s_y * d[i], lo), hi)
    return f != thrust or s_rp < 1.0 or s_y < 1.0


def tilt_deg(quat: np.ndarray) -> float:
    """Angle (deg) between the body z axis and world up, from a ``(w, x, y, z)`` quaternion."""
    w, x, y, z = (float(q) for q in quat)
    n = w * w + x * x + y * y + z * z
    cos_tilt = 1.0 - 2.0 * (x * x + y * y) / n  # R[2, 2]
    return math.degrees(math.acos(min(1.0, max(-1.0, cos_tilt))))
