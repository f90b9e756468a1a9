"""Trajectory time parametrisation and the UAV position PD (the arm's tracker: test_arm_replay)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.core.paths import model_path
from sim.uav.control import (
    Trajectory,
    UavControlConfig,
    UavController,
    simplify_polyline,
)


def test_simplify_polyline_merges_collinear_and_repeated_points():
    pts = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.2, 0.1, 0], [0, 0, 0]])
    out = simplify_polyline(pts)
    np.testing.assert_array_equal(out, [[0, 0, 0], [0.2, 0, 0], [0.2, 0.1, 0], [0, 0, 0]])


def test_trapezoid_duration_matches_the_formula():
    # 2 m at v=1, a=2: accelerate 0.5 s over 0.25 m, cruise 1.5 m in 1.5 s, decelerate 0.5 s
    traj = Trajectory.through(np.array([[0, 0, 0], [2.0, 0, 0]]), 1.0, 2.0)
    assert traj.duration == pytest.approx(2.5)
    # triangle: 0.1 m at a=2 peaks at sqrt(0.2) m/s after sqrt(0.05) s
    short = Trajectory.through(np.array([[0, 0, 0], [0, 0.1, 0]]), 1.0, 2.0)
    assert short.duration == pytest.approx(2 * math.sqrt(0.05))


def test_reference_respects_limits_and_stops_at_every_corner():
    pts = np.array([[0, 0, 0], [1.0, 0, 0], [1.0, 0.05, 0], [1.0, 0.05, 1.0]])
    traj = Trajectory.through(pts, 0.8, 3.0)
    t = np.linspace(-0.1, traj.duration + 0.1, 4001)
    p, v, a = traj.sample_many(t)
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() <= 0.8 + 1e-12
    assert np.linalg.norm(a, axis=1).max() <= 3.0 + 1e-12
    np.testing.assert_allclose(p[0], pts[0])
    np.testing.assert_allclose(p[-1], pts[-1])
    for k, tk in enumerate(traj.t_knots):
        pk, vk, _ = traj.sample(tk)
        np.testing.assert_allclose(pk, pts[k], atol=1e-12)
        assert np.linalg.norm(vk) < 1e-9
    # the velocity integrates to the position (consistent profile)
    dt = t[1] - t[0]
    np.testing.assert_allclose(p[1:] - p[:-1], (v[1:] + v[:-1]) / 2 * dt, atol=1e-5)


def _uav():
    model = mujoco.MjModel.from_xml_path(str(model_path("uav/scene.xml")))
    return model, mujoco.MjData(model)


def test_hover_force_is_m_g_and_holds_position():
    model, data = _uav()
    ctl = UavController(
        model, Trajectory.through(np.array([[1.0, 1.0, 1.0]]), 1, 1), UavControlConfig()
    )
    data.qpos[:] = (1.0, 1.0, 1.0)
    f = ctl.force(0.0, data.qpos.copy(), data.qvel.copy())
    np.testing.assert_allclose(f, [0, 0, 0.5 * 9.81], atol=1e-12)  # the hover keyframe's 4.905 N
    for _ in range(1000):
        data.ctrl[:] = ctl.force(data.time, data.qpos.copy(), data.qvel.copy())
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qpos, [1, 1, 1], atol=1e-6)


def test_forces_are_clipped_to_the_actuator_range():
    model, _ = _uav()
    ctl = UavController(model, Trajectory.through(np.zeros((1, 3)), 1, 1), UavControlConfig())
    f = ctl.force(0.0, np.array([5.0, -5.0, 5.0]), np.zeros(3))
    assert np.all(np.abs(f) <= 10.0 + 1e-12)
    assert f[0] < 0 and f[1] > 0


def test_speed_limit_bounds_recovery_from_a_large_error():
    model, data = _uav()
    cfg = UavControlConfig(speed_limit=0.5)
    ctl = UavController(model, Trajectory.through(np.array([[2.0, 0, 1.0]]), 1, 1), cfg)
    data.qpos[:] = (0.0, 0.0, 1.0)
    peak = 0.0
    for _ in range(3000):
        data.ctrl[:] = ctl.force(data.time, data.qpos.copy(), data.qvel.copy())
        mujoco.mj_step(model, data)
        peak = max(peak, float(np.linalg.norm(data.qvel)))
    assert peak < 0.5 * 1.05
    np.testing.assert_allclose(data.qpos, [2.0, 0, 1.0], atol=1e-3)


def test_hold_forces_is_the_same_law_as_force_from_reference():
    # the float fast path of a held target (UavGrid's dynamic step) against the NumPy law
    model, _ = _uav()
    target = np.array([1.2, 0.7, 1.9])
    ctl = UavController(
        model, Trajectory.through(target[None], 1, 1), UavControlConfig(speed_limit=0.8)
    )
    rng = np.random.default_rng(0)
    zero = np.zeros(3)
    limited = 0
    for _ in range(500):
        pos, vel = target + rng.normal(0, 0.1, 3), rng.normal(0, 1.5, 3)
        fast = ctl.hold_forces(tuple(target), pos, vel)
        np.testing.assert_allclose(
            fast, ctl.force_from_reference(target, zero, zero, pos, vel), rtol=0, atol=1e-12
        )
        limited += float(np.linalg.norm(ctl._ratio * (target - pos))) > 0.8
    assert 50 < limited < 450  # both branches of the speed limit were exercised
    # sibling: a law with another gain is told apart by the same comparison
    other = UavController(
        model, Trajectory.through(target[None], 1, 1), UavControlConfig(kd=5.0, speed_limit=0.8)
    )
    pos, vel = np.array([1.0, 0.6, 1.8]), np.array([0.1, 0.0, -0.1])
    assert np.abs(np.subtract(other.hold_forces(tuple(target), pos, vel),
                              ctl.force_from_reference(target, zero, zero, pos, vel))).max() > 1e-3  # fmt: skip


def test_bad_gains_are_refused():
    with pytest.raises(ValueError, match="kp"):
        UavControlConfig(kp=0.0)
