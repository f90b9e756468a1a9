"""The online occupancy map: voxel traversal known answers and properties, MuJoCo scans of a
known scene marking exactly the analytic cells, inflation and the map's edge table."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.core.lattice import THESIS_MOVES, Lattice
from sim.core.obstacles import OBSTACLE_GROUP
from sim.core.scene import Box, Cylinder, Scene
from sim.core.world import World
from sim.sensing.occupancy import OccupancyMap, inflation_offsets
from sim.sensing.voxel_traversal import traverse


# -- shared helpers (tests/test_clutter_baselines.py uses them too) -------------------------
def sphere_directions(count: int) -> np.ndarray:
    """``count`` unit vectors spread over the sphere (Fibonacci lattice), ``(count, 3)``."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = np.pi * (1.0 + 5**0.5) * k
    r = np.sqrt(1.0 - z**2)
    d = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def mujoco_scan(
    world: World, origin: np.ndarray, directions: np.ndarray, max_range: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``mj_multiRay`` from ``origin`` against the World's obstacles -> the task's
    ``last_scan`` tuple ``(origin, directions, distances, hit)``; max_range where no return."""
    probe = world.probe
    groups = np.zeros(6, np.uint8)
    groups[OBSTACLE_GROUP] = 1
    count = len(directions)
    geom = np.full(count, -1, np.int32)
    dist = np.full(count, -1.0)
    origin = np.asarray(origin, np.float64)
    dirs = np.ascontiguousarray(directions, np.float64)
    mujoco.mj_multiRay(
        probe.model, probe.data, origin, dirs.ravel(), groups, 1, -1, geom, dist, None, count,
        max_range,
    )  # fmt: skip
    hit = (geom >= 0) & (dist >= 0) & (dist <= max_range)
    return origin, dirs, np.where(hit, dist, max_range), hit


def slab_overlap(u0: np.ndarray, u1: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Length (in segment parameter) over which ``u0 -> u1`` (cell units) crosses each
    unit box ``[c, c + 1]`` of ``cells`` ``(N, 3)``; <= 0 where it does not. Needs every
    component of ``u1 - u0`` non-zero."""
    d = u1 - u0
    assert (np.abs(d) > 1e-12).all()
    t1 = (cells - u0) / d
    t2 = (cells + 1 - u0) / d
    t_in = np.maximum(np.minimum(t1, t2).max(axis=1), 0.0)
    t_out = np.minimum(np.maximum(t1, t2).min(axis=1), 1.0)
    return t_out - t_in


def all_cells(shape: tuple[int, int, int]) -> np.ndarray:
    return np.stack(np.meshgrid(*map(np.arange, shape), indexing="ij"), axis=-1).reshape(-1, 3)


def as_set(cells: np.ndarray) -> set[tuple[int, int, int]]:
    return {tuple(int(v) for v in c) for c in np.asarray(cells).reshape(-1, 3)}


# -- voxel traversal -----------------------------------------------------------------------
CELL = 0.25  # a power of two: the faces and centres below are exact floats
ORIGIN = np.array([-1.0, 2.0, 0.5])
SHAPE = (8, 6, 5)


def centre(*index: float) -> np.ndarray:
    return ORIGIN + CELL * np.asarray(index, np.float64)


def walk(a: np.ndarray, b: np.ndarray) -> list[tuple[int, ...]]:
    return [tuple(int(v) for v in c) for c in traverse(a, b, SHAPE, CELL, ORIGIN)]


@pytest.mark.parametrize(
    ("start", "end", "expected"),
    [
        # axis-aligned, both ways
        ((1, 2, 3), (4, 2, 3), [(1, 2, 3), (2, 2, 3), (3, 2, 3), (4, 2, 3)]),
        ((4, 2, 3), (1, 2, 3), [(4, 2, 3), (3, 2, 3), (2, 2, 3), (1, 2, 3)]),
        ((2, 5, 1), (2, 1, 1), [(2, 5, 1), (2, 4, 1), (2, 3, 1), (2, 2, 1), (2, 1, 1)]),
        # a diagonal through cell corners: the cells it only touches at a point are skipped
        ((0, 0, 0), (2, 2, 0), [(0, 0, 0), (1, 1, 0), (2, 2, 0)]),
        ((0, 0, 0), (3, 3, 3), [(0, 0, 0), (1, 1, 1), (2, 2, 2), (3, 3, 3)]),
        ((3, 3, 3), (1, 1, 1), [(3, 3, 3), (2, 2, 2), (1, 1, 1)]),
        # a diagonal off the corners: slope 1/2 crosses x at t = 1/4, y at 1/2, x at 3/4
        ((0, 0, 0), (2, 1, 0), [(0, 0, 0), (1, 0, 0), (1, 1, 0), (2, 1, 0)]),
        # starts on a face: the cell it goes into; ends on a face: the cell it comes from
        ((0.5, 2, 3), (3, 2, 3), [(1, 2, 3), (2, 2, 3), (3, 2, 3)]),
        ((0.5, 2, 3), (0, 2, 3), [(0, 2, 3)]),
        ((0, 2, 3), (2.5, 2, 3), [(0, 2, 3), (1, 2, 3), (2, 2, 3)]),
        ((3, 2, 3), (0.5, 2, 3), [(3, 2, 3), (2, 2, 3), (1, 2, 3)]),
        # clipped to the grid: leaving it, entering it, missing it, zero length
        ((6, 2, 3), (12, 2, 3), [(6, 2, 3), (7, 2, 3)]),
        ((-4, 1, 1), (1, 1, 1), [(0, 1, 1), (1, 1, 1)]),
        ((-4, 1, 1), (-1, 1, 1), []),
        ((1, -3, 1), (1, -3, 4), []),
        ((2, 2, 2), (2, 2, 2), []),
    ],
)
def test_traversal_known_answers(start, end, expected):
    assert walk(centre(*start), centre(*end)) == expected


@st.composite
def segments(draw):
    shape = tuple(draw(st.integers(1, 7)) for _ in range(3))
    cell = draw(st.floats(0.05, 2.0))
    origin = np.array([draw(st.floats(-5, 5)) for _ in range(3)])
    unit = st.floats(1e-3, 1 - 1e-3)
    u0 = np.array([draw(unit) * n for n in shape])
    u1 = np.array([draw(unit) * n for n in shape])
    return shape, cell, origin, u0, u1


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(segments())
def test_traversal_steps_to_neighbours_and_ends_in_the_end_cell(case):
    shape, cell, origin, u0, u1 = case
    a, b = origin + cell * (u0 - 0.5), origin + cell * (u1 - 0.5)
    cells = traverse(a, b, shape, cell, origin)
    u0, u1 = (a - origin) / cell + 0.5, (b - origin) / cell + 0.5  # as the kernel sees them
    if np.abs(u1 - u0).max() < 1e-9:
        return
    assert len(cells) >= 1
    assert ((cells >= 0) & (cells < np.array(shape))).all()
    tol = 1e-9 * (1 + np.abs(u0).max() + np.abs(u1).max())
    assert ((cells[0] - tol <= u0) & (u0 <= cells[0] + 1 + tol)).all()
    assert ((cells[-1] - tol <= u1) & (u1 <= cells[-1] + 1 + tol)).all()
    steps = np.abs(np.diff(cells, axis=0))
    assert (steps.max(axis=1, initial=1) == 1).all()  # each cell a 26-neighbour of the last
    assert len(as_set(cells)) == len(cells)
    if (np.abs(u1 - u0) > 1e-6).all():  # the slab oracle needs every axis to move
        overlap = slab_overlap(u0, u1, all_cells(shape))
        grid = all_cells(shape)
        assert as_set(grid[overlap > tol]) <= as_set(cells) <= as_set(grid[overlap > -tol])


# -- MuJoCo scans of a known scene ---------------------------------------------------------
SCENE = Scene(
    workspace=(2.0, 2.0, 1.0),
    delta=0.1,
    start=(0.1, 0.1, 0.1),
    goal=(1.9, 1.9, 0.9),
    obstacles=(
        Box(center=(1.23, 0.61, 0.47), size=(0.34, 0.42, 0.56)),
        Cylinder(center=(0.58, 1.37, 0.5), radius=0.17, height=0.8),
    ),
)
SENSOR = np.array([0.9137, 1.0421, 0.5173])
MAX_RANGE = 1.5


def analytic_range(origin: np.ndarray, d: np.ndarray, obstacles) -> float:
    """Distance along ``d`` to the first of the scene's obstacles, by hand (inf: none)."""
    best = np.inf
    for ob in obstacles:
        c = np.asarray(ob.center)
        if isinstance(ob, Box):
            h = np.asarray(ob.half_extents)
            t1, t2 = (c - h - origin) / d, (c + h - origin) / d
            near, far = np.minimum(t1, t2).max(), np.maximum(t1, t2).min()
            if near <= far and near >= 0:
                best = min(best, near)
            continue
        r, half = ob.radius, ob.height / 2
        p = origin - c
        qa, qb, qc = (
            d[0] ** 2 + d[1] ** 2,
            2 * (p[0] * d[0] + p[1] * d[1]),
            p[0] ** 2 + p[1] ** 2 - r**2,
        )
        disc = qb**2 - 4 * qa * qc
        if disc >= 0:
            for t in ((-qb - disc**0.5) / (2 * qa), (-qb + disc**0.5) / (2 * qa)):
                if t >= 0 and abs(p[2] + t * d[2]) <= half:
                    best = min(best, t)
        for cap in (-half, half):
            t = (cap - p[2]) / d[2]
            if t >= 0 and np.hypot(p[0] + t * d[0], p[1] + t * d[1]) <= r:
                best = min(best, t)
    return best


@pytest.fixture(scope="module")
def scan():
    world = World(SCENE)
    directions = sphere_directions(1000)
    readings = mujoco_scan(world, SENSOR, directions, MAX_RANGE)
    truth = np.array([analytic_range(SENSOR, d, SCENE.obstacles) for d in directions])
    return world, readings, truth


def _map() -> OccupancyMap:
    lattice = Lattice.over(SCENE.workspace, SCENE.delta)
    return OccupancyMap(lattice.shape, lattice.delta, lattice.origin)


def _expected(truth: np.ndarray, directions: np.ndarray, omap: OccupancyMap):
    """Occupied cells (those holding an analytic hit point) and the strict and loose sets of
    cells some ray segment crosses (slab oracle, per cell box)."""
    reach = np.minimum(truth, MAX_RANGE)
    ends = SENSOR + reach[:, None] * directions
    u_ends = (ends - omap.origin) / omap.cell + 0.5
    returned = truth <= MAX_RANGE
    # no analytic hit point sits on a cell face, so "the cell holding it" is unambiguous
    frac = np.abs(u_ends[returned] - np.rint(u_ends[returned]))
    assert frac.min() > 1e-6
    hit_cells = np.floor(u_ends[returned]).astype(int)
    inside = ((hit_cells >= 0) & (hit_cells < omap.shape)).all(axis=1)
    occupied = as_set(hit_cells[inside])
    grid = all_cells(omap.shape)
    u0 = (SENSOR - omap.origin) / omap.cell + 0.5
    strict, loose = set(), set()
    for u1 in u_ends:
        overlap = slab_overlap(u0, u1, grid)
        strict |= as_set(grid[overlap > 1e-9])
        loose |= as_set(grid[overlap > -1e-9])
    return occupied, strict, loose


def test_mujoco_ranges_equal_the_analytic_ranges(scan):
    _, (_, _, distances, hit), truth = scan
    np.testing.assert_array_equal(hit, truth <= MAX_RANGE)
    np.testing.assert_allclose(distances[hit], truth[hit], atol=1e-9)
    assert 150 < hit.sum() < len(hit) - 150  # both obstacles seen, and open sky too


def test_map_marks_exactly_the_cells_the_rays_hit_and_cross(scan):
    _, readings, truth = scan
    omap = _map()
    omap.update(*readings, MAX_RANGE)
    occupied, strict, loose = _expected(truth, readings[1], omap)
    assert as_set(np.argwhere(omap.occupied)) == occupied
    assert len(occupied) > 50
    free = as_set(np.argwhere(omap.free))
    assert strict - occupied <= free <= loose - occupied
    assert len(free) > 500
    assert omap.hits.sum() == (truth <= MAX_RANGE).sum()  # every hit point is in the grid


@pytest.mark.parametrize("which", ["sensor origin", "map origin"])
def test_a_map_fed_an_offset_origin_is_caught(scan, which):
    _, (origin, directions, distances, hit), truth = scan
    shift = np.array([0.031, -0.027, 0.019])
    omap = _map()
    if which == "map origin":
        omap = OccupancyMap(omap.shape, omap.cell, omap.origin + shift)
        reference = _map()
    else:
        reference = omap
        origin = origin + shift
    omap.update(origin, directions, distances, hit, MAX_RANGE)
    occupied, _, _ = _expected(truth, directions, reference)
    wrong = as_set(np.argwhere(omap.occupied)) ^ occupied
    assert len(wrong) > 20


def test_a_hit_on_a_cell_face_occupies_the_cell_beyond_it():
    omap = OccupancyMap(SHAPE, CELL, ORIGIN)
    # along +x from the centre of cell 0 to the face between cells 2 and 3, and along -x
    # from the centre of cell 7 to the face between cells 5 and 4
    rays = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    for start, direction in ((centre(0, 1, 1), rays[0]), (centre(7, 4, 3), rays[1])):
        omap.update(start, direction[None], np.array([2.5 * CELL]), np.array([True]), 10.0)
    assert as_set(np.argwhere(omap.occupied)) == {(3, 1, 1), (4, 4, 3)}
    assert as_set(np.argwhere(omap.free)) == {(0, 1, 1), (1, 1, 1), (2, 1, 1), (7, 4, 3),
                                             (6, 4, 3), (5, 4, 3)}  # fmt: skip


@pytest.mark.parametrize("short", [0.0, 1e-9, 1e-12])
def test_a_hit_a_rounding_short_of_a_face_still_occupies_the_cell_beyond(short):
    # a lattice-aligned wall: MuJoCo's range to a face is only known to rounding
    omap = OccupancyMap(SHAPE, CELL, ORIGIN)
    omap.update(centre(0, 1, 1), np.array([[1.0, 0, 0]]), np.array([2.5 * CELL - short]),
                np.array([True]), 10.0)  # fmt: skip
    assert as_set(np.argwhere(omap.occupied)) == {(3, 1, 1)}
    assert as_set(np.argwhere(omap.free)) == {(0, 1, 1), (1, 1, 1), (2, 1, 1)}
    omap.update(centre(0, 3, 1), np.array([[1.0, 0, 0]]), np.array([2.5 * CELL - 1e-5]),
                np.array([True]), 10.0)  # fmt: skip
    assert (2, 3, 1) in as_set(np.argwhere(omap.occupied))  # 4e-5 cell short: this cell


def test_a_ray_without_return_frees_its_cells_up_to_max_range():
    omap = OccupancyMap(SHAPE, CELL, ORIGIN)
    omap.update(centre(0, 2, 2), np.array([[1.0, 0, 0]]), np.array([7.0]), np.array([False]),
                3.1 * CELL)  # fmt: skip
    assert not omap.occupied.any()
    assert as_set(np.argwhere(omap.free)) == {(0, 2, 2), (1, 2, 2), (2, 2, 2), (3, 2, 2)}
    assert omap.unknown.sum() == np.prod(SHAPE) - 4


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("origin", {"origin": [0.0, 0.0]}),
        ("directions", {"directions": np.ones((2, 2))}),
        ("directions", {"directions": np.ones((2, 3))}),
        ("distances", {"distances": np.array([0.1, np.nan])}),
        ("distances", {"distances": np.array([0.1, -0.1])}),
        ("hit", {"hit": np.array([1, 0])}),
        ("max_range", {"max_range": 0.0}),
    ],
)
def test_a_malformed_scan_names_its_field(field, kwargs):
    args = {
        "origin": centre(1, 1, 1),
        "directions": np.array([[1.0, 0, 0], [0, 1.0, 0]]),
        "distances": np.array([0.1, 0.2]),
        "hit": np.array([True, False]),
        "max_range": 1.0,
    } | kwargs
    with pytest.raises(ValueError, match=f"^{field}"):
        OccupancyMap(SHAPE, CELL, ORIGIN).update(**args)


