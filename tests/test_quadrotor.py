"""The quadrotor's known answers: hover, rotor signs, lag, collision size, mixer, SE(3) control.

Every check has a sibling that feeds it a broken model or controller and shows the
check fails (flipped yaw gears, an off-by-0.2 % hover thrust, a naive clipping
mixer, a controller without thrust headroom, an under-damped position loop).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.core.mjutil import warnings_of
from sim.quadrotor.model import (
    ROTORS,
    Mixer,
    QuadrotorModelConfig,
    QuadrotorParams,
    compile_quadrotor,
    quadrotor_spec,
)
from sim.quadrotor.se3 import Se3Controller, Se3Gains, tilt_deg
from tests.oracles import se3_thrusts, se3_wrench

G = 9.81
MASS = 0.027


@pytest.fixture(scope="module")
def quad():
    model = compile_quadrotor()
    return model, QuadrotorParams.of(model)


def _with_gears(signs: tuple[float, ...]) -> mujoco.MjModel:
    spec = quadrotor_spec()
    for name, sign in zip(ROTORS, signs, strict=True):
        gear = list(spec.actuator(name).gear)
        gear[5] = sign * abs(gear[5])
        spec.actuator(name).gear = gear
    return spec.compile()


def _hover_drift(model: mujoco.MjModel, seconds: float = 5.0) -> float:
    data = mujoco.MjData(model)
    key = model.key("hover")
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    worst = 0.0
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
        worst = max(worst, float(np.max(np.abs(data.qpos[:3] - key.qpos[:3]))))
    assert warnings_of(data) == {}
    return worst


# ------------------------------------------------------------------ the model
def test_model_has_the_published_figures(quad):
    _, p = quad
    assert p.mass == pytest.approx(MASS, rel=1e-12)
    np.testing.assert_allclose(p.inertia, [1.4e-5, 1.4e-5, 2.17e-5], rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p.rotor_xy, axis=1), 0.0397, rtol=1e-4)
    np.testing.assert_allclose(np.abs(p.yaw_coeff), 7.94e-12 / 3.16e-10, rtol=1e-4)
    assert p.thrust_to_weight == pytest.approx(2.25, rel=1e-3)


def test_hover_keyframe_is_m_g_over_4_and_holds(quad):
    model, _ = quad
    ctrl = model.key("hover").ctrl
    np.testing.assert_allclose(ctrl, MASS * G / 4, rtol=1e-3)
    assert _hover_drift(model) < 1e-3


def test_hover_check_fails_for_a_thrust_0_2_percent_off():
    spec = quadrotor_spec()
    spec.keys[0].ctrl = [MASS * G / 4 * 1.002] * 4
    model = spec.compile()
    assert not np.allclose(model.key("hover").ctrl, MASS * G / 4, rtol=1e-3)
    assert _hover_drift(model) > 1e-3  # 0.5 * 0.002 g * (5 s)^2 = 0.25 m


def test_hover_holds_with_motor_lag():
    model = compile_quadrotor(QuadrotorModelConfig(motor_tau=0.02))
    np.testing.assert_allclose(model.key("hover").act, MASS * G / 4, rtol=1e-3)
    assert _hover_drift(model) < 1e-3


def test_motor_lag_is_first_order_with_the_configured_time_constant():
    tau = 0.02
    model = compile_quadrotor(QuadrotorModelConfig(motor_tau=tau))
    assert QuadrotorParams.of(model).motor_tau == tau
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
    hover, target = float(data.act[0]), 0.12
    data.ctrl[:] = target
    n = round(tau / model.opt.timestep)
    for _ in range(n):
        mujoco.mj_step(model, data)
    expected = target + (hover - target) * math.exp(-n * model.opt.timestep / tau)
    assert data.act[0] == pytest.approx(expected, rel=1e-9)
    assert abs(data.act[0] - target) > 0.3 * (target - hover)  # a lag, not a jump
    with pytest.raises(ValueError, match="motor_tau"):
        QuadrotorModelConfig(motor_tau=-0.01)


def test_collision_sphere_covers_arms_and_props(quad):
    model, p = quad
    body = model.body("quadrotor").id
    visual = np.flatnonzero((model.geom_bodyid == body) & (model.geom_group == 1))
    assert len(visual) >= 12  # hub, nose, 4 arms, 4 motors, 4 props
    reach = np.linalg.norm(model.geom_pos[visual], axis=1) + model.geom_rbound[visual]
    assert reach.max() <= p.radius
    # a 0.06 m sphere would leave the prop tips (0.0397 + 0.0231 m) outside
    assert reach.max() > 0.06
    assert model.geom_contype[model.geom("quad_collision").id] == 1


# ------------------------------------------------------------------ rotor signs
def _yaw_response(model: mujoco.MjModel, seconds: float = 0.2) -> np.ndarray:
    """Body rates (rad/s) after more thrust on the rotor1/rotor3 diagonal."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
    hover = model.key("hover").ctrl
    data.ctrl[:] = hover * np.array([1.1, 0.9, 1.1, 0.9])
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return data.qvel[3:6].copy()


