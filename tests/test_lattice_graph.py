"""The compiled thesis-move searches against scipy's graph routines on random edge tables."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse
from scipy.sparse.csgraph import connected_components, shortest_path

from sim.core.lattice_graph import component_labels, distance_field, steps, steps_many


def _graph(forward: np.ndarray) -> sparse.csr_matrix:
    shape = forward.shape[:3]
    n = int(np.prod(shape))
    flat = np.arange(n).reshape(shape)
    rows, cols = [], []
    for column, axis in enumerate((2, 1, 0)):  # +z, +y, +x
        low = [slice(None)] * 3
        high = [slice(None)] * 3
        low[axis], high[axis] = slice(0, -1), slice(1, None)
        keep = forward[tuple(low)][..., column]
        rows.append(flat[tuple(low)][keep])
        cols.append(flat[tuple(high)][keep])
    u, v = np.concatenate(rows), np.concatenate(cols)
    return sparse.coo_matrix((np.ones(len(u)), (u, v)), shape=(n, n)).tocsr()


@pytest.mark.parametrize("shape", [(7, 7, 7), (3, 5, 4), (1, 6, 2)])
@pytest.mark.parametrize("density", [0.3, 0.6, 0.9])
def test_searches_equal_scipy_on_random_edge_tables(shape, density):
    rng = np.random.default_rng(int(density * 10) + sum(shape))
    forward = rng.random((*shape, 3)) < density
    graph = _graph(forward)
    n = graph.shape[0]
    count, expected = connected_components(graph, directed=False)
    labels = component_labels(forward).reshape(-1)
    assert labels.max() + 1 == count
    np.testing.assert_array_equal(labels, expected)  # same numbering: by smallest node
    for goal in rng.integers(n, size=4):
        ref = shortest_path(graph, directed=False, unweighted=True, indices=int(goal))
        ref = np.where(np.isinf(ref), -1, ref).astype(int)
        goal_index = np.unravel_index(int(goal), shape)
        field = distance_field(forward, goal_index).reshape(-1)
        np.testing.assert_array_equal(field, ref)
        for start in rng.integers(n, size=5):
            start_index = np.unravel_index(int(start), shape)
            assert steps(forward, start_index, goal_index) == ref[start]
            if ref[start] >= 0:
                cut = distance_field(forward, goal_index, stop_at=start_index).reshape(-1)
                near = ref <= ref[start]
                np.testing.assert_array_equal(cut[near & (ref >= 0)], ref[near & (ref >= 0)])
                assert (cut[ref > ref[start]] == -1).all()


@pytest.mark.parametrize("shape", [(7, 7, 7), (3, 5, 4)])
def test_steps_many_equals_steps_lattice_by_lattice(shape):
    rng = np.random.default_rng(sum(shape))
    tables = rng.random((5, *shape, 3)) < 0.6
    envs = np.array([4, 0, 2, 2])
    ends = np.concatenate([rng.integers(shape, size=(4, 3)), rng.integers(shape, size=(4, 3))], 1)
    got = steps_many(tables, envs, ends)
    want = [steps(tables[e], tuple(r[:3]), tuple(r[3:])) for e, r in zip(envs, ends, strict=True)]
    assert got.tolist() == want and len(set(want)) > 1
    # the sibling: the same ends on other lattices give other answers
    assert steps_many(tables, envs[::-1].copy(), ends).tolist() != want


def test_steps_around_a_wall_with_one_hole_equal_scipy():
    """The fewest-moves search (A* on the Manhattan bound) where the bound is far off: a
    wall across the lattice whose one hole sits in a corner, so the path detours."""
    shape = (9, 9, 9)
    forward = np.ones((*shape, 3), bool)
    forward[4, :, :, 2] = False  # no +x move from x = 4 ...
    forward[4, 8, 8, 2] = True  # ... but at one corner
    graph = _graph(forward)
    flat = np.arange(graph.shape[0]).reshape(shape)
    ref = shortest_path(graph, directed=False, unweighted=True, indices=int(flat[8, 0, 0]))
    for start in [(0, 0, 0), (4, 0, 0), (3, 4, 4), (0, 8, 8)]:
        assert steps(forward, start, (8, 0, 0)) == ref[flat[start]]
    assert steps(forward, (0, 0, 0), (8, 0, 0)) == 8 + 2 * 16  # over to the hole and back
    forward[4, 8, 8, 2] = False  # the sibling: no hole, no path
    assert steps(forward, (0, 0, 0), (8, 0, 0)) == -1
