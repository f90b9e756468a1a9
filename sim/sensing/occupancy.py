"""An online 3-D occupancy map built from range readings, and its lattice edge table.

:class:`OccupancyMap` covers a regular grid of cells (cell ``(0, 0, 0)`` centred at
``origin``, step ``cell``; see :mod:`sim.sensing.voxel_traversal` for the cell boxes).
Each :meth:`OccupancyMap.update` takes one scan -- a sensor origin, unit ray directions,
distances and hit flags, as ``mj_multiRay`` or ``rangefinder`` sensors give them -- and

* counts a **hit** in the cell that holds each hit point ``origin + distance * direction``.
  A hit point on a cell face belongs to the cell beyond it, the one the ray goes on into:
  the obstacle is on that side of its surface. The range of a surface that lies on a face
  (a wall aligned with the lattice) is only known to rounding, so the point is looked up
  :data:`HIT_NUDGE` (1e-6 cell) further along the ray: a surface within that of a face
  counts beyond it, and the cell before it stays free;
* counts a **pass** in every cell the ray traverses before it (or up to ``max_range``
  when there is no return), by 3-D voxel traversal (Amanatides & Woo 1987); the hit cell
  itself is not passed.

A cell is *occupied* once it has a hit, *free* when it has passes and no hit, *unknown*
otherwise. Occupied is sticky: the world is static, and a ray that crosses a corner of a
hit cell without touching the obstacle in it says nothing against it. (Range noise would
need a probabilistic rule, e.g. log-odds over the same two counts.)

Planning (:meth:`OccupancyMap.edge_free`) is optimistic: unknown cells count as free.
"""

from __future__ import annotations

import numba
import numpy as np

from sim.core.lattice import THESIS_MOVES
from sim.sensing.voxel_traversal import entered_cell, to_cell_units, walk

#: a hit point is looked up this far (cells) past the surface along its ray, so that a
#: surface on a cell face (up to rounding of the range) lands in the cell beyond the face
HIT_NUDGE = 1e-6
#: a cell is within ``radius`` of a box when its distance is at most this much (cells) over
INFLATION_TOLERANCE = 1e-9


@numba.njit(cache=True)
def _integrate(
    hits: np.ndarray, passes: np.ndarray, u0: np.ndarray, ends: np.ndarray, hit: np.ndarray
) -> None:
    """Add one scan's hits and passes (cell units) to the int32 count grids in place."""
    shape = np.array(hits.shape, np.int64)
    cells = np.empty((shape.sum() + 3, 3), np.int64)
    target = np.empty(3, np.int64)
    for r in range(ends.shape[0]):
        u1 = ends[r]
        n = walk(u0, u1, shape, cells)
        if hit[r]:
            d = u1 - u0
            length = np.sqrt((d * d).sum())
            nudge = u1 + (HIT_NUDGE / length) * d if length > 0.0 else u1
            entered_cell(nudge, d, target)
            inside = True
            for a in range(3):
                inside = inside and 0 <= target[a] < shape[a]
            if inside:
                hits[target[0], target[1], target[2]] += 1
                if (
                    n > 0
                    and cells[n - 1, 0] == target[0]
                    and cells[n - 1, 1] == target[1]
                    and cells[n - 1, 2] == target[2]
                ):
                    n -= 1  # the hit lies inside the last cell traversed: not a pass
        for m in range(n):
            passes[cells[m, 0], cells[m, 1], cells[m, 2]] += 1


def _finite(value: object, shape: tuple[int, ...], what: str) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{what}: every entry must be finite")
    return array


def inflation_offsets(radius: float, cell: float) -> np.ndarray:
    """Offsets ``o`` (int64 ``(K, 3)``) of the cells whose box is within ``radius`` (m) of
    the centre of cell ``o`` away, i.e. ``cell * |max(|o| - 1/2, 0)| <= radius``."""
    if not radius >= 0 or not np.isfinite(radius):
        raise ValueError(f"radius: must be a finite number >= 0 m, got {radius}")
    reach = int(np.floor(radius / cell + 0.5 + INFLATION_TOLERANCE))
    axis = np.arange(-reach, reach + 1)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    gap = np.maximum(np.abs(grid) - 0.5, 0.0)
    within = np.sqrt((gap**2).sum(axis=1)) <= radius / cell + INFLATION_TOLERANCE
    return grid[within]


