"""The arm in dynamics: servo known answers, executions among boxes, goldens, determinism."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim.arm.lattice import ArmLattice
from sim.arm.replay import ArmReplayConfig, replay_arm
from sim.arm.scene import arm_scene_from_dict
from sim.arm.servo import ArmTracker
from sim.arm.world import ARM_JOINTS
from sim.core.paths import model_path
from sim.flight.loop import ReplayError
from tests.golden_cases import arm_hand_case

GOLDEN = Path(__file__).resolve().parents[1] / "tests" / "golden" / "replay_arm.npz"
ARM_CASE = arm_hand_case

#: max |q - q_ref| (rad) of a feasible execution (measured ~0.005 rad at 1 rad/s, 4 rad/s^2)
FEASIBLE_TRACKING = 0.02
#: ... and the bound an infeasible one (20 rad/s, 400 rad/s^2: the servos saturate) exceeds
INFEASIBLE_TRACKING = 0.1
#: single-joint step vs the critically damped response, as a fraction of the step:
#: 1.6 % measured at the model's 2 ms step (omega dt = 0.18); 0.16 % at 0.2 ms, so the
#: gap is the integrator's, not the model's
STEP_TOLERANCE = 0.03


def _arm_model(actuator_gravcomp: bool = True) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(model_path("arm3/scene.xml")))
    if not actuator_gravcomp:
        for j in spec.joints:
            j.actgravcomp = False  # gravity compensation as a passive force instead
    return spec.compile()


def _steady_forces(model: mujoco.MjModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(joint actuation after settling at q, gravity torque qfrc_bias at q with zero velocity)."""
    data = mujoco.MjData(model)
    data.qpos[:] = q + 0.03  # start off the command: the servo has to get there
    data.ctrl[:] = q
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    probe = mujoco.MjData(model)
    probe.qpos[:] = data.qpos
    mujoco.mj_forward(model, probe)  # qvel = 0: qfrc_bias is the gravity torque alone
    return data.qfrc_actuator.copy(), probe.qfrc_bias.copy()


def _configs(n: int) -> np.ndarray:
    model = _arm_model()
    rng = np.random.default_rng(7)
    low, high = model.jnt_range[:, 0] * 0.8, model.jnt_range[:, 1] * 0.8
    return rng.uniform(low, high, size=(n, 3))


def test_servo_steady_state_force_equals_gravity_torque():
    model = _arm_model()
    checked = 0
    for q in _configs(5):
        force, gravity = _steady_forces(model, q)
        assert np.all(np.abs(force - gravity) <= 0.01 * np.abs(gravity) + 1e-6), (q, force, gravity)
        checked += np.abs(gravity[1]) > 0.3  # the shoulder carries a real load
    assert checked >= 3


def test_gravity_check_catches_passive_compensation():
    """The sibling: with gravcomp as a passive force the servos carry nothing."""
    model = _arm_model(actuator_gravcomp=False)
    q = _configs(1)[0]
    force, gravity = _steady_forces(model, q)
    assert not np.all(np.abs(force - gravity) <= 0.01 * np.abs(gravity) + 1e-6)


def _yaw_step(kv_scale: float) -> float:
    """Max deviation (fraction of the step) of a 0.05 rad yaw step at qpos0 from
    x(t) = A (1 - (1 + w t) e^{-w t}), w = sqrt(kp / I), I = M[yaw, yaw]."""
    model = _arm_model()
    data = mujoco.MjData(model)
    act = model.actuator("base_yaw").id
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    dof = model.joint("base_yaw").dofadr[0]
    inertia, kp = mass[dof, dof], model.actuator_gainprm[act, 0]
    kv = -model.actuator_biasprm[act, 2]
    # yaw is decoupled from the pitch joints (M[yaw, pitch] = 0), so dampratio 1 means this
    assert kv == pytest.approx(2 * np.sqrt(kp * inertia), rel=1e-9)
    model.actuator_biasprm[act, 2] = -kv * kv_scale
    amplitude, omega = 0.05, np.sqrt(kp / inertia)
    data.ctrl[act] = amplitude
    t, x = [], []
    for _ in range(300):
        mujoco.mj_step(model, data)
        t.append(data.time)
        x.append(data.qpos[model.joint("base_yaw").qposadr[0]])
    t = np.array(t)
    exact = amplitude * (1 - (1 + omega * t) * np.exp(-omega * t))
    return float(np.abs(np.array(x) - exact).max() / amplitude)


def test_single_joint_step_is_critically_damped():
    assert _yaw_step(1.0) < STEP_TOLERANCE


def test_step_check_catches_underdamping():
    assert _yaw_step(0.5) > 5 * STEP_TOLERANCE