def test_yaw_sign_follows_the_rotor_spin(quad):
    # rotors 1 and 3 spin counter-clockwise seen from above: more thrust on them
    # means more reaction torque about -z, so the body yaws clockwise (rate < 0)
    w = _yaw_response(quad[0])
    assert w[2] < -0.5
    assert np.abs(w[:2]).max() < 1e-9 * abs(w[2])


@pytest.mark.parametrize(
    "signs, wrong",
    [((1, -1, 1, -1), "flipped: yaws the other way"), ((-1, -1, 1, 1), "adjacent pairs: no yaw")],
)
def test_yaw_sign_check_fails_for_wrong_gears(signs, wrong):
    w = _yaw_response(_with_gears(signs))
    assert not w[2] < -0.5, wrong


def _hover_torque(model: mujoco.MjModel) -> np.ndarray:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
    mujoco.mj_forward(model, data)
    return data.qfrc_actuator.copy()


def test_reaction_torques_cancel_at_hover(quad):
    qfrc = _hover_torque(quad[0])
    assert qfrc[:3] == pytest.approx([0, 0, MASS * G], abs=1e-6)
    assert np.abs(qfrc[3:]).max() < 1e-12


def test_reaction_torque_check_fails_when_all_rotors_spin_one_way():
    qfrc = _hover_torque(_with_gears((1, 1, 1, 1)))
    assert abs(qfrc[5]) > 1e-3  # 4 * 0.025 * m g / 4 = 6.7e-3 N m


# ------------------------------------------------------------------ mixer
def test_mixer_reproduces_feasible_wrenches_exactly(quad):
    _, p = quad
    mixer = Mixer(p)
    rng = np.random.default_rng(0)
    for _ in range(100):
        thrusts = rng.uniform(0.02, 0.12, 4)
        f, *moment = mixer.wrench(thrusts)
        out, saturated = mixer.mix(f, np.array(moment))
        np.testing.assert_allclose(out, thrusts, atol=1e-12)
        assert not saturated


def test_mixer_keeps_collective_thrust_first_where_naive_clipping_loses_it(quad):
    _, p = quad
    mixer = Mixer(p)
    f, moment = 0.5, np.array([4e-3, -2e-3, 1e-3])  # far more moment than the rotors have
    out, saturated = mixer.mix(f, moment)
    assert saturated
    assert out.sum() == pytest.approx(f, rel=1e-12)
    assert np.all((out >= p.thrust_min) & (out <= p.thrust_max))
    achieved = mixer.wrench(out)[1:3]
    cos = achieved @ moment[:2] / (np.linalg.norm(achieved) * np.linalg.norm(moment[:2]))
    assert cos == pytest.approx(1.0, abs=1e-9)  # roll/pitch keep their direction
    naive = np.clip(mixer.inverse @ np.r_[f, moment], p.thrust_min, p.thrust_max)
    assert abs(naive.sum() - f) > 0.01


# ------------------------------------------------------------------ SE(3) control
def test_compiled_controller_matches_the_numpy_law(quad):
    _, p = quad
    ctl = Se3Controller(p)
    rng = np.random.default_rng(1)
    for _ in range(300):
        qpos, qvel = rng.normal(size=7), rng.normal(size=6) * 3
        qpos[3:] /= np.linalg.norm(qpos[3:])
        ref = rng.normal(size=(3, 3)) * [[0.3], [1.0], [3.0]]
        jerk = rng.normal(size=3) * 10
        slow, sat_slow = se3_thrusts(ctl, *ref, qpos[:3], qpos[3:], qvel[:3], qvel[3:], jerk)
        slow = slow.copy()
        fast, sat_fast = ctl.step(*ref, qpos, qvel, jerk)
        np.testing.assert_allclose(fast, slow, atol=1e-15)
        assert sat_fast == sat_slow


