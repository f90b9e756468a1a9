"""UavGrid(mode="dynamic", vehicle="quadrotor"): moves flown with rotor thrusts, contacts refused."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from sim.core.scene import Cylinder, Scene

LAM = 3.0
R = 0.065  # the quadrotor's collision radius


def _scene(start=(0.0, 1.5, 1.5), goal=(3.0, 1.5, 1.5)) -> Scene:
    cylinders = (Cylinder((0.5, 1.5, 1.5), 0.3, LAM), Cylinder((2.5, 0.5, 1.5), 0.3, LAM))
    return Scene((LAM,) * 3, 0.5, start, goal, cylinders, R)


def _env(**kwargs):
    return gym.make(
        "mjpath/UavGrid-D4-v0", mode="dynamic", vehicle="quadrotor", robot_radius=R, **kwargs
    ).unwrapped


def test_move_into_a_cylinder_is_a_real_contact_and_puts_the_vehicle_back():
    env = _env()
    obs, _ = env.reset(seed=0, options={"scene": _scene()})
    before = obs[:3].copy()
    obs, reward, *_, info = env.step(4)  # forward: the cylinder's face is 0.2 m ahead
    assert info["collision"] and info["collisions"] == 1
    np.testing.assert_array_equal(obs[:3], before)
    np.testing.assert_allclose(info["position"], before, atol=1e-9)
    assert reward == pytest.approx(-1 - math.dist(before, (3.0, 1.5, 1.5)) / 10)


def test_free_moves_arrive_at_the_waypoint_and_the_goal_terminates():
    env = _env()
    env.reset(seed=0, options={"scene": _scene(start=(2.0, 2.0, 1.0), goal=(3.0, 2.0, 1.0))})
    _, _, terminated, _, info = env.step(4)
    assert not info["collision"] and not terminated
    assert np.linalg.norm(info["position"] - (2.5, 2.0, 1.0)) < 0.01
    _, reward, terminated, _, info = env.step(4)
    assert terminated and reward == 10.0
    assert np.linalg.norm(info["position"] - (3.0, 2.0, 1.0)) < 0.01


def test_quadrotor_vehicle_needs_dynamic_mode_and_a_known_name():
    with pytest.raises(ValueError, match="dynamic"):
        gym.make("mjpath/UavGrid-D4-v0", vehicle="quadrotor")
    with pytest.raises(ValueError, match="vehicle"):
        gym.make("mjpath/UavGrid-D4-v0", mode="dynamic", vehicle="kite")
