"""Minimum-snap piecewise polynomials through waypoints, timed for a quadrotor.

D. Mellinger and V. Kumar, "Minimum snap trajectory generation and control for
quadrotors", ICRA 2011: each axis is a piecewise polynomial of degree 7 that
passes through every waypoint, starts and ends at rest (velocity, acceleration
and jerk zero) and minimises ``sum_i int |d^4 p / dt^4|^2 dt``. At a free interior
knot the optimum is continuous up to the 6th derivative (the Euler-Lagrange
condition of a 4th-order cost), so with the segment times fixed the optimum is
the unique degree-7 spline with those conditions: an ``8 n x 8 n`` linear system
(``n`` segments), solved here directly. tests/test_min_snap.py checks it against
the explicit quadratic programme (Mellinger's form, continuity to snap only,
solved as a KKT system). Polynomials are in the normalised time
``tau = (t - t_i) / T_i`` per segment, which keeps the system well conditioned.

Time allocation (:func:`min_snap_through`), the rule:

1. Collinear interior waypoints are merged (:func:`sim.uav.control.simplify_polyline`).
2. Segment ``i`` gets the rest-to-rest trapezoid time ``T_i`` of its length at
   ``max_speed`` and ``max_accel``, relative times only. The trapezoid makes a
   corner slow, which keeps the curve close to the planned corner; a segment
   split by step 5 hands half its time to each half, so a split adds no stop.
3. The reference is *flyable* when, sampled ``samples_per_segment`` times per
   segment, its speed is <= ``max_speed``, its specific thrust ``|a + g e3|`` lies in
   ``[min_thrust * g, thrust_fraction * f_max / m]`` and the tilt of ``a + g e3`` is
   <= ``max_tilt_deg``. ``thrust_fraction`` < 1 leaves the rest of the rotors'
   range for feedback and attitude moments.
4. All times are scaled by one factor ``k`` (a uniform stretch keeps the curve
   and scales velocity by ``1/k``, acceleration by ``1/k^2``): the smallest ``k``
   that keeps the reference flyable, found by bisection, so the limits hold and
   one of them is met to 0.1 %. (Tried and dropped: cruise-time relative times,
   30 % faster but 0.10 m corner cuts that refinement did not bring back to 2 cm;
   lengthening only the segments that break a limit, which diverged.)
5. With ``max_deviation`` set, a segment whose curve strays farther than that
   from its straight polyline segment (or, with an ``is_free`` callback, whose
   curve leaves free space) is split at its midpoint and steps 2-4 repeat (the
   refinement of Richter, Bry and Roy, ISRR 2013), at most ``max_refinements`` times.

``time_scale`` < 1 skips nothing and squeezes the allocated times afterwards: the
knob that makes a too-aggressive reference on purpose.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import factorial

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from sim.uav.control import simplify_polyline

DEGREE = 7
N_COEFF = DEGREE + 1


@dataclass(frozen=True)
class MinSnapConfig:
    """Limits and refinement settings of :func:`min_snap_through`.

    Attributes:
        max_speed: bound on the reference speed (m/s).
        max_accel: acceleration of the initial trapezoid times (m/s^2; relative only).
        thrust_fraction: the reference may ask at most this fraction of the
            vehicle's maximum collective thrust.
        min_thrust: ... and at least this fraction of m g (no commanded free fall).
        max_tilt_deg: bound on the tilt the reference asks for (deg).
        max_deviation: split segments whose curve strays farther than this from
            the straight segment (m); 0 disables.
        max_refinements: rounds of splitting.
        samples_per_segment: reference samples per segment for the checks.
        time_scale: multiply the allocated times by this (< 1: too aggressive).
    """

    max_speed: float = 1.0
    max_accel: float = 2.0
    thrust_fraction: float = 0.6
    min_thrust: float = 0.3
    max_tilt_deg: float = 25.0
    max_deviation: float = 0.02
    max_refinements: int = 6
    samples_per_segment: int = 32
    time_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_accel", "thrust_fraction", "max_tilt_deg", "time_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"MinSnapConfig.{name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.min_thrust < 1:
            raise ValueError(f"MinSnapConfig.min_thrust must be in [0, 1), got {self.min_thrust}")
        if self.max_deviation < 0 or self.max_refinements < 0 or self.samples_per_segment < 4:
            raise ValueError("MinSnapConfig: max_deviation, max_refinements >= 0, samples >= 4")


def _deriv_row(k: int, tau: float) -> np.ndarray:
    """``(8,)`` coefficients of the k-th tau-derivative of ``sum c_j tau^j`` at ``tau``."""
    row = np.zeros(N_COEFF)
    for j in range(k, N_COEFF):
        row[j] = factorial(j) / factorial(j - k) * tau ** (j - k)
    return row


def solve_spline(waypoints: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """Minimum-snap coefficients ``(n, 8, d)`` through ``waypoints`` ``(n + 1, d)``.

    ``durations`` ``(n,)`` (s). Segment i is ``p(t) = sum_j c[i, j] tau^j`` with
    ``tau = (t - t_i) / durations[i]``.
    """
    points = np.asarray(waypoints, dtype=np.float64)
    T = np.asarray(durations, dtype=np.float64)
    n = len(T)
    size = N_COEFF * n
    A = np.zeros((size, size))
    b = np.zeros((size, points.shape[1]))
    r = 0
    for i in range(n):
        cols = slice(N_COEFF * i, N_COEFF * (i + 1))
        A[r, cols], b[r] = _deriv_row(0, 0.0), points[i]
        A[r + 1, cols], b[r + 1] = _deriv_row(0, 1.0), points[i + 1]
        r += 2
    for k in (1, 2, 3):  # at rest at both ends
        A[r, 0:N_COEFF] = _deriv_row(k, 0.0)
        A[r + 1, size - N_COEFF :] = _deriv_row(k, 1.0)
        r += 2
    for i in range(n - 1):  # C6 at each interior knot, in physical time
        left, right = (
            slice(N_COEFF * i, N_COEFF * (i + 1)),
            slice(N_COEFF * (i + 1), N_COEFF * (i + 2)),
        )
        for k in range(1, 7):
            # multiplied through by T_i^k so every entry is O(1)
            A[r, left] = _deriv_row(k, 1.0)
            A[r, right] = -_deriv_row(k, 0.0) * (T[i] / T[i + 1]) ** k
            r += 1
    # ~8 non-zeros a row: a sparse LU is ~50x faster than a dense solve at n = 30
    coeff = scipy.sparse.linalg.spsolve(scipy.sparse.csc_matrix(A), b)
    return coeff.reshape(n, N_COEFF, points.shape[1])


@dataclass(frozen=True)
class MinSnapTrajectory:
    """A piecewise degree-7 polynomial, the quadrotor's reference.

    Attributes:
        waypoints: ``(n + 1, 3)`` knots it passes (m), after merging and refinement.
        t_knots: ``(n + 1,)`` knot times (s); ``t_knots[0] == 0``.
        coeff: ``(n, 8, 3)`` coefficients in the normalised time of each segment.
        time_factor: the stretch ``k`` the allocation rule chose (with ``time_scale``).
        refinements: segments split by the deviation / free-space check.
    """

    waypoints: np.ndarray
    t_knots: np.ndarray
    coeff: np.ndarray
    time_factor: float = 1.0
    refinements: int = 0

    @property
    def duration(self) -> float:
        """Time (s) at which the reference arrives, at rest, at the last waypoint."""
        return float(self.t_knots[-1])

    def _replace_factor(self, factor: float) -> MinSnapTrajectory:
        return MinSnapTrajectory(self.waypoints, self.t_knots, self.coeff, factor, self.refinements)

    def derivatives(self, t: np.ndarray, order: int = 2) -> list[np.ndarray]:
        """Position and its first ``order`` time derivatives at ``t`` ``(T,)`` -> ``(T, 3)`` each.

        Before 0 the reference holds the first waypoint, after :attr:`duration` the
        last (at rest).
        """
        t = np.asarray(t, dtype=np.float64)
        d = self.waypoints.shape[1]
        if len(self.coeff) == 0:
            return [np.repeat(self.waypoints[:1], len(t), 0)] + [
                np.zeros((len(t), d)) for _ in range(order)
            ]
        tc = np.clip(t, 0.0, self.duration)
        i = np.clip(np.searchsorted(self.t_knots, tc, side="right") - 1, 0, len(self.coeff) - 1)
        T = (self.t_knots[i + 1] - self.t_knots[i])[:, None]
        tau = (tc - self.t_knots[i])[:, None]
        tau = tau / T
        c = self.coeff[i]  # (T, 8, d)
        out = []
        for k in range(order + 1):
            acc = np.zeros((len(t), d))
            for j in range(N_COEFF - 1, k - 1, -1):  # Horner in tau
                acc = acc * tau + c[:, j] * (factorial(j) / factorial(j - k))
            val = acc / T**k
            if k > 0:
                val[(t <= 0.0) | (t >= self.duration)] = 0.0
            out.append(val)
        return out

    def sample_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference ``(position, velocity, acceleration)``, each ``(T, 3)``, at ``t`` (s)."""
        p, v, a = self.derivatives(t, 2)
        return p, v, a