# -- inflation and the edge table -----------------------------------------------------------
@pytest.mark.parametrize(
    ("radius", "count"),
    [(0.0, 1), (0.049, 1), (0.05, 7), (0.075, 19), (0.09, 27), (0.15, 33), (0.158, 33)],
)
def test_inflation_known_answers(radius, count):
    # cell 0.1: the face neighbours' boxes are 0.05 from the centre, edge neighbours'
    # 0.0707, corner neighbours' 0.0866, (2, 0, 0)'s 0.15 and (2, 1, 0)'s 0.158
    omap = OccupancyMap((7, 7, 7), 0.1, (0, 0, 0))
    omap.hits[3, 3, 3] = 1
    blocked = omap.inflated(radius)
    assert blocked.sum() == count == len(inflation_offsets(radius, 0.1))
    assert blocked[3, 3, 3]
    if count == 7:
        assert as_set(np.argwhere(blocked) - 3) == {(0, 0, 0)} | as_set(THESIS_MOVES)


def test_inflation_stops_at_the_grid_border():
    omap = OccupancyMap((3, 1, 2), 0.1, (0, 0, 0))
    omap.hits[0, 0, 0] = 1
    assert as_set(np.argwhere(omap.inflated(0.05))) == {(0, 0, 0), (1, 0, 0), (0, 0, 1)}
    assert omap.inflated(5.0).all()


