"""3-D voxel traversal of a segment (Amanatides & Woo), compiled with numba.

Reference:
    J. Amanatides, A. Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing",
    Eurographics 1987.

Grid model. Cell ``(i, j, k)`` of a grid of step ``cell`` (m) whose cell ``(0, 0, 0)`` is
centred at ``origin`` is the closed box ``origin + cell * ([i, j, k] + [-1/2, 1/2])``.
The kernels work in *cell units* ``u = (p - origin) / cell + 1/2``, where cell ``c``
is the unit box ``[c, c + 1]`` and ``floor(u)`` is the cell holding ``u``.

What a segment traverses: the cells whose box the segment crosses over a positive
length, in order from ``start`` to ``end``, clipped to the grid. So

* a segment that passes exactly through an edge or a corner of the grid (touching the
  cells around it only at a point) steps every tied axis at once and skips those cells;
  consecutive cells are then 26-neighbours rather than face neighbours;
* a segment that starts (ends) exactly on a face starts (ends) in the cell on the side it
  goes into (comes from); an axis the segment does not move along takes ``floor``;
* the crossing parameters are recomputed from ``start`` at every step (no running sums),
  so a face the end point lies on exactly is never stepped across by rounding;
* a zero-length segment traverses no cell.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def entered_cell(u: np.ndarray, d: np.ndarray, out: np.ndarray) -> None:
    """The cell a segment of direction ``d`` occupies just after it passes ``u`` (cell units).

    On a face, the cell beyond it along ``d``; off faces (or along an axis ``d`` does not
    move on), ``floor(u)``. Writes the three indices into ``out`` (int64).
    """
    for a in range(3):
        out[a] = math.ceil(u[a]) - 1 if d[a] < 0.0 else math.floor(u[a])


@numba.njit(cache=True)
def walk(u0: np.ndarray, u1: np.ndarray, shape: np.ndarray, out: np.ndarray) -> int:
    """The cells the segment ``u0 -> u1`` (cell units) traverses inside ``shape``, in order.

    Writes them as rows of ``out`` (int64, at least ``shape.sum() + 3`` rows) and returns
    how many. See the module docstring for which cells count.
    """
    d = u1 - u0
    if d[0] == 0.0 and d[1] == 0.0 and d[2] == 0.0:
        return 0  # a point crosses no cell over a positive length
    t_lo, t_hi = 0.0, 1.0
    for a in range(3):
        if d[a] == 0.0:
            if u0[a] < 0.0 or u0[a] >= shape[a]:
                return 0  # runs outside the grid (or along its far face) on this axis
        else:
            ta = (0.0 - u0[a]) / d[a]
            tb = (shape[a] - u0[a]) / d[a]
            if ta > tb:
                ta, tb = tb, ta
            t_lo = max(t_lo, ta)
            t_hi = min(t_hi, tb)
    if not t_lo < t_hi:
        return 0  # misses the grid, or has zero length
    cell = np.empty(3, np.int64)
    entered_cell(u0 + t_lo * d if t_lo > 0.0 else u0, d, cell)
    for a in range(3):  # an entry point computed from t_lo may round just outside
        cell[a] = min(max(cell[a], 0), shape[a] - 1)
    t_cross = np.empty(3, np.float64)
    n = 0
    while True:
        out[n, 0], out[n, 1], out[n, 2] = cell[0], cell[1], cell[2]
        n += 1
        t_next = math.inf
        for a in range(3):
            if d[a] > 0.0:
                t_cross[a] = (cell[a] + 1 - u0[a]) / d[a]
            elif d[a] < 0.0:
                t_cross[a] = (cell[a] - u0[a]) / d[a]
            else:
                t_cross[a] = math.inf
            t_next = min(t_next, t_cross[a])
        if t_next >= t_hi:
            return n
        for a in range(3):
            if t_cross[a] == t_next:
                cell[a] += 1 if d[a] > 0.0 else -1
            if cell[a] < 0 or cell[a] >= shape[a]:
                return n  # left the grid by rounding before t_hi said so


def to_cell_units(points: np.ndarray, cell: float, origin: np.ndarray) -> np.ndarray:
    """World points (m, ``(..., 3)``) in cell units: ``(p - origin) / cell + 1/2``."""
    return (np.asarray(points, dtype=np.float64) - origin) / cell + 0.5


def traverse(
    start: np.ndarray,
    end: np.ndarray,
    shape: tuple[int, int, int],
    cell: float,
    origin: np.ndarray,
) -> np.ndarray:
    """The cells the segment ``start -> end`` (m) traverses, in order -> int64 ``(N, 3)``.

    ``shape`` is the grid's cell count per axis, ``cell`` its step (m), ``origin`` the
    centre (m) of cell ``(0, 0, 0)``. See the module docstring for which cells count.
    """
    origin = np.asarray(origin, dtype=np.float64)
    grid = np.asarray(shape, dtype=np.int64)
    u0 = to_cell_units(np.reshape(start, 3), cell, origin)
    u1 = to_cell_units(np.reshape(end, 3), cell, origin)
    out = np.empty((int(grid.sum()) + 3, 3), np.int64)
    return out[: walk(u0, u1, grid, out)].copy()
