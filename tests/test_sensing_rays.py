"""sim.sensing.rays: MuJoCo's ray readings equal the analytic distance to known obstacles.

The oracle is written here from the geometry (ray-cylinder and ray-box slab
intersection), independent of MuJoCo; a sibling shows that a sensor whose origin is
off by 5 cm fails the same check, so the check can fail.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.clutter.vehicles import PointMass
from sim.core.scene import Box, Cylinder, Scene
from sim.sensing.rays import RangeSensor, fan_directions

CYL = Cylinder((3.0, 2.0, 1.0), 0.2, 2.0)
BOX = Box((1.5, 4.0, 0.5), (0.6, 0.4, 1.0))
MAX_RANGE = 4.0


def _ray_cylinder(o: np.ndarray, d: np.ndarray, c: Cylinder) -> float:
    """Distance along unit ``d`` from ``o`` to a vertical cylinder (inf if missed)."""
    best = math.inf
    ox, oy = o[0] - c.center[0], o[1] - c.center[1]
    a = d[0] ** 2 + d[1] ** 2
    z0, z1 = c.center[2] - c.height / 2, c.center[2] + c.height / 2
    if a > 1e-12:  # the side
        b = 2 * (ox * d[0] + oy * d[1])
        cc = ox * ox + oy * oy - c.radius**2
        disc = b * b - 4 * a * cc
        if disc >= 0:
            t = (-b - math.sqrt(disc)) / (2 * a)
            if t >= 0 and z0 <= o[2] + t * d[2] <= z1:
                best = t
    if abs(d[2]) > 1e-12:  # the caps
        for z in (z0, z1):
            t = (z - o[2]) / d[2]
            if t >= 0:
                x, y = ox + t * d[0], oy + t * d[1]
                if x * x + y * y <= c.radius**2:
                    best = min(best, t)
    return best


def _ray_box(o: np.ndarray, d: np.ndarray, b: Box) -> float:
    """Slab method: distance along unit ``d`` from ``o`` to an axis-aligned box."""
    lo = np.asarray(b.center) - np.asarray(b.size) / 2
    hi = np.asarray(b.center) + np.asarray(b.size) / 2
    t0, t1 = -math.inf, math.inf
    for a in range(3):
        if abs(d[a]) < 1e-12:
            if not lo[a] <= o[a] <= hi[a]:
                return math.inf
            continue
        ta, tb = sorted(((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]))
        t0, t1 = max(t0, ta), min(t1, tb)
    return t0 if t0 <= t1 and t0 >= 0 else math.inf


def _oracle(o: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    out = np.array([min(_ray_cylinder(o, d, CYL), _ray_box(o, d, BOX)) for d in dirs])
    return np.where(out <= MAX_RANGE, out, MAX_RANGE)


@pytest.fixture(scope="module")
def vehicle() -> PointMass:
    v = PointMass((1, 1))
    scene = Scene((6.0, 6.0, 2.0), 0.25, (0.25, 3.0, 1.0), (5.75, 3.0, 1.0), (CYL, BOX))
    v.place(scene)
    v.reset(np.array([0.25, 3.0, 1.0]))
    return v


def _sensor(vehicle: PointMass, dirs: np.ndarray) -> RangeSensor:
    return RangeSensor(vehicle.model, "uav", dirs, MAX_RANGE)


def test_a_ray_at_the_cylinder_reads_centre_distance_minus_radius(vehicle):
    o = np.array([1.0, 2.0, 1.0])
    scan = _sensor(vehicle, np.array([[1.0, 0.0, 0.0]])).scan(vehicle.data, o)
    assert scan.hit[0]
    assert scan.distances[0] == pytest.approx(3.0 - 1.0 - 0.2, abs=1e-9)


def test_a_ray_at_the_box_reads_the_distance_to_its_face(vehicle):
    o = np.array([1.5, 2.5, 0.5])
    scan = _sensor(vehicle, np.array([[0.0, 1.0, 0.0]])).scan(vehicle.data, o)
    assert scan.hit[0]
    assert scan.distances[0] == pytest.approx(4.0 - 0.2 - 2.5, abs=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_every_ray_of_a_random_fan_equals_the_analytic_oracle(vehicle, seed):
    rng = np.random.default_rng(seed)
    dirs = rng.normal(size=(2000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    o = np.array([2.0, 3.0, 0.8]) + rng.uniform(-0.3, 0.3, size=3)
    scan = _sensor(vehicle, dirs).scan(vehicle.data, o)
    expected = _oracle(o, dirs)
    np.testing.assert_allclose(scan.distances, expected, atol=1e-9)
    assert (scan.hit == (expected < MAX_RANGE)).all()
    assert scan.hit.sum() > 50  # the fan does see the obstacles


def test_an_offset_sensor_is_caught_by_the_same_check(vehicle):
    """Sibling: rays cast from 5 cm beside the true origin disagree with the oracle."""
    dirs = fan_directions()
    o = np.array([2.0, 3.0, 0.8])
    shifted = _sensor(vehicle, dirs).scan(vehicle.data, o + np.array([0.05, 0.0, 0.0]))
    expected = _oracle(o, dirs)
    assert np.abs(shifted.distances - expected).max() > 0.01


@pytest.mark.parametrize("yaw", [0.0, 0.3, -2.9])
def test_a_scan_into_given_buffers_equals_the_allocating_scan_bit_for_bit(vehicle, yaw):
    sensor = _sensor(vehicle, fan_directions())
    o = np.array([2.0, 3.0, 0.8])
    scan = sensor.scan(vehicle.data, o, yaw)
    n = sensor.n_rays
    dist, hit, buf = np.empty(n), np.empty(n, dtype=bool), np.empty((n, 3))
    dirs = sensor.read_into(vehicle.data, o, yaw, dist, hit, buf)
    assert np.array_equal(dirs, scan.directions)
    assert np.array_equal(dist, scan.distances) and np.array_equal(hit, scan.hit)
    # the sibling: the same comparison sees a heading off by 1e-12 rad
    if yaw:
        sensor.read_into(vehicle.data, o, yaw + 1e-12, dist, hit, buf)
        assert not np.array_equal(buf, scan.directions)


def test_the_rays_see_neither_the_vehicle_nor_the_floor(vehicle):
    o = vehicle.position
    down = np.array([[0.0, 0.0, -1.0]])
    scan = _sensor(vehicle, down).scan(vehicle.data, o)
    assert not scan.hit[0] and scan.distances[0] == MAX_RANGE
    # the floor is there (one cell below z = 0): an all-group ray finds it
    geomid = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(vehicle.model, vehicle.data, o, down[0], None, 1, vehicle.body, geomid)
    assert dist == pytest.approx(o[2] + 0.25)


def test_fan_directions_are_unit_and_ordered():
    dirs = fan_directions(8, (0.0,))
    assert dirs.shape == (10, 3)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0)
    np.testing.assert_allclose(dirs[0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(dirs[2], [0, 1, 0], atol=1e-12)  # counter-clockwise
    np.testing.assert_allclose(dirs[-2:], [[0, 0, 1], [0, 0, -1]])


def test_dropout_and_noise_follow_their_parameters(vehicle):
    dirs = np.tile([[1.0, 0.0, 0.0]], (4000, 1))
    o = np.array([1.0, 2.0, 1.0])
    rng = np.random.default_rng(0)
    exact = RangeSensor(vehicle.model, "uav", dirs, MAX_RANGE).scan(vehicle.data, o)
    noisy = RangeSensor(vehicle.model, "uav", dirs, MAX_RANGE, range_noise=0.03, dropout=0.2)
    scan = noisy.corrupt(exact, rng)
    lost = ~scan.hit
    assert 0.17 < lost.mean() < 0.23
    assert (scan.distances[lost] == MAX_RANGE).all()
    err = scan.distances[~lost] - 1.8
    assert abs(err.mean()) < 0.003 and 0.027 < err.std() < 0.033
    none = RangeSensor(vehicle.model, "uav", dirs, MAX_RANGE)
    assert none.corrupt(exact, rng) is exact


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"max_range": 0.0}, "max_range"), ({"range_noise": -1.0}, "range_noise"),
     ({"dropout": 1.5}, "dropout")],
)  # fmt: skip
def test_bad_sensor_settings_name_their_field(vehicle, kwargs, field):
    args = {"max_range": MAX_RANGE, **kwargs}
    with pytest.raises(ValueError, match=field):
        RangeSensor(vehicle.model, "uav", fan_directions(), **args)