def _box_distance(c: np.ndarray, occupied: np.ndarray) -> float:
    """Distance (cells) from point ``c`` (cell-index coordinates) to the nearest occupied box."""
    gap = np.maximum(np.abs(c - occupied) - 0.5, 0.0)
    return float(np.sqrt((gap**2).sum(axis=1)).min())


@pytest.mark.parametrize("radius", [0.0, 0.05, 0.12])
def test_edge_table_follows_the_documented_rule(radius):
    rng = np.random.default_rng(5)
    omap = OccupancyMap((6, 5, 4), 0.1, (0.3, -0.2, 1.0))
    omap.hits[rng.random(omap.shape) < 0.08] = 1
    omap.passes[rng.random(omap.shape) < 0.5] = 1  # seen-free cells change nothing
    occupied = np.argwhere(omap.occupied)
    edges = omap.edge_free(radius)
    r = radius / omap.cell
    free_cells = 0
    for c in all_cells(omap.shape):
        for k, move in enumerate(THESIS_MOVES):
            t = c + move
            inside = bool(((t >= 0) & (t < omap.shape)).all())
            want = inside and _box_distance(c, occupied) > r and _box_distance(t, occupied) > r
            assert edges[(*c, k)] == want, (c, k)
            free_cells += want
            if want:  # and the swept segment between the centres keeps its distance
                s = np.linspace(0, 1, 11)[:, None]
                assert min(_box_distance(p, occupied) for p in c + s * move) > r
    assert 0 < free_cells < edges.size


def test_unknown_cells_plan_as_free():
    omap = OccupancyMap((4, 4, 4), 0.1, (0, 0, 0))
    assert omap.unknown.all()
    edges = omap.edge_free(0.05)
    assert edges[1, 1, 1].all() and not edges[3, 3, 3, 0] and not edges[0, 0, 0, 5]
