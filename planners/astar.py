"""A* search and Dijkstra distance fields on N-d boolean occupancy grids.

References:
    P. E. Hart, N. J. Nilsson, B. Raphael, "A Formal Basis for the Heuristic
    Determination of Minimum Cost Paths", IEEE Trans. Syst. Sci. Cybern. 4(2), 1968.
    E. W. Dijkstra, "A note on two problems in connexion with graphs", 1959.
    N. Sturtevant, "Benchmarks for Grid-Based Pathfinding", IEEE TCIAIG 4(2), 2012
    (the MovingAI no-corner-cutting convention used by default here).

Grid model. ``occupancy`` is a boolean array of shape ``(n_0, ..., n_{d-1})``,
True = blocked. A move changes ``k`` coordinates by +-1 each; a connectivity is
"every move with at most ``k`` non-zero components": 4 (k=1) or 8 (k=2) in 2-D,
6, 18 or 26 (k=1, 2, 3) in 3-D, and in general ``2d`` or ``3**d - 1`` for any d.
A move costs ``sqrt(k)`` (``cost="euclidean"``) or 1 (``cost="unit"``).

No corner cutting (default): a move is legal only if every axis-aligned
intermediate cell of the move is free, i.e. every cell reached by zeroing a
non-empty proper subset of the move's non-zero components. In 2-D this is the
MovingAI rule "a diagonal move needs both orthogonal neighbours free". The rule is
symmetric (the set of such subsets is closed under complement), so the grid graph
is undirected and a Dijkstra run from the goal gives everyone's cost-to-goal.

Heuristics are consistent for the chosen move set, so A* never reopens a node and
returns optimal costs: with the sorted absolute offsets ``a_1 >= ... >= a_d`` and
``L1 = sum(a)``, ``h = max(sum_j w_j a_j, alpha * L1)`` with
Manhattan (k=1), octile / its d-dimensional form ``w_j = sqrt(j) - sqrt(j-1)``
(k=d), ``a_1 + (sqrt2 - 1)(a_2 + a_3)`` together with ``L1 / sqrt2`` (3-D, k=2), and
``max(a_1, L1 / k)`` for unit costs. Each term changes by at most the move's cost
along any move, which is what consistency needs.

The search itself is a numba-compiled loop over flat indices of a grid padded with
one blocked border cell (so no bounds checks), with a binary heap on arrays. Ties on
``f`` go to the larger ``g`` (deeper node, fewer expansions on f-plateaus); the
heap is a plain deterministic data structure, so results are reproducible. Compiled code is cached on disk (``cache=True``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from planners.astar_kernels import search_grid, trace_parents
from planners.base import PlanResult
from planners.grid_moves import (
    GridCost,
    grid_moves,
    heuristic_weights,
    intermediate_cells,
    max_changed,
    valid_connectivities,
)

__all__ = [
    "GridCost",
    "GridSearch",
    "astar",
    "distance_field",
    "grid_moves",
    "valid_connectivities",
    "warm_up",
]


class GridSearch:
    """A reusable search over one occupancy grid.

    Precomputes the padded grid, the flat move offsets and their corner checks, and
    keeps per-cell work arrays between queries (a query stamp replaces clearing
    them), so many queries on one map cost only the search itself.

    Args:
        occupancy: ``(n_0, ..., n_{d-1})`` bool array, True = blocked (integer arrays
            are read as nonzero = blocked).
        connectivity: see :func:`valid_connectivities`.
        cost: ``"euclidean"`` (move cost ``sqrt(k)`` cells) or ``"unit"``.
        corner_cutting: allow moves whose axis-aligned intermediate cells are blocked.
        landmarks: number of ALT landmarks (Goldberg & Harrelson, "Computing the
            shortest path: A* search meets graph theory", SODA 2005). Each costs one
            Dijkstra over the grid at construction and ``8`` bytes per cell; A* then
            uses ``max(h_grid, max_L |d_L(v) - d_L(goal)|)``, still consistent, and
            prunes cells outside the goal's component. 0 (default) = plain A*.
            Landmarks are picked by deterministic farthest-point selection.
    """

    def __init__(
        self,
        occupancy: np.ndarray,
        *,
        connectivity: int,
        cost: GridCost | str = GridCost.EUCLIDEAN,
        corner_cutting: bool = False,
        landmarks: int = 0,
    ) -> None:
        occ = np.asarray(occupancy)
        if occ.dtype != np.bool_ and not np.issubdtype(occ.dtype, np.integer):
            raise TypeError(f"occupancy must be a bool (or integer) array, got {occ.dtype}")
        occ = occ.astype(bool)
        if occ.ndim < 1 or occ.size == 0:
            raise ValueError(f"occupancy must be a non-empty N-d array, got shape {occ.shape}")
        self.shape: tuple[int, ...] = occ.shape
        self.ndim = occ.ndim
        self.connectivity = connectivity
        self.cost = GridCost(cost)
        self.corner_cutting = corner_cutting
        k = max_changed(self.ndim, connectivity)
        offsets, self._costs = grid_moves(self.ndim, connectivity, self.cost)

        # One blocked border cell on every side: neighbours never leave the array.
        self._padded_shape = tuple(n + 2 for n in self.shape)
        self._free = np.ascontiguousarray(np.pad(~occ, 1, constant_values=False).ravel())
        strides = np.array(
            [int(np.prod(self._padded_shape[i + 1 :])) for i in range(self.ndim)], np.int64
        )
        self._strides = strides
        self._offsets = offsets @ strides
        self._moves = offsets
        inter = [[] if corner_cutting else intermediate_cells(m) for m in offsets]
        width = max(1, max(len(c) for c in inter))
        self._checks = np.zeros((len(offsets), width), np.int64)
        self._nchecks = np.array([len(c) for c in inter], np.int64)
        for i, cells in enumerate(inter):
            for j, cell in enumerate(cells):
                self._checks[i, j] = cell @ strides
        self._w, self._alpha = heuristic_weights(self.ndim, k, self.cost)

        n = self._free.size
        self._g = np.empty(n, np.float64)
        self._parent = np.empty(n, np.int64)
        self._stamp = np.zeros(n, np.int32)
        self._qid = 0
        if landmarks < 0:
            raise ValueError(f"landmarks must be >= 0, got {landmarks}")
        self._lm = np.zeros((n, 0), np.float64)  # no landmarks while building them
        t0 = time.perf_counter()
        self._lm = self._select_landmarks(landmarks)
        self.landmarks = self._lm.shape[1]
        self.preprocess_s = time.perf_counter() - t0
        """Seconds spent building landmark tables (0 without landmarks)."""

    def _field_flat(self, source: int) -> np.ndarray:
        """Padded-flat cost-to-``source`` of every cell, inf where unreachable."""
        self._run(source, -1)
        return np.where(self._stamp == 2 * self._qid + 1, self._g, np.inf)

    def _select_landmarks(self, count: int) -> np.ndarray:
        free = np.flatnonzero(self._free)
        if count == 0 or len(free) == 0:
            return np.zeros((self._free.size, 0), np.float64)
        # Farthest-point selection, seeded by the first free cell in raster order.
        nearest = self._field_flat(int(free[0]))
        tables = []
        for _ in range(count):
            score = np.where(np.isfinite(nearest), nearest, -1.0)
            cand = int(score.argmax())
            if score[cand] <= 0 and tables:
                break  # every reachable cell already is a landmark
            table = self._field_flat(cand)
            tables.append(table)
            nearest = table if len(tables) == 1 else np.minimum(nearest, table)
        # Row per cell keeps one cell's landmark distances on one cache line.
        return np.ascontiguousarray(np.stack(tables, axis=1))

    @property
    def settings(self) -> dict[str, object]:
        """JSON-ready description of the grid model."""
        return {
            "connectivity": self.connectivity,
            "cost": str(self.cost),
            "corner_cutting": self.corner_cutting,
            "shape": list(self.shape),
            "landmarks": self.landmarks,
        }

    def _flat(self, cell: Sequence[int] | np.ndarray, what: str) -> int:
        c = np.asarray(cell)
        if c.shape != (self.ndim,) or not np.issubdtype(c.dtype, np.integer):
            raise ValueError(f"{what} must be {self.ndim} integer cell indices, got {cell!r}")
        if np.any(c < 0) or np.any(c >= np.array(self.shape)):
            raise ValueError(
                f"{what} {tuple(c.tolist())} is outside the grid of shape {self.shape}"
            )
        flat = int((c + 1) @ self._strides)
        if not self._free[flat]:
            raise ValueError(f"{what} {tuple(c.tolist())} is a blocked cell")
        return flat

    def _next_qid(self) -> int:
        if 2 * self._qid + 3 >= np.iinfo(np.int32).max:
            self._stamp[:] = 0
            self._qid = 0
        self._qid += 1
        return self._qid

    def _run(self, start: int, goal: int) -> tuple[bool, int]:
        return search_grid(
            self._free,
            self._offsets,
            self._moves,
            self._costs,
            self._checks,
            self._nchecks,
            start,
            goal,
            self._strides,
            self._w,
            self._alpha,
            self._lm,
            self._g,
            self._parent,
            self._stamp,
            self._next_qid(),
        )

    def plan(
        self, start: Sequence[int] | np.ndarray, goal: Sequence[int] | np.ndarray
    ) -> PlanResult:
        """Optimal path between two free cells.

        Args:
            start, goal: ``(d,)`` integer cell indices (array axis order).

        Returns:
            :class:`PlanResult` whose ``path`` is an ``(N, d)`` **int64** array of cell
            indices, start first and goal last, each step one legal move; ``cost`` in
            cells (move costs summed). ``success=False``, empty path and ``cost=inf``
            when the goal is unreachable.

        Raises:
            ValueError: start or goal outside the grid, blocked, or malformed.
        """
        s = self._flat(start, "start")
        t = self._flat(goal, "goal")
        t0 = time.perf_counter()
        found, expanded = self._run(s, t)
        if found:
            flat = trace_parents(self._parent, t)
            path = np.stack(np.unravel_index(flat, self._padded_shape), axis=1).astype(np.int64) - 1
            cost = float(self._g[t])
        else:
            path = np.zeros((0, self.ndim), np.int64)
            cost = math.inf
        return PlanResult(
            path=path,
            success=bool(found),
            cost=cost,
            expanded=int(expanded),
            time_s=time.perf_counter() - t0,
            planner="astar",
            settings=self.settings,
        )

    def distance_field(self, goal: Sequence[int] | np.ndarray) -> np.ndarray:
        """Cost-to-goal of every cell (Dijkstra from ``goal``).

        Returns:
            float64 array of the grid's shape, in cells; ``inf`` for blocked and
            unreachable cells, 0 at the goal. A move ``m`` from free cell ``x`` is
            optimal iff ``D[x] == cost(m) + D[x + m]`` (up to rounding) and legal.
        """
        t = self._flat(goal, "goal")
        field = self._field_flat(t).reshape(self._padded_shape)
        inner = tuple(slice(1, -1) for _ in range(self.ndim))
        return np.ascontiguousarray(field[inner])


def astar(
    occupancy: np.ndarray,
    start: Sequence[int] | np.ndarray,
    goal: Sequence[int] | np.ndarray,
    *,
    connectivity: int,
    cost: GridCost | str = GridCost.EUCLIDEAN,
    corner_cutting: bool = False,
) -> PlanResult:
    """A* on a boolean occupancy grid (True = blocked); see :meth:`GridSearch.plan`.

    For many queries on one grid build a :class:`GridSearch` once instead.
    """
    search = GridSearch(
        occupancy, connectivity=connectivity, cost=cost, corner_cutting=corner_cutting
    )
    return search.plan(start, goal)


def distance_field(
    occupancy: np.ndarray,
    goal: Sequence[int] | np.ndarray,
    connectivity: int,
    cost: GridCost | str = GridCost.EUCLIDEAN,
    *,
    corner_cutting: bool = False,
) -> np.ndarray:
    """All-cells cost-to-goal (inf where unreachable); see :meth:`GridSearch.distance_field`."""
    search = GridSearch(
        occupancy, connectivity=connectivity, cost=cost, corner_cutting=corner_cutting
    )
    return search.distance_field(goal)


def warm_up() -> None:
    """Load (or compile, on first use) the numba kernels.

    Call before timing anything: the first search in a process otherwise pays for
    loading the on-disk cache (about 0.3 s) or a full compile (several seconds).
    """
    search = GridSearch(np.zeros((3, 3), bool), connectivity=8, landmarks=1)
    search.plan((0, 0), (2, 2))
    search.distance_field((1, 1))
