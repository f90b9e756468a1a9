"""Minimum-snap references: waypoints passed, C6 at interior knots, optimal, timed within limits."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from sim.flight.loop import polyline_distance
from sim.quadrotor.min_snap import (
    N_COEFF,
    MinSnapConfig,
    min_snap_through,
    reference_demand,
    solve_spline,
)
from sim.uav.control import Trajectory
from tests.oracles import snap_cost_matrix

G = 9.81
F_MAX = 2.25 * G  # the quadrotor's maximum specific thrust (m/s^2)

#: a lattice-like path: 90 degree corners, a climb, a diagonal
PATH = np.array(
    [
        [0.0, 1.5, 1.5],
        [0.5, 1.5, 1.5],
        [0.5, 2.0, 1.5],
        [1.0, 2.0, 2.0],
        [2.0, 2.0, 2.0],
        [2.0, 1.0, 2.0],
        [3.0, 1.0, 1.5],
    ]
)


@pytest.fixture(scope="module")
def traj():
    return min_snap_through(PATH)


def _one_sided_jumps(sample, knots: np.ndarray, order: int, eps: float = 1e-8) -> np.ndarray:
    """``(len(knots), order + 1)`` |left - right| limit of each derivative at each knot,
    relative to that derivative's largest value at the knots (a continuous function
    moves by ~2 eps times its next derivative; a jump stays)."""
    left = sample(knots - eps, order)
    right = sample(knots + eps, order)
    jumps = []
    for a, b in zip(left, right, strict=True):
        scale = max(1.0, float(np.abs(a).max()), float(np.abs(b).max()))
        jumps.append(np.abs(a - b).max(axis=1) / scale)
    return np.array(jumps).T


def test_every_waypoint_is_passed(traj):
    p = traj.derivatives(traj.t_knots, 0)[0]
    np.testing.assert_allclose(p, traj.waypoints, atol=1e-9)
    # the given waypoints are among the knots (refinement only adds midpoints)
    dist = np.linalg.norm(PATH[:, None] - traj.waypoints[None], axis=2).min(axis=1)
    assert dist.max() < 1e-12


def test_starts_and_ends_at_rest(traj):
    for t in (0.0, traj.duration):
        _, v, a, j = traj.derivatives(np.array([t]), 3)
        assert np.abs(np.r_[v[0], a[0], j[0]]).max() < 1e-9


def test_continuous_through_snap_at_interior_knots(traj):
    interior = traj.t_knots[1:-1]
    jumps = _one_sided_jumps(traj.derivatives, interior, 4)
    assert jumps.max() < 1e-4
    # exactly, from the coefficients: segment i at tau=1 against i+1 at tau=0, up to the 6th
    T = np.diff(traj.t_knots)
    from math import factorial

    for i in range(len(T) - 1):
        for k in range(7):
            end = sum(factorial(j) / factorial(j - k) * traj.coeff[i, j] for j in range(k, N_COEFF))
            start = factorial(k) * traj.coeff[i + 1, k]
            scale = max(1.0, np.abs(end / T[i] ** k).max())
            np.testing.assert_allclose(end / T[i] ** k, start / T[i + 1] ** k, atol=1e-7 * scale)


def test_continuity_check_catches_the_trapezoid_acceleration_jumps():
    trapezoid = Trajectory.through(PATH, 1.0, 2.0)

    def sample(t, order):
        return list(trapezoid.sample_many(t))[: order + 1]

    jumps = _one_sided_jumps(sample, trapezoid.t_knots[1:-1], 2)
    assert jumps[:, 2].max() > 0.5  # the acceleration flips sign at every corner


def _mellinger_qp(points: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The explicit QP: min sum c^T Q c / T^7 s.t. waypoints, rest ends, C1..C4 only.

    Returns (coefficients (n*8, 3), constraint matrix, cost matrix)."""
    from sim.quadrotor.min_snap import _deriv_row

    n = len(T)
    Q = scipy.linalg.block_diag(*[snap_cost_matrix() / t**7 for t in T])
    rows, rhs = [], []
    for i in range(n):
        for tau, w in ((0.0, points[i]), (1.0, points[i + 1])):
            r = np.zeros(8 * n)
            r[8 * i : 8 * i + 8] = _deriv_row(0, tau)
            rows.append(r), rhs.append(w)
    for k in (1, 2, 3):
        for i, tau in ((0, 0.0), (n - 1, 1.0)):
            r = np.zeros(8 * n)
            r[8 * i : 8 * i + 8] = _deriv_row(k, tau) / T[i] ** k
            rows.append(r), rhs.append(np.zeros(3))
    for i in range(n - 1):
        for k in range(1, 5):
            r = np.zeros(8 * n)
            r[8 * i : 8 * i + 8] = _deriv_row(k, 1.0) / T[i] ** k
            r[8 * i + 8 : 8 * i + 16] = -_deriv_row(k, 0.0) / T[i + 1] ** k
            rows.append(r), rhs.append(np.zeros(3))
    A, b = np.array(rows), np.array(rhs)
    kkt = np.block([[2 * Q, A.T], [A, np.zeros((len(A), len(A)))]])
    sol = scipy.linalg.solve(kkt, np.vstack([np.zeros((8 * n, 3)), b]))
    return sol[: 8 * n], A, Q