def _trapezoid_times(points: np.ndarray, max_speed: float, max_accel: float) -> np.ndarray:
    """Rest-to-rest trapezoid time (s) of each segment at ``max_speed``, ``max_accel``."""
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    v_peak = np.minimum(max_speed, np.sqrt(lengths * max_accel))
    return 2 * v_peak / max_accel + np.maximum(lengths / v_peak - v_peak / max_accel, 0.0)


def reference_demand(
    traj: MinSnapTrajectory, gravity: float, samples_per_segment: int = 32
) -> dict[str, float]:
    """Peak speed (m/s), specific thrust range (m/s^2) and tilt (deg) the reference asks."""
    n = len(traj.coeff)
    if n == 0:
        return {"speed": 0.0, "thrust_max": gravity, "thrust_min": gravity, "tilt_deg": 0.0}
    s = (np.arange(samples_per_segment) + 0.5) / samples_per_segment
    t = (traj.t_knots[:-1, None] + np.diff(traj.t_knots)[:, None] * s).ravel()
    _, v, a = traj.derivatives(t, 2)
    thrust = a.copy()
    thrust[:, 2] += gravity
    norm = np.linalg.norm(thrust, axis=1)
    tilt = np.degrees(np.arctan2(np.linalg.norm(thrust[:, :2], axis=1), thrust[:, 2]))
    return {
        "speed": float(np.linalg.norm(v, axis=1).max()),
        "thrust_max": float(norm.max()),
        "thrust_min": float(np.where(thrust[:, 2] > 0, norm, -norm).min()),
        "tilt_deg": float(tilt.max()),
    }


