"""sim.sensing.wind and latency: known answers, each with a sibling that catches a wrong one.

* a constant wind force on a free point mass moves it by ``F t^2 / 2m`` (plus the
  semi-implicit Euler term ``F t dt / 2m``, exactly), and a wrong force or mass misses;
* the drag model ``F = k (w - v)`` drives a free mass to ``v(t) = w (1 - exp(-k t / m))``;
* the gust process has its stationary std and its one-interval correlation;
* one interval of latency shifts the vehicle's response by exactly one interval.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.clutter.config import ClutterConfig
from sim.clutter.task import ClutterTask
from sim.core.paths import model_path
from sim.core.scene import Scene
from sim.sensing.latency import ActuationDelay
from sim.sensing.wind import WindProcess, set_drag, wind_wrench

T, DT = 1.0, 0.002


def _free_mass(mass_factor: float = 1.0) -> tuple[mujoco.MjModel, mujoco.MjData, int]:
    """The point mass of the clutter scene with no actuation and no gravity."""
    model = mujoco.MjModel.from_xml_path(str(model_path("clutter/point_scene.xml")))
    model.opt.gravity[:] = 0.0
    body = model.body("uav").id
    model.body_mass[body] *= mass_factor
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)  # else MuJoCo's derived mass constants keep the old mass
    return model, data, body


def _fly(model, data, body, wrench: np.ndarray, seconds: float) -> None:
    data.xfrc_applied[body] = wrench
    mujoco.mj_step(model, data, nstep=round(seconds / model.opt.timestep))


def _predicted(force: float, mass: float) -> float:
    a = force / mass
    return 0.5 * a * T**2 + 0.5 * a * T * DT  # the Euler term is exact for constant force


def test_a_known_wind_force_moves_a_free_mass_by_f_t2_over_2m():
    model, data, body = _free_mass()
    k, w = 0.5, np.array([4.0, 0.0, 0.0])
    _fly(model, data, body, wind_wrench(w, k), T)
    force, mass = k * w[0], float(model.body_mass[body])
    assert mass == 0.5
    assert data.qpos[0] == pytest.approx(_predicted(force, mass), abs=1e-9)
    assert data.qpos[0] == pytest.approx(force * T**2 / (2 * mass), rel=0.003)
    assert abs(data.qpos[1]) < 1e-12 and abs(data.qpos[2]) < 1e-12


@pytest.mark.parametrize(("k", "mass_factor"), [(1.0, 1.0), (0.5, 1.2)])
def test_a_wrong_force_or_mass_is_caught_by_the_same_check(k, mass_factor):
    """Sibling: the drag coefficient doubled, or the mass 20 % off, misses the prediction
    made for k = 0.5 N s/m and m = 0.5 kg by far more than the check's tolerance."""
    model, data, body = _free_mass(mass_factor)
    _fly(model, data, body, wind_wrench(np.array([4.0, 0.0, 0.0]), k), T)
    assert abs(data.qpos[0] - _predicted(0.5 * 4.0, 0.5)) > 0.1


def test_linear_drag_drives_a_free_mass_to_the_wind_speed():
    model, data, body = _free_mass()
    k, w = 0.5, np.array([2.0, -1.0, 0.0])
    set_drag(model, np.arange(3), k)
    _fly(model, data, body, wind_wrench(w, k), T)
    expected = w * (1.0 - math.exp(-k * T / 0.5))
    np.testing.assert_allclose(data.qvel[:3], expected, rtol=0.005)
    # sibling: without the damping half, the mass keeps accelerating past that speed
    model2, data2, body2 = _free_mass()
    _fly(model2, data2, body2, wind_wrench(w, k), T)
    assert abs(data2.qvel[0] - expected[0]) > 0.5


def test_gusts_have_their_stationary_std_and_correlation():
    process = WindProcess(2.0, 0.1)
    rng = np.random.default_rng(0)
    process.reset(rng)
    steady = process.steady.copy()
    assert np.linalg.norm(steady) == pytest.approx(1.0) and steady[2] == 0.0
    gusts = np.empty((20000, 3))
    for i in range(len(gusts)):
        gusts[i] = process.gust
        process.advance(rng)
    np.testing.assert_allclose(gusts.std(axis=0), [2.0, 2.0, 1.0], rtol=0.1)
    lag1 = np.corrcoef(gusts[:-1, 0], gusts[1:, 0])[0, 1]
    assert lag1 == pytest.approx(math.exp(-0.1), abs=0.02)
    np.testing.assert_array_equal(process.steady, steady)  # the steady part stays


def test_still_air_draws_nothing_and_blows_nothing():
    process = WindProcess(0.0, 0.1)
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    process.reset(rng)
    process.advance(rng)
    assert rng.bit_generator.state == before
    np.testing.assert_array_equal(process.velocity, 0.0)


def test_bad_wind_and_latency_name_their_field():
    with pytest.raises(ValueError, match="wind"):
        WindProcess(-1.0, 0.1)
    with pytest.raises(ValueError, match="latency"):
        ActuationDelay(2)


# --- latency -------------------------------------------------------------------------
SCENE = Scene((6.0, 6.0, 2.0), 0.25, (0.25, 3.0, 1.0), (5.5, 3.0, 1.0))
ACTIONS = [4, 4, 2, 4, 0, 4, 4, 3, 4, 1, 4, 4]


def _positions(latency: int, vehicle: str = "point") -> np.ndarray:
    task = ClutterTask(ClutterConfig(density="none", latency=latency, vehicle=vehicle))
    task.reset_to(SCENE, np.random.default_rng(0))
    out = [task.position]
    for a in ACTIONS:
        task.step(a)
        out.append(task.position)
    return np.array(out)


@pytest.mark.parametrize("vehicle", ["point", "quadrotor"])
def test_one_interval_of_latency_shifts_the_response_by_one_interval(vehicle):
    now, late = _positions(0, vehicle), _positions(1, vehicle)
    # the first delayed interval flies the start setpoint: the vehicle holds still
    np.testing.assert_allclose(late[1], late[0], atol=1e-9)
    np.testing.assert_allclose(late[1:], now[:-1], atol=1e-9)


def test_the_latency_check_catches_a_response_without_delay():
    """Sibling: the undelayed response does not pass the shifted comparison."""
    now = _positions(0)
    assert np.abs(now[1:] - now[:-1]).max() > 0.05
