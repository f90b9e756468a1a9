"""sim.core.lattice_batch: many layouts' tables in one MuJoCo model equal World's, entry for entry.

The reference is :class:`sim.core.world.World` holding one layout at a time (its batch
probe model, ``World.occupancy`` and ``World.edges_free``), the tables every env used
before. The sibling shows the comparison sees layouts leaking into each other.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.core import lattice_batch
from sim.core.lattice_batch import GROUPS, LatticeBatch
from sim.core.layouts import Layout, LayoutConfig, draw_obstacles
from sim.core.scene import Box, Cylinder, Scene
from sim.core.world import World
from sim.uav.planning import FORWARD_MOVES


def world_tables(layouts, delta, capacity, moves):
    empty = Scene((3.0,) * 3, delta, (0.0, 1.5, 1.5), (3.0, 1.5, 1.5))
    world = World(empty, batch=128, capacity=capacity)
    out = []
    for obstacles in layouts:
        world.set_obstacles(Scene((3.0,) * 3, delta, (0.0, 1.5, 1.5), (3.0, 1.5, 1.5), obstacles))
        out.append((world.occupancy(), world.edges_free(moves)))
    return world.lattice, out


def draws(layout, delta, count, seed=0):
    rng = np.random.default_rng(seed)
    cfg = LayoutConfig(side=3.0, delta=delta)
    return [tuple(draw_obstacles(layout, cfg, rng)) for _ in range(count)]


CASES = [  # (layout, delta, layouts, (boxes, cylinders) slots): several GROUPS-sized chunks
    (Layout.D4, 0.5, 2 * GROUPS + 7, (0, 2)),
    (Layout.D3, 0.5, GROUPS + 3, (1, 0)),
    (Layout.D4, 0.1, 12, (0, 2)),
    (Layout.D3, 0.1, 4, (1, 0)),
    (Layout.EMPTY, 0.5, 3, (0, 0)),
]


@pytest.mark.parametrize(("layout", "delta", "count", "capacity"), CASES)
def test_tables_equal_the_worlds(layout, delta, count, capacity):
    layouts = draws(layout, delta, count)
    lattice, expected = world_tables(layouts, delta, capacity, FORWARD_MOVES)
    batch = LatticeBatch(lattice, 0.05, *capacity)
    occupancy, legal = batch.tables(layouts, FORWARD_MOVES)
    assert occupancy.shape == (count, *lattice.shape)
    assert legal.shape == (count, *lattice.shape, 3)
    for b, (occ, edges) in enumerate(expected):
        assert np.array_equal(occupancy[b], occ), f"layout {b}: occupancy"
        assert np.array_equal(legal[b], edges), f"layout {b}: edges"
    if layout is not Layout.EMPTY:
        # the comparison had something to compare: obstacles block points and moves
        assert occupancy.any(axis=(1, 2, 3)).all() and (~legal).any()
    if delta == 0.5:
        assert batch.calls < count  # many layouts shared each mj_collision


def test_mixed_counts_and_all_moves():
    """Layouts that leave slots empty, boxes and cylinders together, all six moves."""
    moves = np.concatenate([FORWARD_MOVES, -FORWARD_MOVES])
    layouts = [
        (),
        (Box((1.0, 1.5, 1.5), (1.0, 1.0, 1.0)),),
        (Cylinder((2.0, 1.0, 1.5), 0.3, 3.0), Box((0.6, 2.2, 0.8), (0.4, 0.9, 0.5))),
        (Cylinder((0.35, 0.35, 1.5), 0.3, 3.0),),
    ] * 9  # 36 layouts: past one group of GROUPS
    lattice, expected = world_tables(layouts, 0.1, (1, 1), moves)
    occupancy, legal = LatticeBatch(lattice, 0.05, 1, 1).tables(layouts, moves)
    for b, (occ, edges) in enumerate(expected):
        assert np.array_equal(occupancy[b], occ) and np.array_equal(legal[b], edges), b


def test_layouts_sharing_bits_are_caught(monkeypatch):
    """The sibling: with one collision bit for every group, probes see other layouts'
    obstacles, and the equality with World fails."""
    layouts = draws(Layout.D4, 0.5, 2 * GROUPS)
    lattice, expected = world_tables(layouts, 0.5, (0, 2), FORWARD_MOVES)
    batch = LatticeBatch(lattice, 0.05, 0, 2)
    place = LatticeBatch._place

    def leaky(self, group):
        out = place(self, group)
        slots = np.concatenate([s.cylinders for s in self.slots])
        self.model.geom_conaffinity[slots] = lattice_batch.GROUP_BITS
        return out

    monkeypatch.setattr(LatticeBatch, "_place", leaky)
    occupancy, legal = batch.tables(layouts, FORWARD_MOVES)
    wrong = sum(
        not (np.array_equal(occupancy[b], occ) and np.array_equal(legal[b], edges))
        for b, (occ, edges) in enumerate(expected)
    )
    # a layout goes wrong where another's cylinder comes near its own
    assert wrong >= 10


def test_few_groups_equal_the_worlds():
    """The fine lattices' setting (sim.uav.layout_pool): two layouts per model, many chunks."""
    layouts = draws(Layout.D4, 0.1, 7, seed=1)
    lattice, expected = world_tables(layouts, 0.1, (0, 2), FORWARD_MOVES)
    occupancy, legal = LatticeBatch(lattice, 0.05, 0, 2, groups=2).tables(layouts, FORWARD_MOVES)
    for b, (occ, edges) in enumerate(expected):
        assert np.array_equal(occupancy[b], occ) and np.array_equal(legal[b], edges), b
    with pytest.raises(ValueError, match="groups"):
        LatticeBatch(lattice, 0.05, 0, 2, groups=GROUPS + 1)