def _flyable(
    traj: MinSnapTrajectory, cfg: MinSnapConfig, gravity: float, max_specific_thrust: float
) -> bool:
    need = reference_demand(traj, gravity, cfg.samples_per_segment)
    return (
        need["speed"] <= cfg.max_speed
        and need["thrust_max"] <= cfg.thrust_fraction * max_specific_thrust
        and need["thrust_min"] >= cfg.min_thrust * gravity
        and need["tilt_deg"] <= cfg.max_tilt_deg
    )


def _timed(points: np.ndarray, rel: np.ndarray, coeff: np.ndarray, k: float) -> MinSnapTrajectory:
    return MinSnapTrajectory(points, np.concatenate([[0.0], np.cumsum(rel * k)]), coeff, k)


def _allocate(
    points: np.ndarray,
    rel: np.ndarray,
    cfg: MinSnapConfig,
    gravity: float,
    max_specific_thrust: float,
) -> MinSnapTrajectory:
    if cfg.thrust_fraction * max_specific_thrust <= gravity:
        raise ValueError("min snap: no time allocation keeps the reference within the limits")
    # uniform scaling leaves the tau-coefficients unchanged: one solve serves every k
    coeff = solve_spline(points, rel)
    lo, hi = 0.05, 1.0
    while not _flyable(_timed(points, rel, coeff, hi), cfg, gravity, max_specific_thrust):
        lo, hi = hi, 2 * hi
        if hi > 1e4:
            raise ValueError("min snap: no time allocation keeps the reference within the limits")
    for _ in range(40):  # bisection to 0.1 %
        if hi - lo <= 1e-3 * hi:
            break
        mid = 0.5 * (lo + hi)
        if _flyable(_timed(points, rel, coeff, mid), cfg, gravity, max_specific_thrust):
            hi = mid
        else:
            lo = mid
    return _timed(points, rel * hi, coeff, 1.0)._replace_factor(hi)


