"""Waypoint tracking: the trapezoid :class:`Trajectory` and the UAV position PD.

The controller follows a :class:`Trajectory`, a time parametrisation of a polyline of
waypoints (the arm's servos follow one in joint space: :mod:`sim.arm.servo`). Each
segment has its own trapezoidal speed profile (accelerate at ``max_accel``, cruise at
``max_speed``, decelerate; a triangle when the segment is too short to reach cruise
speed) and the reference comes to rest at every corner. Stopping at corners is
deliberate: a planner certified the straight segments, not the rounded curve a blended
profile would fly, so the reference never cuts a corner. Consecutive collinear segments
(a lattice path walking straight) are merged first, so a straight run is one segment,
not many stops.

UAV (``models/uav/uav.xml``: a 0.5 kg sphere on x/y/z slide joints driven by
three force motors, ctrlrange +-10 N)::

    v_cmd = v_ref + (kp / kd) (p_ref - p)          clipped to |v_cmd| <= speed_limit
    f     = m a_ref + kd (v_cmd - v) - m g          clipped per axis to the ctrlrange

Unclipped this is exactly the PD law ``m a_ref + kp e + kd de/dt`` with gravity
feed-forward; the clip on ``v_cmd`` is the speed limit, so a large tracking error
(e.g. after a contact) is recovered at a bounded speed rather than with a lunge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

_COLLINEAR_TOL = 1e-9


@dataclass(frozen=True)
class Trajectory:
    """Rest-to-rest trapezoidal time parametrisation of a polyline.

    Attributes:
        waypoints: ``(K, d)`` corners, collinear interior points removed.
        t_knots: ``(K,)`` arrival time (s) at each corner; ``t_knots[0] == 0``.
        v_peak: ``(K-1,)`` peak speed of each segment (units of the waypoints per s).
        t_accel: ``(K-1,)`` duration (s) of the acceleration (= deceleration) phase.
        accel: acceleration magnitude used on every segment.
    """

    waypoints: np.ndarray
    t_knots: np.ndarray
    v_peak: np.ndarray
    t_accel: np.ndarray
    accel: float

    @classmethod
    def through(cls, waypoints: np.ndarray, max_speed: float, max_accel: float) -> Trajectory:
        """Time-parametrise ``waypoints`` ``(N, d)`` with speed and acceleration limits.

        Raises ValueError for an empty or non-finite path or non-positive limits.
        """
        if not (max_speed > 0 and max_accel > 0):
            raise ValueError(
                f"max_speed and max_accel must be > 0, got {max_speed} and {max_accel}"
            )
        points = simplify_polyline(waypoints)
        if len(points) < 2:
            zeros = np.zeros(0)
            return cls(points, np.zeros(1), zeros, zeros, float(max_accel))
        lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
        # triangle profile when the segment is shorter than accel + decel to max_speed
        v_peak = np.minimum(max_speed, np.sqrt(lengths * max_accel))
        t_accel = v_peak / max_accel
        t_cruise = (lengths - v_peak * t_accel) / v_peak
        durations = 2 * t_accel + np.maximum(t_cruise, 0.0)
        t_knots = np.concatenate([[0.0], np.cumsum(durations)])
        return cls(points, t_knots, v_peak, t_accel, float(max_accel))

    @property
    def duration(self) -> float:
        """Time (s) at which the reference arrives, at rest, at the last waypoint."""
        return float(self.t_knots[-1])

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference ``(position, velocity, acceleration)``, each ``(d,)``, at time ``t`` (s).

        Before 0 the reference holds the first waypoint, after :attr:`duration` the last.
        """
        p, v, a = self.sample_many(np.array([float(t)]))
        return p[0], v[0], a[0]

    def sample_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample` at each of ``t`` ``(T,)`` (s) -> three ``(T, d)`` arrays."""
        t = np.asarray(t, dtype=np.float64)
        points = self.waypoints
        d = points.shape[1]
        pos = np.repeat(points[-1:], len(t), axis=0)
        vel = np.zeros((len(t), d))
        acc = np.zeros((len(t), d))
        if len(points) < 2:
            return pos, vel, acc
        before = t <= 0.0
        pos[before] = points[0]
        moving = ~before & (t < self.t_knots[-1])
        tm = t[moving]
        i = np.clip(np.searchsorted(self.t_knots, tm, side="right") - 1, 0, len(points) - 2)
        tau = tm - self.t_knots[i]
        seg_t = self.t_knots[i + 1] - self.t_knots[i]
        a, vp, ta = self.accel, self.v_peak[i], self.t_accel[i]
        left = seg_t - tau
        rising, falling = tau < ta, tau > seg_t - ta
        s = np.where(
            rising,
            0.5 * a * tau**2,
            np.where(falling, vp * (seg_t - ta) - 0.5 * a * left**2, vp * (tau - 0.5 * ta)),
        )
        v = np.where(rising, a * tau, np.where(falling, a * left, vp))
        ac = np.where(rising, a, np.where(falling, -a, 0.0))
        delta = points[1:] - points[:-1]
        unit = (delta / np.linalg.norm(delta, axis=1, keepdims=True))[i]
        pos[moving] = points[i] + s[:, None] * unit
        vel[moving] = v[:, None] * unit
        acc[moving] = ac[:, None] * unit
        return pos, vel, acc


def simplify_polyline(waypoints: np.ndarray) -> np.ndarray:
    """Drop repeated points and interior points on a straight line; returns ``(K, d)``.

    Raises ValueError when ``waypoints`` is not a non-empty finite ``(N, d)`` array.
    """
    points = np.asarray(waypoints, dtype=np.float64)
    if points.ndim != 2 or len(points) == 0 or not np.isfinite(points).all():
        raise ValueError(f"waypoints must be a non-empty finite (N, d) array, got {points.shape}")
    keep = [points[0]]
    for p in points[1:]:
        if np.linalg.norm(p - keep[-1]) > _COLLINEAR_TOL:
            keep.append(p)
    out = [keep[0]]
    for i in range(1, len(keep) - 1):
        u = keep[i] - out[-1]
        w = keep[i + 1] - keep[i]
        cross = np.linalg.norm(u) * np.linalg.norm(w) - float(u @ w)
        if cross > _COLLINEAR_TOL * max(1.0, float(np.linalg.norm(u) * np.linalg.norm(w))):
            out.append(keep[i])
    if len(keep) > 1:
        out.append(keep[-1])
    return np.array(out)


@dataclass(frozen=True)
class UavControlConfig:
    """Gains and limits of the UAV position controller (defaults suit models/uav).

    Attributes:
        kp: position gain (N/m). With the 0.5 kg UAV, kp = 40 gives a natural
            frequency of sqrt(kp / m) ~ 8.9 rad/s.
        kd: velocity gain (N s/m); 6 gives a damping ratio of ~0.67.
        max_speed: cruise speed of the reference (m/s).
        max_accel: acceleration of the reference (m/s^2). m * max_accel plus the
            feedback must stay inside the motors' +-10 N (and 10 - m g = 5.1 N
            upwards) for the trajectory to be flyable.
        speed_limit: bound on the commanded velocity ``|v_cmd|`` (m/s).
        max_force: per-axis force limit (N); the actuators' ctrlrange applies too.
    """

    kp: float = 40.0
    kd: float = 6.0
    max_speed: float = 1.0
    max_accel: float = 2.0
    speed_limit: float = 1.5
    max_force: float = 10.0

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "max_speed", "max_accel", "speed_limit", "max_force"):
            if not getattr(self, name) > 0:
                raise ValueError(f"UavControlConfig.{name} must be > 0, got {getattr(self, name)}")


class UavController:
    """Position PD along a :class:`Trajectory` for the point-mass UAV.

    Reads the UAV's mass, gravity and the actuators' ctrlrange from ``model``
    (actuators ``fx``, ``fy``, ``fz``; body ``uav``).
    """

    def __init__(
        self, model: mujoco.MjModel, trajectory: Trajectory, cfg: UavControlConfig
    ) -> None:
        self.cfg = cfg
        self.trajectory = trajectory
        self.mass = float(model.body("uav").subtreemass[0])
        self.gravity = np.array(model.opt.gravity, dtype=np.float64)
        ids = [model.actuator(name).id for name in ("fx", "fy", "fz")]
        self.actuator_ids = np.array(ids)
        rng = model.actuator_ctrlrange[ids]
        self.low = np.maximum(rng[:, 0], -cfg.max_force)
        self.high = np.minimum(rng[:, 1], cfg.max_force)
        self._ratio = cfg.kp / cfg.kd
        self._mass_ff = -self.mass * self.gravity  # gravity feed-forward (N)
        self._hold_consts = (
            tuple(self._mass_ff.tolist()),
            tuple(self.low.tolist()),
            tuple(self.high.tolist()),
        )

    def force(self, t: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Actuator forces ``(3,)`` (N) at time ``t`` (s) for the UAV state (m, m/s)."""
        return self.force_from_reference(*self.trajectory.sample(t), position, velocity)

    def force_from_reference(
        self,
        p_ref: np.ndarray,
        v_ref: np.ndarray,
        a_ref: np.ndarray,
        position: np.ndarray,
        velocity: np.ndarray,
    ) -> np.ndarray:
        """Forces ``(3,)`` (N) for a reference sampled in advance (:meth:`Trajectory.sample_many`).

        The replay loop uses this: the reference depends on time only, so it is
        computed for every step at once.
        """
        v_cmd = v_ref + self._ratio * (p_ref - position)
        speed = math.sqrt(float(v_cmd @ v_cmd))
        if speed > self.cfg.speed_limit:
            v_cmd *= self.cfg.speed_limit / speed
        f = self._mass_ff + self.mass * a_ref + self.cfg.kd * (v_cmd - velocity)
        return np.minimum(np.maximum(f, self.low), self.high)

    def hold_forces(
        self, target: tuple[float, float, float], position: np.ndarray, velocity: np.ndarray
    ) -> tuple[float, float, float]:
        """:meth:`force_from_reference` for a target held at rest (``v_ref = a_ref = 0``).

        The same control law, in plain floats: at 500 Hz inside an env step, NumPy's
        per-call overhead on 3-vectors would cost more than ``mj_step`` itself.
        ``position`` and ``velocity`` are the UAV's ``(3,)`` state (m, m/s).
        """
        cfg, r = self.cfg, self._ratio
        px, py, pz = position.tolist()
        vx, vy, vz = velocity.tolist()
        cx, cy, cz = r * (target[0] - px), r * (target[1] - py), r * (target[2] - pz)
        speed = math.sqrt(cx * cx + cy * cy + cz * cz)
        if speed > cfg.speed_limit:
            s = cfg.speed_limit / speed
            cx, cy, cz = cx * s, cy * s, cz * s
        (gx, gy, gz), (lx, ly, lz), (hx, hy, hz) = self._hold_consts
        kd = cfg.kd
        return (
            min(max(gx + kd * (cx - vx), lx), hx),
            min(max(gy + kd * (cy - vy), ly), hy),
            min(max(gz + kd * (cz - vz), lz), hz),
        )
