"""Grid A*: optimality against an independently built scipy graph, legality, errors."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from planners.astar import GridSearch, astar, distance_field, grid_moves, valid_connectivities

# (ndim, connectivity, max changed coordinates per move)
CASES = [(2, 4, 1), (2, 8, 2), (3, 6, 1), (3, 18, 2), (3, 26, 3)]
COSTS = ["euclidean", "unit"]


def reference_graph(occ: np.ndarray, k: int, cost: str, corner_cutting: bool = False):
    """Grid graph built cell by cell, without any code from planners.astar."""
    shape = occ.shape
    cells = list(itertools.product(*(range(n) for n in shape)))
    index = {c: i for i, c in enumerate(cells)}
    rows, cols, vals = [], [], []
    for c in cells:
        if occ[c]:
            continue
        for m in itertools.product((-1, 0, 1), repeat=occ.ndim):
            nz = [i for i, x in enumerate(m) if x]
            if not 0 < len(nz) <= k:
                continue
            t = tuple(a + b for a, b in zip(c, m, strict=True))
            if any(x < 0 or x >= n for x, n in zip(t, shape, strict=True)) or occ[t]:
                continue
            # no corner cutting: the move's every partial (axis-aligned) sub-move is free
            ok = True
            if not corner_cutting:
                for r in range(1, len(nz)):
                    for keep in itertools.combinations(nz, r):
                        mid = tuple(c[i] + (m[i] if i in keep else 0) for i in range(occ.ndim))
                        ok &= not occ[mid]
            if ok:
                rows.append(index[c])
                cols.append(index[t])
                vals.append(math.sqrt(len(nz)) if cost == "euclidean" else 1.0)
    n = len(cells)
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n)), index


def assert_legal(path: np.ndarray, occ: np.ndarray, k: int, start, goal, corner_cutting=False):
    assert path.dtype == np.int64 and path.shape[1] == occ.ndim
    assert tuple(path[0]) == tuple(start) and tuple(path[-1]) == tuple(goal)
    for a, b in itertools.pairwise(path):
        m = b - a
        assert np.all(np.abs(m) <= 1) and 0 < np.count_nonzero(m) <= k, (a, b)
        assert not occ[tuple(b)]
        nz = np.flatnonzero(m)
        if not corner_cutting:
            for r in range(1, len(nz)):
                for keep in itertools.combinations(nz, r):
                    mid = a.copy()
                    mid[list(keep)] += m[list(keep)]
                    assert not occ[tuple(mid)], f"corner cut at {a}->{b}"


def path_cost(path: np.ndarray, cost: str) -> float:
    steps = np.count_nonzero(np.diff(path, axis=0), axis=1)
    return float(np.sqrt(steps).sum() if cost == "euclidean" else len(steps))


@st.composite
def grid_query(draw, ndim: int):
    side = st.integers(2, 9 if ndim == 2 else 5)
    shape = tuple(draw(side) for _ in range(ndim))
    seed = draw(st.integers(0, 2**32 - 1))
    density = draw(st.floats(0.0, 0.45))
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < density
    free = np.argwhere(~occ)
    if len(free) == 0:
        occ.flat[0] = False
        free = np.argwhere(~occ)
    i = draw(st.integers(0, len(free) - 1))
    j = draw(st.integers(0, len(free) - 1))
    return occ, tuple(free[i]), tuple(free[j])


@pytest.mark.parametrize("cost", COSTS)
@pytest.mark.parametrize(("ndim", "conn", "k"), CASES)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_astar_cost_equals_dijkstra(ndim, conn, k, cost, data):
    occ, start, goal = data.draw(grid_query(ndim))
    graph, index = reference_graph(occ, k, cost)
    expected = dijkstra(graph, indices=index[start])[index[goal]]
    res = astar(occ, start, goal, connectivity=conn, cost=cost)
    if np.isinf(expected):
        assert not res.success and np.isinf(res.cost) and res.path.shape == (0, ndim)
        return
    assert res.success
    assert res.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert_legal(res.path, occ, k, start, goal)
    assert path_cost(res.path, cost) == pytest.approx(res.cost, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize(("ndim", "conn", "k"), CASES)
@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_landmarks_keep_astar_optimal(ndim, conn, k, data):
    occ, start, goal = data.draw(grid_query(ndim))
    plain = GridSearch(occ, connectivity=conn).plan(start, goal)
    alt = GridSearch(occ, connectivity=conn, landmarks=3).plan(start, goal)
    assert alt.success == plain.success
    if plain.success:
        assert alt.cost == pytest.approx(plain.cost, rel=1e-9, abs=1e-12)
        assert_legal(alt.path, occ, k, start, goal)


@pytest.mark.parametrize("cost", COSTS)
@pytest.mark.parametrize(("ndim", "conn", "k"), CASES)
@settings(max_examples=15, deadline=None)
@given(data=st.data())
def test_distance_field_equals_dijkstra(ndim, conn, k, cost, data):
    occ, _, goal = data.draw(grid_query(ndim))
    graph, index = reference_graph(occ, k, cost)
    expected = dijkstra(graph, indices=index[goal]).reshape(occ.shape)
    expected[occ] = np.inf
    field = distance_field(occ, goal, conn, cost)
    assert field.shape == occ.shape
    np.testing.assert_allclose(field, expected, rtol=1e-9, atol=1e-12)


def test_corner_cutting_rule_2d():
    occ = np.array([[0, 1], [0, 0]], bool)
    assert astar(occ, (0, 0), (1, 1), connectivity=8).cost == pytest.approx(2.0)
    cut = astar(occ, (0, 0), (1, 1), connectivity=8, corner_cutting=True)
    assert cut.cost == pytest.approx(math.sqrt(2))
    diagonal_only = np.array([[0, 1], [1, 0]], bool)
    assert not astar(diagonal_only, (0, 0), (1, 1), connectivity=8).success


def test_corner_cutting_rule_3d_needs_every_partial_cell():
    # Only the body diagonal (0,0,0)->(1,1,1) and one partial cell are free.
    occ = np.ones((2, 2, 2), bool)
    occ[0, 0, 0] = occ[1, 1, 1] = occ[1, 0, 0] = False
    assert not astar(occ, (0, 0, 0), (1, 1, 1), connectivity=26).success
    assert astar(occ, (0, 0, 0), (1, 1, 1), connectivity=26, corner_cutting=True).success
    # Open the whole cube except one face-diagonal partial: the body diagonal is
    # still illegal, so the best path costs more than sqrt(3).
    occ[:] = False
    occ[1, 1, 0] = True
    res = astar(occ, (0, 0, 0), (1, 1, 1), connectivity=26)
    assert res.cost == pytest.approx(1 + math.sqrt(2))


def test_free_space_costs_match_closed_forms():
    occ3 = np.zeros((6, 6, 6), bool)
    r26 = astar(occ3, (0, 0, 0), (5, 3, 1), connectivity=26)
    assert r26.cost == pytest.approx(math.sqrt(3) + 2 * math.sqrt(2) + 2)
    r18 = astar(occ3, (0, 0, 0), (5, 3, 1), connectivity=18)
    assert r18.cost == pytest.approx(4 * math.sqrt(2) + 1)
    r6 = astar(occ3, (0, 0, 0), (5, 3, 1), connectivity=6, cost="unit")
    assert r6.cost == 9
    # The heuristic is exact in free space: A* goes (almost) straight; Dijkstra-like
    # search would expand most of the 216 cells. (Float rounding of equal f values
    # can cost an extra expansion or two.)
    assert r26.expanded <= len(r26.path) + 3


def test_large_free_field_matches_closed_form():
    """Dijkstra's open set from the centre of a free 48^3 grid passes the kernel's first
    heap capacity of 4096 entries (the heap grows twice, to 16,384: checked once with a
    print in the kernel), so the growth is exercised; the field is the closed form of
    26-connected moves."""
    n, centre = 48, (24, 24, 24)
    field = distance_field(np.zeros((n, n, n), bool), centre, connectivity=26)
    a = np.sort(np.abs(np.indices((n, n, n)) - np.array(centre)[:, None, None, None]), axis=0)
    low, mid, high = a  # per cell: the smallest, middle and largest axis offset
    expected = math.sqrt(3) * low + math.sqrt(2) * (mid - low) + (high - mid)
    np.testing.assert_allclose(field, expected, rtol=0, atol=1e-9)
    # the sibling: the check catches a field that is wrong somewhere (18-connected moves
    # differ from the closed form exactly where all three offsets are nonzero)
    wrong = distance_field(np.zeros((n, n, n), bool), centre, connectivity=18)
    assert not np.allclose(wrong, expected, rtol=0, atol=1e-9)
    assert np.all(wrong[low > 0] > expected[low > 0] + 0.05)  # longer by 0.096 at least
    np.testing.assert_allclose(wrong[low == 0], expected[low == 0], rtol=0, atol=1e-9)


def test_unreachable_goal_fails_cleanly():
    occ = np.zeros((5, 5), bool)
    occ[:, 2] = True
    res = astar(occ, (0, 0), (4, 4), connectivity=8)
    assert not res.success and res.cost == math.inf and res.path.shape == (0, 2)
    assert np.isinf(distance_field(occ, (4, 4), 8)[:, :2]).all()


@pytest.mark.parametrize(
    ("start", "goal", "match"),
    [((1, 1), (4, 4), "blocked"), ((0, 0), (5, 0), "outside"), ((-1, 0), (4, 4), "outside")],
)
def test_bad_start_or_goal_raises(start, goal, match):
    occ = np.zeros((5, 5), bool)
    occ[1, 1] = True
    with pytest.raises(ValueError, match=match):
        astar(occ, start, goal, connectivity=4)


@pytest.mark.parametrize(
    ("shape", "conn"), [((4, 4), 6), ((4, 4), 26), ((3, 3, 3), 8), ((3, 3, 3), 4)]
)
def test_invalid_connectivity_raises(shape, conn):
    with pytest.raises(ValueError, match="connectivity"):
        astar(np.zeros(shape, bool), (0,) * len(shape), (1,) * len(shape), connectivity=conn)


def test_valid_connectivities_and_moves():
    assert valid_connectivities(2) == (4, 8)
    assert valid_connectivities(3) == (6, 18, 26)
    for d, conn in [(2, 4), (2, 8), (3, 6), (3, 18), (3, 26)]:
        offsets, costs = grid_moves(d, conn)
        assert offsets.shape == (conn, d) and len(np.unique(offsets, axis=0)) == conn
        np.testing.assert_allclose(costs, np.sqrt(np.count_nonzero(offsets, axis=1)))


def test_deterministic_and_reusable():
    rng = np.random.default_rng(7)
    occ = rng.random((40, 40)) < 0.3
    occ[0, 0] = occ[39, 39] = False
    search = GridSearch(occ, connectivity=8)
    first = search.plan((0, 0), (39, 39))
    for _ in range(3):
        again = search.plan((0, 0), (39, 39))
        np.testing.assert_array_equal(again.path, first.path)
        assert again.expanded == first.expanded
    np.testing.assert_array_equal(astar(occ, (0, 0), (39, 39), connectivity=8).path, first.path)


@pytest.mark.parametrize("cost", COSTS)
@pytest.mark.parametrize(("ndim", "conn", "k"), CASES)
def test_heuristic_is_admissible_and_consistent(ndim, conn, k, cost):
    """h <= the true free-space cost-to-go, and h changes by at most a move's cost."""
    from planners.grid_moves import GridCost, heuristic_weights

    w, alpha = heuristic_weights(ndim, k, GridCost(cost))

    def h(delta: np.ndarray) -> np.ndarray:
        a = -np.sort(-np.abs(delta), axis=-1)
        return np.maximum(a @ w, alpha * a.sum(axis=-1))

    side = 9 if ndim == 2 else 7
    goal = (side // 2,) * ndim
    true = distance_field(np.zeros((side,) * ndim, bool), goal, conn, cost)
    cells = np.argwhere(np.ones((side,) * ndim, bool))
    hv = h(cells - np.array(goal)).reshape(true.shape)
    assert np.all(hv <= true + 1e-12)
    if k in (1, ndim) or cost == "unit":  # exact in free space for these move sets
        assert np.any(np.isclose(hv, true) & (true > 2))
    offsets, costs = grid_moves(ndim, conn, cost)
    for m, c in zip(offsets, costs, strict=True):
        assert np.all(np.abs(h(cells - goal) - h(cells + m - goal)) <= c + 1e-12)