def test_jerk_feedforward_commands_the_turn_rate_of_b3d(quad):
    # hovering level, a reference jerk j along +y tilts b3d towards +y at |j| / g rad/s:
    # w_d = b3d x j / g = (-j / g, 0, 0), so the feed-forward asks a roll moment
    # J kW j / g about -x; with no jerk the same state asks none
    _, p = quad
    ctl = Se3Controller(p)
    hover = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    zero = np.zeros(3)
    _, still = se3_wrench(ctl, zero, zero, zero, zero, hover[3:], zero, zero)
    _, turning = se3_wrench(
        ctl, zero, zero, zero, zero, hover[3:], zero, zero, np.array([0, 2.0, 0])
    )
    assert np.abs(still).max() < 1e-15
    expected = -p.inertia[0] * ctl.gains.kW * 2.0 / p.gravity
    assert turning[0] == pytest.approx(expected, rel=1e-9)
    assert abs(turning[1]) < 1e-15 and abs(turning[2]) < 1e-15


def _fly(model, ctl, qpos0, ref, seconds):
    """Hold ``ref`` from ``qpos0``: returns rows (t, tilt deg, position error (3,))."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
    data.qpos[:] = qpos0
    zero = np.zeros(3)
    rows = []
    for _ in range(round(seconds / model.opt.timestep)):
        data.ctrl[:], _ = ctl.step(ref, zero, zero, data.qpos, data.qvel)
        mujoco.mj_step(model, data)
        rows.append((data.time, tilt_deg(data.qpos[3:7]), *(data.qpos[:3] - ref)))
    assert warnings_of(data) == {}
    return np.array(rows)


def _upside_down(model, degrees, axis):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    half = math.radians(degrees) / 2
    qpos = model.key("hover").qpos.copy()
    qpos[3:7] = [math.cos(half), *(math.sin(half) * axis)]
    return qpos


#: Recovery (Lee et al.'s near-upside-down case): level (< 5 deg) within 0.6 s,
#: back within 1 cm of the hover point and 1 deg of level after 4 s.
@pytest.mark.parametrize("degrees, axis", [(175, (1, 0, 0)), (178, (0.6, 0.8, 0))])
def test_recovers_from_near_upside_down(quad, degrees, axis):
    model, p = quad
    qpos0 = _upside_down(model, degrees, axis)
    rows = _fly(model, Se3Controller(p), qpos0, qpos0[:3].copy(), 4.0)
    assert rows[0, 1] > 170
    assert rows[np.argmax(rows[:, 1] < 5), 0] < 0.6
    assert rows[-1, 1] < 1.0
    assert np.abs(rows[-1, 2:]).max() < 0.01


def test_recovery_check_fails_without_thrust_headroom(quad):
    # collective thrust first and no headroom: after the flip the vehicle asks for
    # full thrust to stop its fall, the mixer gives up the moments, and it tumbles
    model, p = quad
    qpos0 = _upside_down(model, 178, (0.6, 0.8, 0))
    rows = _fly(model, Se3Controller(p, Se3Gains(max_collective=1.0)), qpos0, qpos0[:3], 4.0)
    assert np.abs(rows[-1, 2:]).max() > 0.01


def _step_response(model, p, gains):
    qpos0 = model.key("hover").qpos.copy()
    ref = qpos0[:3] + [1.0, 0.0, 0.0]
    rows = _fly(model, Se3Controller(p, gains), qpos0, ref, 3.0)
    err = rows[:, 2]
    late = np.flatnonzero(np.abs(err) > 0.02)
    return float(err.max()), float(rows[late[-1], 0]) if len(late) else 0.0


#: A 1 m step in x: overshoot below 1 cm, within 2 cm from 1.2 s on.
def test_position_step_settles_with_small_overshoot(quad):
    model, p = quad
    overshoot, settle = _step_response(model, p, Se3Gains())
    assert overshoot < 0.01
    assert settle < 1.2


def test_step_check_fails_for_an_underdamped_loop(quad):
    model, p = quad
    overshoot, _ = _step_response(model, p, Se3Gains(kv=2.0))
    assert overshoot > 0.01
