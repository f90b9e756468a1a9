"""World answers geometry questions through MuJoCo; these pin them to known answers."""

from __future__ import annotations

import numpy as np
import pytest

from sim.core.layouts import Layout, LayoutConfig, random_scene
from sim.core.scene import Box, Cylinder, Scene
from sim.core.world import World

R = 0.05


def _box_distance(p, box):
    """Distance (m) from points p (N, 3) to an axis-aligned box; negative inside."""
    q = np.abs(p - np.asarray(box.center)) - np.asarray(box.half_extents)
    outside = np.linalg.norm(np.maximum(q, 0), axis=1)
    inside = np.minimum(q.max(axis=1), 0)
    return outside + inside


def _cylinder_distance(p, cyl):
    """Distance (m) from points p (N, 3) to a vertical cylinder; negative inside."""
    radial = np.linalg.norm(p[:, :2] - np.asarray(cyl.center[:2]), axis=1) - cyl.radius
    axial = np.abs(p[:, 2] - cyl.center[2]) - cyl.height / 2
    q = np.stack([radial, axial], axis=1)
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def _distance(p, scene):
    d = np.full(len(p), np.inf)
    for o in scene.obstacles:
        d = np.minimum(d, _box_distance(p, o) if isinstance(o, Box) else _cylinder_distance(p, o))
    return d


@pytest.fixture(scope="module")
def mixed():
    scene = Scene(
        (3, 3, 3),
        0.1,
        (0, 1.5, 1.5),
        (3, 1.5, 1.5),
        (Box((1.5, 1.5, 1.2), (1.0, 0.6, 1.5)), Cylinder((0.6, 0.6, 1.0), 0.3, 2.0)),
        robot_radius=R,
    )
    return scene, World(scene)


def test_point_collision_matches_analytic_geometry(mixed):
    scene, world = mixed
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 3, size=(4000, 3))
    d = _distance(p, scene)
    clear = np.abs(d - R) > 1e-3  # away from the exact touching shell
    expected = d < R
    got = world.collides_many(p)
    assert expected[clear].sum() > 200  # the sample really hits obstacles
    np.testing.assert_array_equal(got[clear], expected[clear])
    singles = np.array([world.collides(x) for x in p[:500]])
    np.testing.assert_array_equal(singles, got[:500])


def test_clearance_is_surface_distance(mixed):
    scene, world = mixed
    rng = np.random.default_rng(1)
    p = rng.uniform(0, 3, size=(200, 3))
    d = _distance(p, scene)
    far = d > R + 1e-3
    got = np.array([world.clearance(x) for x in p[far]])
    np.testing.assert_allclose(got, np.minimum(d[far] - R, 10.0), atol=2e-6)


def test_occupancy_equals_point_queries(mixed):
    _, world = mixed
    occ = world.occupancy()
    assert occ.shape == (31, 31, 31) and 0 < occ.sum() < occ.size
    points = world.lattice.positions().reshape(-1, 3)
    singles = np.array([world.collides(p) for p in points]).reshape(occ.shape)
    np.testing.assert_array_equal(occ, singles)


def test_segment_catches_a_step_over_a_thin_cylinder():
    scene = Scene(
        (1, 1, 1), 0.1, (0, 0.5, 0.5), (1, 0.5, 0.5), (Cylinder((0.5, 0.5, 0.5), 0.01, 1.0),), 0.02
    )
    world = World(scene)
    a, b = np.array([0.4, 0.5, 0.5]), np.array([0.6, 0.5, 0.5])
    assert not world.collides(a) and not world.collides(b)  # both ends are free
    assert not world.segment_free(a, b)  # but the swept sphere hits the pole
    assert world.segment_free(a + [0, 0.1, 0], b + [0, 0.1, 0])
    many = world.segments_free(np.stack([a, a + [0, 0.1, 0]]), np.stack([b, b + [0, 0.1, 0]]))
    np.testing.assert_array_equal(many, [False, True])


