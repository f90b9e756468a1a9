"""Known answers for every MJCF model in models/*/scene.xml.

Generic checks run over every scene (compile, step under random controls with no
MuJoCo warning, names); then each model's own physics: UAV free fall and hover,
cart-pole servo and free pole, Cubli momentum transfer, arm servo tracking.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.core.mjutil import warnings_of
from sim.core.paths import model_path, models_dir

SCENES = sorted(p.parent.name for p in models_dir().glob("*/scene.xml"))
G = 9.81


def _load(name: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(model_path(f"{name}/scene.xml")))
    return model, mujoco.MjData(model)


def _step_for(model: mujoco.MjModel, data: mujoco.MjData, seconds: float) -> None:
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)


def test_every_model_has_a_scene() -> None:
    assert {"uav", "arm3", "cartpole", "cubli", "quadrotor"} <= set(SCENES)


# ------------------------------------------------------------------ every scene
@pytest.mark.parametrize("name", SCENES)
def test_model_steps_under_random_controls_without_warnings(name: str) -> None:
    model, data = _load(name)
    rng = np.random.default_rng(0)
    low, high = model.actuator_ctrlrange.T
    assert np.all(model.actuator_ctrllimited), "every actuator needs a ctrlrange"
    steps_per_control = max(1, round(0.02 / model.opt.timestep))
    for step in range(round(1.0 / model.opt.timestep)):
        if step % steps_per_control == 0:
            data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data)
    assert warnings_of(data) == {}
    for field in ("qpos", "qvel", "qacc", "act"):
        assert np.all(np.isfinite(getattr(data, field))), field
    assert data.time == pytest.approx(1.0)


_NAMED = {
    "body": (mujoco.mjtObj.mjOBJ_BODY, "nbody"),
    "joint": (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    "geom": (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"),
    "actuator": (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    "site": (mujoco.mjtObj.mjOBJ_SITE, "nsite"),
    "sensor": (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"),
    "camera": (mujoco.mjtObj.mjOBJ_CAMERA, "ncam"),
    "light": (mujoco.mjtObj.mjOBJ_LIGHT, "nlight"),
    "keyframe": (mujoco.mjtObj.mjOBJ_KEY, "nkey"),
}


@pytest.mark.parametrize("name", SCENES)
def test_every_element_is_named(name: str) -> None:
    model, _ = _load(name)
    unnamed = []
    for kind, (objtype, count) in _NAMED.items():
        first = 1 if kind == "body" else 0  # the world body has no name
        for i in range(first, getattr(model, count)):
            if not mujoco.mj_id2name(model, objtype, i):
                unnamed.append(f"{kind} {i}")
    assert unnamed == []
    assert model.nu > 0 and model.nkey > 0


@pytest.mark.parametrize("name", SCENES)
def test_visual_geoms_never_collide(name: str) -> None:
    model, _ = _load(name)
    visual = model.geom_group == 1
    assert np.all(model.geom_contype[visual] == 0)
    assert np.all(model.geom_conaffinity[visual] == 0)


# ------------------------------------------------------------------ UAV
def test_uav_free_fall_is_half_g_t_squared() -> None:
    model, data = _load("uav")
    mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
    data.ctrl[:] = 0.0
    z0, dt = data.joint("z").qpos[0], model.opt.timestep
    n = round(0.5 / dt)
    for _ in range(n):
        mujoco.mj_step(model, data)
    t, fall = n * dt, z0 - data.joint("z").qpos[0]
    # Semi-implicit Euler: z_n = z0 - g dt^2 n (n + 1) / 2 exactly; it differs from
    # the continuous 1/2 g t^2 by the first-order term 1/2 g t dt.
    assert fall == pytest.approx(G * dt * dt * n * (n + 1) / 2, rel=1e-9)
    assert fall == pytest.approx(0.5 * G * t * t, rel=dt / t + 1e-9)
    assert abs(fall - 0.5 * G * t * t) > 0  # the check above is not vacuous
    assert data.joint("x").qpos[0] == pytest.approx(model.key("hover").qpos[0], abs=1e-12)


def test_uav_hover_force_is_m_g() -> None:
    model, _ = _load("uav")
    mass = float(model.body("uav").mass[0])
    assert mass == pytest.approx(0.5)
    hover = model.key("hover")
    fz = model.actuator("fz")
    assert model.actuator_gear[fz.id][0] == 1.0
    assert hover.ctrl[fz.id] == pytest.approx(mass * -model.opt.gravity[2], rel=1e-12)
    assert hover.ctrl[model.actuator("fx").id] == 0 and hover.ctrl[model.actuator("fy").id] == 0


def test_uav_hover_keyframe_holds_position() -> None:
    model, data = _load("uav")
    key = model.key("hover")
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    worst = 0.0
    for _ in range(round(5.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        worst = max(worst, float(np.max(np.abs(data.qpos - key.qpos))))
    assert worst < 1e-3
    assert warnings_of(data) == {}


# ------------------------------------------------------------------ cart-pole
def test_cartpole_velocity_servo_reaches_commanded_velocity() -> None:
    model, data = _load("cartpole")
    # A damped hinge lets the hanging pole settle, so the steady state is exact.
    model.dof_damping[model.joint("hinge").dofadr[0]] = 0.5
    data.joint("hinge").qpos[0] = math.pi
    for command, seconds in ((0.7, 4.0), (-1.0, 5.0)):  # stays clear of the stops at +-5 m
        data.ctrl[model.actuator("drive").id] = command
        _step_for(model, data, seconds)
        assert data.joint("slider").qvel[0] == pytest.approx(command, abs=1e-4)
    assert model.actuator("drive").ctrlrange.tolist() == [-1.0, 1.0]


def test_cartpole_pole_is_free_and_falls_from_a_small_tilt() -> None:
    model, data = _load("cartpole")
    hinge = model.joint("hinge")
    assert not model.jnt_limited[hinge.id]
    assert model.dof_damping[hinge.dofadr[0]] == 0 and model.dof_frictionloss[hinge.dofadr[0]] == 0
    mujoco.mj_resetDataKeyframe(model, data, model.key("upright").id)
    data.joint("hinge").qpos[0] = 0.05
    _step_for(model, data, 2.0)
    assert abs(data.joint("hinge").qpos[0]) > math.radians(24)


def test_cartpole_upright_without_tilt_stays_upright() -> None:
    model, data = _load("cartpole")
    mujoco.mj_resetDataKeyframe(model, data, model.key("upright").id)
    _step_for(model, data, 2.0)
    assert abs(data.joint("hinge").qpos[0]) < 1e-9


def test_cartpole_two_actions_can_balance() -> None:
    """A bang-bang rule on (x, v, theta, omega) at 50 Hz keeps the pole up for 10 s."""
    model, data = _load("cartpole")
    mujoco.mj_resetDataKeyframe(model, data, model.key("upright").id)
    data.joint("hinge").qpos[0] = 0.05
    substeps = round(0.02 / model.opt.timestep)
    gains = np.array([0.1, 0.3, 10.0, 2.0])
    for _ in range(500):
        state = np.array([*data.qpos, *data.qvel])[[0, 2, 1, 3]]  # x, v, theta, omega
        data.ctrl[0] = 1.0 if gains @ state > 0 else -1.0
        for _ in range(substeps):
            mujoco.mj_step(model, data)
        assert abs(data.joint("hinge").qpos[0]) < math.radians(24)
        assert abs(data.joint("slider").qpos[0]) < 4.8


def test_cartpole_rail_covers_the_task_range() -> None:
    model, _ = _load("cartpole")
    low, high = model.joint("slider").range
    assert low <= -4.8 and high >= 4.8
    assert model.body("pole").mass[0] == pytest.approx(0.1)
    assert model.body("cart").mass[0] == pytest.approx(1.0)


# ------------------------------------------------------------------ Cubli
def _cubli_numbers(model: mujoco.MjModel) -> dict[str, float]:
    """The momentum arithmetic of models/cubli/cubli.xml, from the compiled model."""
    cube, wheel = model.body("cube"), model.body("wheel")
    # Both centres of mass at the cube's centre: the parallel-axis shift is e / sqrt 2.
    assert np.allclose(cube.ipos, 0) and np.allclose(wheel.pos, 0) and np.allclose(wheel.ipos, 0)
    edge = 2 * float(model.geom("cube_collision").size[0])
    mass = float(cube.mass[0] + wheel.mass[0])
    i_w = float(wheel.inertia[0])
    i_edge = float(cube.inertia[0]) + i_w + mass * edge**2 / 2
    omega_max = float(model.actuator("wheel_speed").ctrlrange[1])
    e_lift = mass * G * (math.sqrt(2) - 1) * edge / 2
    return {
        "edge": edge,
        "mass": mass,
        "i_w": i_w,
        "i_edge": i_edge,
        "omega_max": omega_max,
        "e_lift": e_lift,
        "omega_crit": math.sqrt(2 * i_edge * e_lift) / i_w,
    }


def _kinetic_after_brake(n: dict[str, float], omega: float) -> float:
    return (n["i_w"] * omega) ** 2 / (2 * n["i_edge"])


def test_cubli_momentum_arithmetic_holds() -> None:
    model, _ = _load("cubli")
    n = _cubli_numbers(model)
    assert n["edge"] == pytest.approx(0.15) and n["mass"] == pytest.approx(1.3)
    assert n["i_edge"] == pytest.approx(1.8915e-2, rel=1e-4)
    assert n["e_lift"] == pytest.approx(0.3962, rel=1e-3)
    assert n["omega_crit"] == pytest.approx(226.7, abs=0.1)
    assert _kinetic_after_brake(n, n["omega_max"]) >= 2 * n["e_lift"]
    assert _kinetic_after_brake(n, n["omega_max"] / 2) < n["e_lift"]


def _brake_from(omega: float) -> tuple[mujoco.MjModel, mujoco.MjData, float]:
    """Cube settled on a face, wheel at ``omega`` (rad/s), brake on for 2 s.

    Returns the model, the data and the cube's rotation about x (rad).
    """
    model, data = _load("cubli")
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    _step_for(model, data, 0.3)
    start = data.body("cube").xquat.copy()
    data.joint("wheel").qvel[0] = omega
    data.ctrl[model.actuator("wheel_speed").id] = 0.0
    data.ctrl[model.actuator("brake").id] = 1.0
    _step_for(model, data, 2.0)
    turn = np.zeros(3)
    mujoco.mju_subQuat(turn, data.body("cube").xquat, start)
    return model, data, turn


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_cubli_braking_at_top_speed_tips_onto_the_next_face(sign: float) -> None:
    model, _ = _load("cubli")
    n = _cubli_numbers(model)
    model, data, turn = _brake_from(sign * n["omega_max"])
    assert abs(turn[0]) > math.radians(80)
    assert abs(turn[0]) == pytest.approx(math.pi / 2, abs=math.radians(2))  # resting on a face
    assert np.allclose(turn[1:], 0, atol=1e-3)
    pos = data.body("cube").xpos
    assert -sign * pos[1] == pytest.approx(n["edge"], abs=0.01)  # -omega rolls towards +y
    assert pos[2] == pytest.approx(n["edge"] / 2, abs=1e-3)
    assert np.linalg.norm(data.joint("cube_free").qvel) < 1e-3  # came to rest
    assert warnings_of(data) == {}


def test_cubli_slow_wheel_does_not_tip() -> None:
    model, _ = _load("cubli")
    n = _cubli_numbers(model)
    _, data, turn = _brake_from(-0.5 * n["omega_max"])
    assert abs(turn[0]) < math.radians(1)
    assert abs(data.body("cube").xpos[1]) < 5e-3


def test_cubli_spin_up_reaches_top_speed_without_tipping() -> None:
    model, data = _load("cubli")
    mujoco.mj_resetDataKeyframe(model, data, model.key("rest").id)
    omega_max = float(model.actuator("wheel_speed").ctrlrange[1])
    data.ctrl[model.actuator("wheel_speed").id] = -omega_max
    _step_for(model, data, 2.0)
    assert data.joint("wheel").qvel[0] == pytest.approx(-omega_max, rel=0.01)
    assert np.allclose(data.body("cube").xquat, [1, 0, 0, 0], atol=1e-3)
    key = model.key("spinning")
    assert key.qvel[model.joint("wheel").dofadr[0]] == -omega_max


# ------------------------------------------------------------------ arm
def test_arm3_position_servos_track_commands() -> None:
    model, data = _load("arm3")
    for i in range(model.nu):
        joint = model.actuator_trnid[i, 0]
        assert np.allclose(model.actuator_ctrlrange[i], model.jnt_range[joint])
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    _step_for(model, data, 1.0)
    assert np.allclose(data.qpos, model.key("home").qpos, atol=1e-6)  # gravity compensated
    target = np.array([1.0, -0.5, 2.0])
    data.ctrl[:] = target
    _step_for(model, data, 2.0)
    assert np.allclose(data.qpos, target, atol=1e-4)