def test_spline_is_the_minimum_of_mellingers_quadratic_programme():
    T = np.array([1.0, 0.7, 1.3, 0.9, 1.1, 0.8])
    ours = solve_spline(PATH, T).reshape(-1, 3)
    qp, A, Q = _mellinger_qp(PATH, T)
    np.testing.assert_allclose(ours, qp, atol=1e-6 * np.abs(qp).max())
    # and any other feasible spline costs more: move along the constraints' null space
    null = scipy.linalg.null_space(A)
    rng = np.random.default_rng(0)
    cost = np.trace(ours.T @ Q @ ours)
    for _ in range(5):
        other = ours + null @ rng.normal(size=(null.shape[1], 3)) * 0.01
        assert np.allclose(A @ other, A @ ours)
        assert np.trace(other.T @ Q @ other) > cost


def test_time_allocation_keeps_thrust_tilt_and_speed_in_limits(traj):
    cfg = MinSnapConfig()
    need = reference_demand(traj, G, 64)  # denser than the rule's own samples
    assert need["speed"] <= cfg.max_speed * 1.01
    assert need["thrust_max"] <= cfg.thrust_fraction * F_MAX * 1.01
    assert need["thrust_min"] >= cfg.min_thrust * G * 0.99
    assert need["tilt_deg"] <= cfg.max_tilt_deg * 1.01


def test_time_allocation_is_tight_and_its_check_fails_when_squeezed():
    cfg = MinSnapConfig(max_speed=3.0)  # thrust or tilt binds, not speed
    loose = min_snap_through(PATH, cfg)
    tight = min_snap_through(PATH, MinSnapConfig(max_speed=3.0, time_scale=0.9))
    assert tight.duration == pytest.approx(0.9 * loose.duration)
    ok, squeezed = reference_demand(loose, G), reference_demand(tight, G)
    limit_thrust, limit_tilt = cfg.thrust_fraction * F_MAX, cfg.max_tilt_deg
    assert ok["thrust_max"] <= limit_thrust and ok["tilt_deg"] <= limit_tilt
    assert squeezed["thrust_max"] > limit_thrust or squeezed["tilt_deg"] > limit_tilt


def test_refinement_bounds_the_deviation_from_the_polyline():
    cfg = MinSnapConfig(max_deviation=0.02)
    ref = min_snap_through(PATH, cfg)
    t = np.linspace(0, ref.duration, 4000)
    dev = polyline_distance(ref.derivatives(t, 0)[0], PATH)
    assert dev.max() < 0.021
    assert ref.refinements > 0
    plain = min_snap_through(PATH, MinSnapConfig(max_deviation=0.0))
    dev_plain = polyline_distance(
        plain.derivatives(np.linspace(0, plain.duration, 4000), 0)[0], PATH
    )
    assert dev_plain.max() > 0.021  # without it the corners are cut


def test_is_free_callback_splits_blocked_segments():
    # free space: a 15 mm tube around the polyline (the corner cuts leave it)
    def is_free(points):
        return polyline_distance(points, PATH) < 0.015

    plain = min_snap_through(PATH, MinSnapConfig(max_deviation=0.0))
    assert not is_free(plain.derivatives(np.linspace(0, plain.duration, 4000), 0)[0]).all()
    ref = min_snap_through(
        PATH, MinSnapConfig(max_deviation=0.0, max_refinements=8), is_free=is_free
    )
    assert ref.refinements > 0
    # checked at the rule's samples; between them the curve may stray a little more
    p = ref.derivatives(np.linspace(0, ref.duration, 4000), 0)[0]
    assert polyline_distance(p, PATH).max() < 0.016


def test_degenerate_and_bad_inputs():
    still = min_snap_through(np.array([[1.0, 1.0, 1.0]]))
    assert still.duration == 0
    p, v, _ = still.sample_many(np.array([0.0, 1.0]))
    np.testing.assert_allclose(p, 1.0)
    assert not v.any()
    with pytest.raises(ValueError):
        min_snap_through(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="max_speed"):
        MinSnapConfig(max_speed=0)
    with pytest.raises(ValueError, match="no time allocation"):
        min_snap_through(PATH, MinSnapConfig(thrust_fraction=0.2))  # below 1 g: cannot hover
