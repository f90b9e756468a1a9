"""Moves on N-d occupancy grids: connectivities, move sets, corner checks, heuristic weights.

The grid model is :mod:`planners.astar`'s (see its docstring): a move changes ``k``
coordinates by +-1 each and costs ``sqrt(k)`` or 1; without corner cutting it needs
its axis-aligned intermediate cells free. These are the pieces the search and its
callers share (``sim.uav.planning`` checks swept segments with :func:`intermediate_cells`).
"""

from __future__ import annotations

import itertools
import math
from enum import StrEnum

import numpy as np


class GridCost(StrEnum):
    """Cost of one grid move."""

    EUCLIDEAN = "euclidean"  # sqrt(number of changed coordinates), in cells
    UNIT = "unit"  # every move costs 1


def valid_connectivities(ndim: int) -> tuple[int, ...]:
    """Connectivities accepted for a ``ndim``-dimensional grid (e.g. ``(4, 8)`` in 2-D)."""
    if ndim < 1:
        raise ValueError(f"grid dimension must be >= 1, got {ndim}")
    values = {2 * ndim, 3**ndim - 1}
    if ndim == 3:
        values.add(18)
    return tuple(sorted(values))


def max_changed(ndim: int, connectivity: int) -> int:
    """Largest number of coordinates one move may change (the ``k`` above)."""
    if connectivity not in valid_connectivities(ndim):
        raise ValueError(
            f"connectivity {connectivity} is invalid for a {ndim}-D grid; "
            f"use one of {valid_connectivities(ndim)}"
        )
    counts = {
        sum(math.comb(ndim, j) * 2**j for j in range(1, k + 1)): k for k in range(1, ndim + 1)
    }
    return counts[connectivity]


def grid_moves(
    ndim: int, connectivity: int, cost: GridCost | str = GridCost.EUCLIDEAN
) -> tuple[np.ndarray, np.ndarray]:
    """The move set of a connectivity, in a fixed (lexicographic) order.

    Returns:
        ``(offsets, costs)``: ``(M, ndim)`` int64 cell offsets in {-1, 0, 1} and their
        ``(M,)`` float64 costs in cells. ``M == connectivity``.
    """
    k = max_changed(ndim, connectivity)
    cost = GridCost(cost)
    moves = [m for m in itertools.product((-1, 0, 1), repeat=ndim) if 0 < np.count_nonzero(m) <= k]
    offsets = np.array(moves, dtype=np.int64)
    changed = np.count_nonzero(offsets, axis=1)
    costs = np.sqrt(changed) if cost is GridCost.EUCLIDEAN else np.ones(len(moves))
    return offsets, costs.astype(np.float64)


def intermediate_cells(move: np.ndarray) -> list[np.ndarray]:
    """Cells obtained by zeroing a non-empty proper subset of the move's non-zeros."""
    nz = np.flatnonzero(move)
    cells = []
    for r in range(1, len(nz)):
        for subset in itertools.combinations(nz, r):
            cell = move.copy()
            cell[list(subset)] = 0
            cells.append(cell)
    return cells


def heuristic_weights(ndim: int, k: int, cost: GridCost) -> tuple[np.ndarray, float]:
    """``(w, alpha)`` of ``h = max(w . sorted_desc(|dx|), alpha * L1)`` (see module doc)."""
    w = np.zeros(ndim)
    if cost is GridCost.UNIT:
        w[0] = 1.0
        return w, 1.0 / k
    if k == 1:
        return np.ones(ndim), 0.0
    if k == ndim:
        j = np.arange(1, ndim + 1)
        return np.sqrt(j) - np.sqrt(j - 1), 0.0
    # Only 3-D 18-connectivity reaches here (see valid_connectivities).
    w[0] = 1.0
    w[1:] = math.sqrt(2.0) - 1.0
    return w, 1.0 / math.sqrt(2.0)
