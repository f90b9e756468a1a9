"""Path post-processing: shortcut smoothing and densification of polylines.

References:
    R. Geraerts, M. H. Overmars, "Creating high-quality paths for motion planning",
    IJRR 26(8), 2007 (random and greedy shortcutting).
    K. Hauser, V. Ng-Thow-Hing, "Fast smoothing of manipulator trajectories using
    optimal bounded-acceleration shortcuts", ICRA 2010 (shortcuts between random
    points on the path, not only between vertices).

Validity of a shortcut is decided either by an exact ``segment_valid(a, b)`` the
caller trusts (e.g. the MuJoCo World's swept ``segment_free``), or by a point test
``is_valid(x)`` sampled along the segment at points at most ``resolution`` apart,
both endpoints included (:func:`sampled_segment_checker`). The input path is assumed
valid; every replaced stretch is a straight chord, so by the triangle inequality the
result is never longer, and the first and last waypoints are kept exactly.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np

__all__ = [
    "densify",
    "path_length",
    "sampled_segment_checker",
    "shortcut_greedy",
    "shortcut_random",
]

PointValidity = Callable[[np.ndarray], bool]
SegmentValidity = Callable[[np.ndarray, np.ndarray], bool]


def path_length(path: np.ndarray) -> float:
    """Euclidean length of an ``(N, d)`` polyline (0 for fewer than 2 points)."""
    p = np.asarray(path, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def sampled_segment_checker(is_valid: PointValidity, resolution: float) -> SegmentValidity:
    """``segment_valid(a, b)`` from a point test sampled at most ``resolution`` apart.

    Checks ``ceil(|b - a| / resolution) + 1`` evenly spaced points, endpoints
    included. Like any sampled check it can clip an obstacle corner by up to
    ``resolution / 2``; inflate obstacles by that much if it matters.
    """
    if not resolution > 0:
        raise ValueError(f"resolution must be > 0, got {resolution}")

    def segment_valid(a: np.ndarray, b: np.ndarray) -> bool:
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution))
        return all(is_valid(a + (b - a) * (i / n)) for i in range(n + 1))

    return segment_valid


def _checker(
    segment_valid: SegmentValidity | None,
    is_valid: PointValidity | None,
    resolution: float | None,
) -> SegmentValidity:
    if segment_valid is not None:
        if is_valid is not None:
            raise ValueError("give either segment_valid or is_valid + resolution, not both")
        return segment_valid
    if is_valid is None or resolution is None:
        raise ValueError("need segment_valid, or is_valid together with resolution")
    return sampled_segment_checker(is_valid, resolution)


def _as_path(path: np.ndarray) -> np.ndarray:
    p = np.array(path, dtype=float)
    if p.ndim != 2 or len(p) == 0:
        raise ValueError(f"path must be a non-empty (N, d) array, got shape {p.shape}")
    return p


def densify(path: np.ndarray, resolution: float) -> np.ndarray:
    """Insert evenly spaced points so consecutive waypoints are <= ``resolution`` apart.

    Args:
        path: ``(N, d)`` waypoints.
        resolution: largest allowed spacing, in the path's units (> 0).

    Returns:
        ``(M, d)`` float array, ``M >= N``, containing every input waypoint in order
        (each segment is split into ``ceil(length / resolution)`` equal parts).
    """
    if not resolution > 0:
        raise ValueError(f"resolution must be > 0, got {resolution}")
    p = _as_path(path)
    pieces = [p[:1]]
    for a, b in itertools.pairwise(p):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / resolution))
        t = np.arange(1, n + 1, dtype=float)[:, None] / n
        seg = a + (b - a) * t
        seg[-1] = b  # exact vertex, no rounding drift
        pieces.append(seg)
    return np.concatenate(pieces)


def shortcut_greedy(
    path: np.ndarray,
    *,
    segment_valid: SegmentValidity | None = None,
    is_valid: PointValidity | None = None,
    resolution: float | None = None,
) -> np.ndarray:
    """Deterministic shortcutting: from each kept vertex jump to the farthest
    later vertex that is reachable by a valid straight segment.

    Args:
        path: ``(N, d)`` valid polyline.
        segment_valid / is_valid + resolution: the validity test (see module doc).

    Returns:
        ``(K, d)`` float array, ``K <= N``: a subsequence of the input's vertices with
        the same first and last waypoint, never longer. Costs ``O(N^2)`` segment
        checks in the worst case.
    """
    check = _checker(segment_valid, is_valid, resolution)
    p = _as_path(path)
    keep = [0]
    i = 0
    while i < len(p) - 1:
        j = len(p) - 1
        while j > i + 1 and not check(p[i], p[j]):
            j -= 1
        keep.append(j)
        i = j
    return p[keep]


def shortcut_random(
    path: np.ndarray,
    rng: np.random.Generator,
    *,
    iterations: int = 200,
    segment_valid: SegmentValidity | None = None,
    is_valid: PointValidity | None = None,
    resolution: float | None = None,
) -> np.ndarray:
    """Random shortcutting between points anywhere on the path.

    Each iteration draws two arc-length positions uniformly on the current path; if
    the straight segment between them is valid and shorter than the stretch it
    replaces, that stretch is replaced by it.

    Args:
        path: ``(N, d)`` valid polyline.
        rng: the only source of randomness (same generator state, same result).
        iterations: number of attempted shortcuts.
        segment_valid / is_valid + resolution: the validity test (see module doc).

    Returns:
        ``(K, d)`` float array with the same first and last waypoint, never longer.
    """
    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    check = _checker(segment_valid, is_valid, resolution)
    original = _as_path(path)
    p = original
    for _ in range(iterations):
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        total = float(seg.sum())
        if len(p) < 3 or total <= 0:
            break
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s1, s2 = np.sort(rng.uniform(0.0, total, size=2))
        i1 = min(int(np.searchsorted(cum, s1, side="right")) - 1, len(seg) - 1)
        i2 = min(int(np.searchsorted(cum, s2, side="right")) - 1, len(seg) - 1)
        if i1 == i2:
            continue  # both on one straight segment: nothing to gain
        a = p[i1] + (p[i1 + 1] - p[i1]) * ((s1 - cum[i1]) / seg[i1] if seg[i1] > 0 else 0.0)
        b = p[i2] + (p[i2 + 1] - p[i2]) * ((s2 - cum[i2]) / seg[i2] if seg[i2] > 0 else 0.0)
        if float(np.linalg.norm(b - a)) >= (s2 - s1) - 1e-12:
            continue
        if not check(a, b):
            continue
        # Drop duplicate points where a or b coincides with an existing vertex.
        middle = [
            q
            for q, dup in ((a, np.array_equal(a, p[i1])), (b, np.array_equal(b, p[i2 + 1])))
            if not dup
        ]
        p = np.vstack([p[: i1 + 1], *[m[None] for m in middle], p[i2 + 1 :]])
    # Guard against float drift on paths that were already (nearly) straight.
    return p if path_length(p) <= path_length(original) else original
