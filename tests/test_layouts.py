"""Seeded layouts: reproducible, shaped as the thesis says, always solvable."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from sim.core.lattice import THESIS_MOVES
from sim.core.layouts import (
    Layout,
    LayoutConfig,
    components,
    draw_endpoints,
    random_layout,
    random_scene,
)
from sim.core.scene import Box, Cylinder, Scene
from sim.core.world import World


def _bfs_reaches(world, start, goal):
    """Independent check: BFS with one MuJoCo segment query per edge."""
    lat = world.lattice
    s, g = tuple(lat.index(start)), tuple(lat.index(goal))
    seen, queue = {s}, deque([s])
    while queue:
        node = queue.popleft()
        if node == g:
            return True
        for move in THESIS_MOVES:
            nxt = tuple(np.add(node, move))
            if nxt in seen or not lat.contains(np.array(nxt)):
                continue
            a, b = lat.position(node), lat.position(nxt)
            if not world.collides(b) and world.segment_free(a, b):
                seen.add(nxt)
                queue.append(nxt)
    return False


@pytest.mark.parametrize("layout", list(Layout))
def test_same_seed_same_scene(layout):
    cfg = LayoutConfig(delta=0.5)
    a = random_scene(layout, np.random.default_rng(11), cfg)
    b = random_scene(layout, np.random.default_rng(11), cfg)
    assert a == b and a.digest() == b.digest()


@pytest.mark.parametrize("layout", [Layout.D3, Layout.D4, Layout.CLUTTER])
def test_layouts_are_always_solvable_and_vary(layout):
    cfg = LayoutConfig(delta=0.5, density=0.2)
    rng = np.random.default_rng(0)
    world = None
    digests = set()
    for _ in range(15):
        scene = random_scene(layout, rng, cfg, world=world)
        world = world or World(scene)
        assert not world.collides(scene.start) and not world.collides(scene.goal)
        assert scene.start[0] == 0.0 and scene.goal[0] == 3.0
        assert _bfs_reaches(world, scene.start, scene.goal)
        digests.add(scene.digest())
    assert len(digests) == 15


def test_thesis_shapes():
    rng = np.random.default_rng(1)
    d3 = random_scene(Layout.D3, rng, LayoutConfig())
    (cube,) = d3.obstacles
    assert isinstance(cube, Box) and cube.size == (1.5, 1.5, 1.5)
    d4 = random_scene(Layout.D4, rng, LayoutConfig())
    assert len(d4.obstacles) == 2
    assert all(
        isinstance(c, Cylinder) and c.height == 3.0 and c.radius == 0.3 for c in d4.obstacles
    )
    clutter = random_scene(Layout.CLUTTER, rng, LayoutConfig(density=0.15))
    volume = sum(
        np.prod(o.size) if isinstance(o, Box) else np.pi * o.radius**2 * o.height
        for o in clutter.obstacles
    )
    assert volume >= 0.15 * 27


@pytest.mark.parametrize("layout", [Layout.D3, Layout.D4, Layout.CLUTTER])
def test_random_layout_is_random_scene_with_its_component_labels(layout):
    cfg = LayoutConfig(delta=0.5)
    scene, labels = random_layout(layout, np.random.default_rng(3), cfg)
    assert scene == random_scene(layout, np.random.default_rng(3), cfg)
    np.testing.assert_array_equal(labels, components(World(scene)))


def test_draw_endpoints_are_solvable_and_none_when_the_start_face_is_blocked():
    cfg = LayoutConfig(delta=0.5)
    rng = np.random.default_rng(2)
    scene, labels = random_layout(Layout.D4, rng, cfg)
    world = World(scene)
    for _ in range(10):
        start, goal = draw_endpoints(labels, cfg, rng)
        assert start[0] == 0.0 and goal[0] == 3.0
        assert _bfs_reaches(world, start, goal)
    slab = Box((0.15, 1.5, 1.5), (0.3, 3.0, 3.0))  # covers the whole face x = 0
    wall = Scene((3.0,) * 3, 0.5, (1.5, 1.5, 1.5), (3.0, 1.5, 1.5), (slab,), 0.05)
    assert draw_endpoints(components(World(wall)), cfg, rng) is None


def test_draw_endpoints_draws_free_starts_then_goals_in_their_component_in_c_order():
    """The known answer: one integer draw picks the start among the free start-face cells
    in C order, a second the goal among the goal-face cells of the start's component."""
    cfg = LayoutConfig(delta=0.5)  # 7 x 7 x 7
    labels = np.full((7, 7, 7), -1)
    labels[0, 1, 2], labels[0, 4, 0] = 3, 5  # start face: two free cells
    labels[6, 0, 6], labels[6, 2, 2], labels[6, 5, 1] = 5, 3, 5  # goal face
    for seed in range(20):
        replay = np.random.default_rng(seed)
        first = [(1, 2), (4, 0)][int(replay.integers(2))]
        goals = {(1, 2): [(2, 2)], (4, 0): [(0, 6), (5, 1)]}[first]
        second = goals[int(replay.integers(len(goals)))]
        start, goal = draw_endpoints(labels, cfg, np.random.default_rng(seed))
        assert start == (0.0, first[0] * 0.5, first[1] * 0.5)
        assert goal == (3.0, second[0] * 0.5, second[1] * 0.5)
    labels[6, 2, 2] = 4  # the sibling: the start in component 3 then reaches no goal
    rng = np.random.default_rng(0)
    outcomes = {draw_endpoints(labels, cfg, rng) is None for _ in range(40)}
    assert outcomes == {True, False}
