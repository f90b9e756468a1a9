"""Shortcut smoothing and densify: shorter, still valid, endpoints kept."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.astar import astar
from planners.smoothing import (
    densify,
    path_length,
    sampled_segment_checker,
    shortcut_greedy,
    shortcut_random,
)

CIRCLES = np.array([[0.5, 0.5, 0.2], [0.2, 0.75, 0.1], [0.8, 0.3, 0.12]])  # x, y, r (m)
RES = 0.004


def free(p: np.ndarray, margin: float = 0.0) -> np.ndarray:
    p = np.atleast_2d(p)
    d = np.hypot(p[:, None, 0] - CIRCLES[:, 0], p[:, None, 1] - CIRCLES[:, 1])
    return np.all(d > CIRCLES[:, 2] + margin, axis=1)


def valid(x: np.ndarray) -> bool:
    return bool(free(x, RES / 2)[0])


def segment_clear(a: np.ndarray, b: np.ndarray) -> bool:
    """Exact segment-vs-circle test (closest point of the segment to each centre)."""
    ab = b - a
    for cx, cy, r in CIRCLES:
        c = np.array([cx, cy])
        t = 0.0 if not ab.any() else np.clip((c - a) @ ab / (ab @ ab), 0.0, 1.0)
        if np.linalg.norm(a + t * ab - c) <= r:
            return False
    return True


@pytest.fixture(scope="module")
def grid_path() -> np.ndarray:
    """A staircase A* path on a 2 cm lattice, valid for the continuous circles."""
    cell = 0.02
    centers = (np.arange(50) + 0.5) * cell
    xx, yy = np.meshgrid(centers, centers, indexing="ij")
    pts = np.stack([xx.ravel(), yy.ravel()], axis=1)
    # conservative raster: a cell is blocked if the circle (plus margin) reaches it
    occ = ~free(pts, cell * math.sqrt(2) / 2 + RES).reshape(50, 50)
    res = astar(occ, (1, 1), (48, 48), connectivity=8)
    assert res.success
    path = (res.path + 0.5) * cell
    assert free(densify(path, 0.001), RES / 2).all()
    return path


def assert_valid(path: np.ndarray) -> None:
    assert free(densify(path, 0.001)).all()


def test_greedy_shortens_and_stays_valid(grid_path):
    out = shortcut_greedy(grid_path, is_valid=valid, resolution=RES)
    np.testing.assert_array_equal(out[0], grid_path[0])
    np.testing.assert_array_equal(out[-1], grid_path[-1])
    assert path_length(out) < 0.97 * path_length(grid_path)
    assert len(out) < len(grid_path) / 4
    assert_valid(out)
    np.testing.assert_array_equal(out, shortcut_greedy(grid_path, is_valid=valid, resolution=RES))


def test_greedy_with_exact_segment_check(grid_path):
    out = shortcut_greedy(grid_path, segment_valid=segment_clear)
    assert path_length(out) < 0.97 * path_length(grid_path)
    assert all(segment_clear(a, b) for a, b in itertools.pairwise(out))


def test_random_shortcuts_shorten_and_are_seeded(grid_path):
    out = shortcut_random(
        grid_path, np.random.default_rng(0), iterations=300, is_valid=valid, resolution=RES
    )
    np.testing.assert_array_equal(out[0], grid_path[0])
    np.testing.assert_array_equal(out[-1], grid_path[-1])
    assert path_length(out) < 0.97 * path_length(grid_path)
    assert_valid(out)
    same = shortcut_random(
        grid_path, np.random.default_rng(0), iterations=300, is_valid=valid, resolution=RES
    )
    np.testing.assert_array_equal(out, same)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), iterations=st.integers(0, 60))
def test_random_shortcuts_never_longer(seed, iterations):
    rng = np.random.default_rng(seed)
    # a random valid-by-construction zigzag in free space (no obstacles)
    path = np.cumsum(rng.normal(size=(12, 3)), axis=0)
    out = shortcut_random(path, rng, iterations=iterations, segment_valid=lambda a, b: True)
    assert path_length(out) <= path_length(path) + 1e-12
    np.testing.assert_array_equal(out[[0, -1]], path[[0, -1]])
    if iterations >= 40:
        assert path_length(out) < path_length(path)


def test_blocked_everywhere_leaves_path_unchanged(grid_path):
    out = shortcut_greedy(grid_path, segment_valid=lambda a, b: False)
    np.testing.assert_array_equal(out, grid_path)
    out = shortcut_random(grid_path, np.random.default_rng(1), segment_valid=lambda a, b: False)
    np.testing.assert_array_equal(out, grid_path)


@settings(max_examples=40, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=1, max_size=8),
    res=st.floats(0.05, 2.0),
)
def test_densify_spacing(pts, res):
    path = np.array(pts, dtype=float)
    out = densify(path, res)
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert np.all(steps <= res * (1 + 1e-9))
    assert path_length(out) == pytest.approx(path_length(path), rel=1e-9, abs=1e-9)
    # every input vertex survives, in order, first and last at the ends
    at = 0
    for i, p in enumerate(path):
        hits = np.flatnonzero(np.all(out[at:] == p, axis=1))
        assert len(hits), f"vertex {i} lost"
        at += int(hits[0]) + (1 if i < len(path) - 1 else 0)
    np.testing.assert_array_equal(out[[0, -1]], path[[0, -1]])


def test_sampled_checker_checks_endpoints_and_spacing():
    seen = []
    check = sampled_segment_checker(lambda x: seen.append(x.copy()) or True, 0.1)
    assert check(np.array([0.0, 0.0]), np.array([1.0, 0.0]))
    xs = np.array(seen)[:, 0]
    assert xs[0] == 0.0 and xs[-1] == 1.0 and np.diff(xs).max() <= 0.1 + 1e-12
    blocked_end = sampled_segment_checker(lambda x: x[0] < 1.0, 0.1)
    assert not blocked_end(np.array([0.0, 0.0]), np.array([1.0, 0.0]))


def test_checker_arguments_are_validated(grid_path):
    with pytest.raises(ValueError, match="need segment_valid"):
        shortcut_greedy(grid_path)
    with pytest.raises(ValueError, match="not both"):
        shortcut_greedy(grid_path, segment_valid=segment_clear, is_valid=valid, resolution=RES)
    with pytest.raises(ValueError, match="resolution"):
        densify(grid_path, 0.0)