class OccupancyMap:
    """A 3-D occupancy grid filled online from range scans (see the module docstring).

    Args:
        shape: cells per axis ``(nx, ny, nz)``, array axis order x, y, z.
        cell: cell side (m).
        origin: world position (m) of the centre of cell ``(0, 0, 0)``. With a lattice's
            ``shape``, ``delta`` and ``origin``, each cell is centred on a lattice point.

    Attributes:
        hits, passes: int32 ``shape`` counts of hits in, and rays through, each cell.
    """

    def __init__(
        self, shape: tuple[int, int, int], cell: float, origin: np.ndarray | tuple
    ) -> None:
        dims = tuple(int(n) for n in np.reshape(shape, -1))
        if len(dims) != 3 or min(dims) < 1:
            raise ValueError(f"shape: expected three cell counts >= 1, got {shape!r}")
        if not (np.isfinite(cell) and cell > 0):
            raise ValueError(f"cell: must be a finite side > 0 m, got {cell}")
        self.shape: tuple[int, int, int] = (dims[0], dims[1], dims[2])
        self.cell = float(cell)
        self.origin = _finite(origin, (3,), "origin").copy()
        self.hits = np.zeros(self.shape, np.int32)
        self.passes = np.zeros(self.shape, np.int32)

    def reset(self) -> None:
        """Forget every reading (a new episode)."""
        self.hits[:] = 0
        self.passes[:] = 0

    @property
    def occupied(self) -> np.ndarray:
        """bool ``shape``: cells holding at least one hit point."""
        return self.hits > 0

    @property
    def free(self) -> np.ndarray:
        """bool ``shape``: cells some ray crossed and none hit."""
        return (self.passes > 0) & (self.hits == 0)

    @property
    def unknown(self) -> np.ndarray:
        """bool ``shape``: cells no ray has reached."""
        return (self.passes == 0) & (self.hits == 0)

    def index(self, points: np.ndarray) -> np.ndarray:
        """Cell of each point (m, ``(..., 3)``) -> int64 ``(..., 3)``; a point on a face
        belongs to the cell on its + side. Indices may lie outside ``shape``."""
        return np.floor(to_cell_units(points, self.cell, self.origin)).astype(np.int64)

    def update(
        self,
        origin: np.ndarray,
        directions: np.ndarray,
        distances: np.ndarray,
        hit: np.ndarray,
        max_range: float,
    ) -> None:
        """Add one scan.

        Args:
            origin: ``(3,)`` sensor position (m), the common start of every ray.
            directions: ``(R, 3)`` world-frame unit vectors.
            distances: ``(R,)`` ranges (m); where ``hit`` is False, the ray saw nothing
                up to ``max_range`` (its distance is read as ``max_range``).
            hit: ``(R,)`` bool, True where the ray returned from a surface.
            max_range: the sensor's range (m); longer distances are cut to it, and a
                "hit" beyond it is read as no return.

        Raises:
            ValueError: a malformed argument (named), or directions that are not unit.
        """
        sensor = _finite(origin, (3,), "origin")
        dirs = np.asarray(directions, dtype=np.float64)
        if dirs.ndim != 2 or dirs.shape[1] != 3:
            raise ValueError(f"directions: expected shape (R, 3), got {dirs.shape}")
        count = len(dirs)
        dirs = _finite(dirs, (count, 3), "directions")
        if count and np.abs(np.linalg.norm(dirs, axis=1) - 1.0).max() > 1e-6:
            raise ValueError("directions: every row must be a unit vector")
        dist = _finite(distances, (count,), "distances")
        if (dist < 0).any():
            raise ValueError("distances: every range must be >= 0 m")
        returned = np.asarray(hit)
        if returned.shape != (count,) or returned.dtype != np.bool_:
            raise ValueError(
                f"hit: expected a bool array of shape ({count},), got {returned.shape}"
            )
        if not (np.isfinite(max_range) and max_range > 0):
            raise ValueError(f"max_range: must be a finite range > 0 m, got {max_range}")
        returned = returned & (dist <= max_range)
        reach = np.where(returned, dist, max_range)
        ends = to_cell_units(sensor + reach[:, None] * dirs, self.cell, self.origin)
        u0 = to_cell_units(sensor, self.cell, self.origin)
        _integrate(self.hits, self.passes, u0, np.ascontiguousarray(ends), returned)

    def inflated(self, radius: float) -> np.ndarray:
        """bool ``shape``: cells whose centre is within ``radius`` (m) of an occupied cell's box.

        A cell ``c`` is blocked when some occupied cell ``o`` has
        ``cell * |max(|c - o| - 1/2, 0)| <= radius`` (Euclidean; the obstacle surface may
        be anywhere in ``o``'s box, so this is the conservative reading). ``radius = 0``
        blocks the occupied cells only. Cells outside the grid are not obstacles.
        """
        blocked = np.zeros(self.shape, bool)
        occupied = self.occupied
        if not occupied.any():
            inflation_offsets(radius, self.cell)  # still refuse a bad radius
            return blocked
        offsets = inflation_offsets(radius, self.cell)
        # an offset as long as the grid pairs no two cells
        for offset in offsets[(np.abs(offsets) < self.shape).all(axis=1)]:
            dst = tuple(
                slice(max(0, o), n + min(0, o)) for o, n in zip(offset, self.shape, strict=True)
            )
            src = tuple(
                slice(max(0, -o), n - max(0, o)) for o, n in zip(offset, self.shape, strict=True)
            )
            blocked[dst] |= occupied[src]
        return blocked

    def edge_free(self, radius: float) -> np.ndarray:
        """Legal lattice moves on the map -> bool ``(nx, ny, nz, 6)``.

        Columns in the action order 0 z+, 1 z-, 2 y+, 3 y-, 4 x+, 5 x-
        (:data:`sim.core.lattice.THESIS_MOVES`). A move from cell ``c`` is free when its
        target ``c + move`` is inside the grid and neither ``c`` nor the target is blocked
        by :meth:`inflated` ``(radius)``; unknown cells count as free (optimistic).

        For an axis move this is also exact for the swept segment between the two centres:
        along that segment, the distance to any cell box is smallest at one of its ends (a
        box spans whole cells, so along the move's axis it either covers an end or lies
        beyond one). The table is symmetric: a move is free exactly when its reverse is.
        """
        ok = ~self.inflated(radius)
        legal = np.zeros((*self.shape, len(THESIS_MOVES)), bool)
        for k, move in enumerate(THESIS_MOVES):
            src = tuple(
                slice(max(0, -m), n - max(0, m)) for m, n in zip(move, self.shape, strict=True)
            )
            dst = tuple(
                slice(max(0, m), n + min(0, m)) for m, n in zip(move, self.shape, strict=True)
            )
            legal[(*src, k)] = ok[src] & ok[dst]
        return legal