# ------------------------------------------------------------------ executions
@pytest.fixture(scope="module")
def case():
    scene, path = ARM_CASE()
    arm = scene.world()
    lattice = ArmLattice(arm, scene.delta, origin=np.array(scene.start_q))
    q_lattice = lattice.path_to_goal(np.array(scene.start_q), np.array(scene.target), scene.sigma)
    return scene, path, arm, q_lattice


def test_lattice_path_among_boxes_replays_clean(case):
    scene, _, arm, q_lattice = case
    assert q_lattice is not None
    report = replay_arm(scene, q_lattice, arm=arm)
    assert report.contacts == ()
    assert report.reached_goal
    assert np.linalg.norm(report.ee[-1] - np.array(scene.target)) <= scene.sigma
    assert report.min_clearance > 0
    assert report.tracking_max < FEASIBLE_TRACKING
    assert report.warnings == {}


def test_path_through_a_box_produces_contacts(case):
    scene, path, arm, _ = case
    straight = np.array([path[0], path[-1]])  # the yaw sweep runs through the box
    report = replay_arm(scene, straight, arm=arm)
    assert report.collided
    assert any("box_0" in (c.geom1, c.geom2) for c in report.contacts)
    assert report.min_clearance < 0
    assert not report.reached_goal  # the box holds the arm back


def test_too_fast_time_scaling_breaks_tracking(case):
    scene, path, arm, _ = case
    fast = replay_arm(
        scene, path, ArmReplayConfig(max_joint_speed=20.0, max_joint_accel=400.0), arm=arm
    )
    slow = replay_arm(scene, path, arm=arm)
    assert slow.tracking_max < FEASIBLE_TRACKING < INFEASIBLE_TRACKING < fast.tracking_max
    assert fast.force_limited_fraction > 0.1 > slow.force_limited_fraction


def test_arm_tracker_reaches_joint_waypoints():
    model = _arm_model()
    data = mujoco.MjData(model)
    q_goal = np.array([0.6, 0.5, -0.8])
    tracker = ArmTracker(model)
    trajectory = tracker.trajectory(np.array([[0.0, 0.0, 0.0], [0.3, 0.2, 0.0], q_goal]))
    dt = model.opt.timestep
    t = np.arange(int((trajectory.duration + 1.5) / dt)) * dt
    _, commands = tracker.commands(trajectory, t)
    joints = [model.joint(n).qposadr[0] for n in ARM_JOINTS]

    def end(offset: float) -> np.ndarray:
        mujoco.mj_resetData(model, data)
        for u in commands:
            data.ctrl[tracker.actuator_ids] = u + offset
            mujoco.mj_step(model, data)
        assert not np.isnan(data.qpos).any()
        return data.qpos[joints].copy()

    np.testing.assert_allclose(end(0.0), q_goal, atol=0.02)
    # sibling: a command law off by 0.05 rad is caught by the same tolerance
    assert np.abs(end(0.05) - q_goal).max() > 0.02
    with pytest.raises(ValueError, match="max_joint_speed"):
        ArmTracker(model, max_joint_speed=-1.0)


def test_velocity_lead_reduces_lag(case):
    scene, path, arm, _ = case
    lead = replay_arm(scene, path, arm=arm)
    lag = replay_arm(scene, path, ArmReplayConfig(velocity_feedforward=False), arm=arm)
    assert lead.tracking_rms < 0.5 * lag.tracking_rms


def test_replay_is_byte_identical(case):
    scene, path, arm, _ = case
    a, b = replay_arm(scene, path, arm=arm), replay_arm(scene, path)
    for name in ("t", "qpos", "qvel", "ctrl", "qfrc", "ee"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes()


def test_replay_matches_golden_trajectory():
    """Regenerate on purpose only: ``python scripts/regen_goldens.py``."""
    golden = np.load(GOLDEN)
    scene = arm_scene_from_dict(json.loads(str(golden["scene_json"])))
    report = replay_arm(scene, golden["path"])
    stride = int(golden["stride"])
    assert len(report.t) == int(golden["n_steps"])
    for name in ("t", "qpos", "qvel", "ctrl"):
        np.testing.assert_allclose(getattr(report, name)[::stride], golden[name], rtol=0, atol=1e-9)


def test_bad_paths_are_refused(case):
    scene, path, arm, _ = case
    with pytest.raises(ReplayError, match="first waypoint"):
        replay_arm(scene, path[1:], arm=arm)
    with pytest.raises(ReplayError, match=r"path\[1\]\[1\]: .* outside the shoulder limit"):
        replay_arm(scene, np.array([path[0], [0.0, 3.0, 0.0]]), arm=arm)
    with pytest.raises(ReplayError, match=r"\(N, 3\)"):
        replay_arm(scene, np.zeros((2, 2)), arm=arm)
    assert ARM_JOINTS[1] == "shoulder"