def _segment_deviation(traj: MinSnapTrajectory, samples: int) -> np.ndarray:
    """``(n,)`` largest distance (m) of each segment's curve from its straight chord."""
    s = (np.arange(1, samples) / samples)[None, :]
    t = traj.t_knots[:-1, None] + np.diff(traj.t_knots)[:, None] * s
    p = traj.derivatives(t.ravel(), 0)[0].reshape(len(traj.coeff), samples - 1, -1)
    a, b = traj.waypoints[:-1, None], traj.waypoints[1:, None]
    ab = b - a
    u = np.clip(np.sum((p - a) * ab, axis=2) / np.sum(ab * ab, axis=2), 0, 1)
    return np.linalg.norm(p - (a + u[..., None] * ab), axis=2).max(axis=1)


def min_snap_through(
    waypoints: np.ndarray,
    cfg: MinSnapConfig = MinSnapConfig(),
    *,
    gravity: float = 9.81,
    max_specific_thrust: float = 2.25 * 9.81,
    is_free: Callable[[np.ndarray], np.ndarray] | None = None,
) -> MinSnapTrajectory:
    """Minimum-snap reference through ``waypoints`` ``(N, 3)`` (m), timed by the module's rule.

    Args:
        waypoints: the path, start first.
        cfg: limits and refinement.
        gravity: m/s^2.
        max_specific_thrust: the vehicle's maximum collective thrust over its mass (m/s^2).
        is_free: optional ``(M, 3) -> bool (M,)``: which reference points are
            collision-free (e.g. :meth:`sim.core.world.World.collides_many` negated);
            segments with a blocked sample are split.

    Raises ValueError for a malformed path or limits no stretch can meet.
    """
    points = simplify_polyline(waypoints)
    if points.shape[1] != 3:
        raise ValueError(f"min snap: waypoints must be (N, 3), got {points.shape}")
    if len(points) < 2:
        return MinSnapTrajectory(points, np.zeros(1), np.zeros((0, N_COEFF, 3)))
    refinements = 0
    rel = _trapezoid_times(points, cfg.max_speed, cfg.max_accel)
    for round_ in range(cfg.max_refinements + 1):
        traj = _allocate(points, rel, cfg, gravity, max_specific_thrust)
        if cfg.max_deviation <= 0 and is_free is None:
            break
        bad = np.zeros(len(traj.coeff), dtype=bool)
        if cfg.max_deviation > 0:
            bad |= _segment_deviation(traj, cfg.samples_per_segment) > cfg.max_deviation
        if is_free is not None:
            n, s = len(traj.coeff), cfg.samples_per_segment
            t = (
                traj.t_knots[:-1, None] + np.diff(traj.t_knots)[:, None] * (np.arange(s) / s)
            ).ravel()
            free = np.asarray(is_free(traj.derivatives(t, 0)[0]), dtype=bool).reshape(n, s)
            bad |= ~free.all(axis=1)
        if not bad.any() or round_ == cfg.max_refinements:
            break
        mids = 0.5 * (points[:-1] + points[1:])
        out, times = [points[0]], []
        for i in range(len(bad)):
            if bad[i]:  # the halves share the parent's time: a split adds no stop
                out.append(mids[i])
                times.append(0.5 * rel[i])
            out.append(points[i + 1])
            times.append(0.5 * rel[i] if bad[i] else rel[i])
        points, rel = np.array(out), np.array(times)
        refinements += int(bad.sum())
    if cfg.time_scale != 1.0:
        traj = MinSnapTrajectory(
            traj.waypoints,
            traj.t_knots * cfg.time_scale,
            traj.coeff,
            traj.time_factor * cfg.time_scale,
        )
    return MinSnapTrajectory(
        traj.waypoints, traj.t_knots, traj.coeff, traj.time_factor, refinements
    )
