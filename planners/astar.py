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

import itertools
import math
import time
from collections.abc import Sequence
from enum import StrEnum

import numba
import numpy as np

from planners.base import PlanResult

__all__ = [
    "GridCost",
    "GridSearch",
    "astar",
    "distance_field",
    "grid_moves",
    "valid_connectivities",
    "warm_up",
]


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


def _max_changed(ndim: int, connectivity: int) -> int:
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
    k = _max_changed(ndim, connectivity)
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


def _heuristic_weights(ndim: int, k: int, cost: GridCost) -> tuple[np.ndarray, float]:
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


# ---------------------------------------------------------------------------
# compiled kernels


@numba.njit(cache=True, inline="always")
def _heuristic(vc, goal_c, w, alpha, a):
    d = vc.shape[0]
    total = 0.0
    for k in range(d):
        x = abs(vc[k] - goal_c[k])
        a[k] = x
        total += x
    # insertion sort, descending: d is tiny (2 or 3)
    for i in range(1, d):
        x = a[i]
        j = i - 1
        while j >= 0 and a[j] < x:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = x
    weighted = 0.0
    for k in range(d):
        weighted += w[k] * a[k]
    return max(weighted, alpha * total)


@numba.njit(cache=True)
def _search(
    free,
    offsets,
    moves,
    costs,
    checks,
    nchecks,
    start,
    goal,
    strides,
    w,
    alpha,
    lm,
    g,
    parent,
    stamp,
    qid,
):
    """A* from ``start`` to ``goal`` (flat padded indices); Dijkstra over all when goal < 0.

    ``stamp[v] == 2 * qid`` marks ``g[v]``/``parent[v]`` as set by this query and
    ``2 * qid + 1`` marks ``v`` closed, so the arrays never need clearing.
    Returns (goal reached, expansions).
    """
    d = strides.shape[0]
    opened = 2 * qid
    closed = opened + 1
    use_h = goal >= 0
    goal_c = np.zeros(d, np.int64)
    if use_h:
        rem = goal
        for k in range(d):
            goal_c[k] = rem // strides[k]
            rem -= goal_c[k] * strides[k]
    n_lm = lm.shape[1]
    lm_goal = lm[max(goal, 0)].copy()
    uc = np.zeros(d, np.int64)
    vc = np.zeros(d, np.int64)
    scratch = np.zeros(d, np.float64)
    cap = 4096
    hf = np.empty(cap, np.float64)
    hg = np.empty(cap, np.float64)
    hn = np.empty(cap, np.int64)

    stamp[start] = opened
    g[start] = 0.0
    parent[start] = -1
    hf[0] = 0.0
    hg[0] = 0.0
    hn[0] = start
    size = 1
    expanded = 0
    n_moves = offsets.shape[0]
    while size > 0:
        u = hn[0]
        gu = hg[0]
        size -= 1
        if size > 0:
            # sift the last entry down from the root, moving a hole instead of swapping
            lf = hf[size]
            lg = hg[size]
            ln = hn[size]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                r = c + 1
                if r < size and (hf[r] < hf[c] or (hf[r] == hf[c] and hg[r] > hg[c])):
                    c = r
                if hf[c] < lf or (hf[c] == lf and hg[c] > lg):
                    hf[i] = hf[c]
                    hg[i] = hg[c]
                    hn[i] = hn[c]
                    i = c
                else:
                    break
            hf[i] = lf
            hg[i] = lg
            hn[i] = ln
        if stamp[u] == closed or gu > g[u]:
            continue  # stale duplicate (lazy deletion instead of decrease-key)
        stamp[u] = closed
        expanded += 1
        if u == goal:
            return True, expanded
        if use_h:
            rem = u
            for k in range(d):
                uc[k] = rem // strides[k]
                rem -= uc[k] * strides[k]
        for m in range(n_moves):
            v = u + offsets[m]
            if not free[v]:
                continue
            sv = stamp[v]
            if sv == closed:
                continue
            ng = gu + costs[m]
            if sv == opened and ng >= g[v]:
                continue
            legal = True
            for c in range(nchecks[m]):
                if not free[u + checks[m, c]]:
                    legal = False
                    break
            if not legal:
                continue
            h = 0.0
            if use_h:
                for k in range(d):
                    vc[k] = uc[k] + moves[m, k]
                h = _heuristic(vc, goal_c, w, alpha, scratch)
                for j in range(n_lm):
                    a = lm[v, j]
                    b = lm_goal[j]
                    if a == np.inf or b == np.inf:
                        if a != b:
                            h = np.inf  # v and goal lie in different components
                            break
                        continue
                    if abs(a - b) > h:
                        h = abs(a - b)
                if h == np.inf:
                    continue
            stamp[v] = opened
            g[v] = ng
            parent[v] = u
            if size == cap:
                cap *= 2
                hf2 = np.empty(cap, np.float64)
                hg2 = np.empty(cap, np.float64)
                hn2 = np.empty(cap, np.int64)
                hf2[:size] = hf[:size]
                hg2[:size] = hg[:size]
                hn2[:size] = hn[:size]
                hf, hg, hn = hf2, hg2, hn2
            # sift up with a hole; ties: larger g wins (deeper node first)
            nf = ng + h
            i = size
            size += 1
            while i > 0:
                p = (i - 1) // 2
                if nf < hf[p] or (nf == hf[p] and ng > hg[p]):
                    hf[i] = hf[p]
                    hg[i] = hg[p]
                    hn[i] = hn[p]
                    i = p
                else:
                    break
            hf[i] = nf
            hg[i] = ng
            hn[i] = v
    return False, expanded


@numba.njit(cache=True)
def _trace(parent, goal):
    n = 0
    v = goal
    while v >= 0:
        n += 1
        v = parent[v]
    out = np.empty(n, np.int64)
    v = goal
    for i in range(n - 1, -1, -1):
        out[i] = v
        v = parent[v]
    return out


# ---------------------------------------------------------------------------
# public API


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
        k = _max_changed(self.ndim, connectivity)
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
        self._w, self._alpha = _heuristic_weights(self.ndim, k, self.cost)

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
        return _search(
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
            flat = _trace(self._parent, t)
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