def test_segments_match_dense_point_sampling(mixed):
    scene, world = mixed
    rng = np.random.default_rng(2)
    a = rng.uniform(0, 3, size=(300, 3))
    b = a + rng.normal(scale=0.3, size=a.shape)
    t = np.linspace(0, 1, 400)[None, :, None]
    dense = _distance((a[:, None] + t * (b - a)[:, None]).reshape(-1, 3), scene).reshape(300, -1)
    min_d = dense.min(axis=1)
    clear = np.abs(min_d - R) > 5e-3
    got = world.segments_free(a, b)
    np.testing.assert_array_equal(got[clear], (min_d >= R)[clear])
    assert (~got[clear]).sum() > 10


def test_ray_hits_the_box_face(mixed):
    _, world = mixed
    # box spans x in [1.0, 2.0] at y = 1.5, z = 1.2
    assert world.ray((0.0, 1.5, 1.2), (1.0, 0.0, 0.0)) == pytest.approx(1.0)
    assert world.ray((0.0, 2.9, 2.9), (1.0, 0.0, 0.0), max_range=5.0) == 5.0


@pytest.mark.parametrize("layout", [Layout.D3, Layout.D4, Layout.CLUTTER])
def test_set_obstacles_equals_a_fresh_compile(layout):
    rng = np.random.default_rng(7)
    cfg = LayoutConfig(delta=0.2)
    first = random_scene(layout, rng, cfg)
    world = World(first, capacity=(12, 12))
    probe = np.random.default_rng(3).uniform(0, 3, size=(2000, 3))
    seg_b = probe + np.random.default_rng(4).normal(scale=0.2, size=probe.shape)
    for _ in range(3):
        scene = random_scene(layout, rng, cfg)
        world.set_obstacles(scene)
        fresh = World(scene)
        np.testing.assert_array_equal(world.occupancy(), fresh.occupancy())
        np.testing.assert_array_equal(world.collides_many(probe), fresh.collides_many(probe))
        np.testing.assert_array_equal(
            world.segments_free(probe, seg_b), fresh.segments_free(probe, seg_b)
        )
        assert world.clearance(probe[0]) == pytest.approx(fresh.clearance(probe[0]), abs=1e-9)
    assert world.compiles == 1


def test_more_obstacles_than_slots_recompiles_and_stays_correct():
    small = Scene((3, 3, 3), 0.5, (0, 0, 0), (3, 0, 0), (Box((1.5, 1.5, 1.5), (1, 1, 1)),))
    world = World(small)
    bigger = Scene(
        (3, 3, 3),
        0.5,
        (0, 0, 0),
        (3, 0, 0),
        (Box((1.5, 1.5, 1.5), (1, 1, 1)), Box((0.5, 2.5, 0.5), (0.5, 0.5, 0.5))),
    )
    world.set_obstacles(bigger)
    assert world.compiles == 2
    assert world.collides((0.5, 2.5, 0.5))
    world.set_obstacles(small)  # fewer than the slots: the extra one is disabled
    assert not world.collides((0.5, 2.5, 0.5)) and world.collides((1.5, 1.5, 1.5))


def test_edges_free_agrees_with_segment_queries(mixed):
    _, world = mixed
    from sim.core.lattice import THESIS_MOVES

    legal = world.edges_free(THESIS_MOVES)
    rng = np.random.default_rng(5)
    lat = world.lattice
    for _ in range(300):
        i = rng.integers(0, 31, size=3)
        k = rng.integers(6)
        j = i + THESIS_MOVES[k]
        if not lat.contains(j):
            assert not legal[tuple(i) + (k,)]
            continue
        a, b = lat.position(i), lat.position(j)
        expected = not world.collides(a) and not world.collides(b) and world.segment_free(a, b)
        assert legal[tuple(i) + (k,)] == expected


def test_physics_model_hovers_at_the_start_with_obstacles_present(mixed):
    import mujoco

    scene, world = mixed
    world.reset_physics()
    world.data.ctrl[:] = (0.0, 0.0, world.model.body("uav").mass[0] * 9.81)
    for _ in range(500):
        mujoco.mj_step(world.model, world.data)
    np.testing.assert_allclose(world.data.qpos[:3], scene.start, atol=1e-6)
    assert world.model.geom("uav_collision").size[0] == pytest.approx(R)
