"""MovingAI grid benchmark files: ``.map`` / ``.scen`` reading and batch solving.

Reference: N. Sturtevant, "Benchmarks for Grid-Based Pathfinding", IEEE Trans.
Comput. Intell. AI Games 4(2), 2012 (https://movingai.com/benchmarks/formats.html).

``.map``: header lines ``type octile``, ``height H``, ``width W``, ``map``, then H rows
of W characters; ``.`` ``G`` ``S`` are passable and ``@`` ``O`` ``T`` ``W`` blocked
(water counts as blocked here). ``.scen``: ``version 1`` then tab-separated
``bucket map width height start_x start_y goal_x goal_y optimal_length`` with
x = column, y = row. Optimal lengths assume 8-connected moves, diagonal cost
sqrt(2) and no corner cutting; a length of 0 with start != goal marks an
unreachable query.

Grid cells are ``(row, col) = (y, x)``: ``MovingAIMap.occupancy[y, x]``.

Batch solving uses :class:`planners.astar.GridSearch` with ALT landmarks (8 by
default): a one-off per-map preprocessing (about 1.5 s on a 768x768 map) that cuts
A* expansions several-fold while keeping every answer optimal.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planners.astar import GridSearch
from planners.grid_moves import GridCost

__all__ = [
    "MovingAIFormatError",
    "MovingAIMap",
    "QueryResult",
    "ScenarioQuery",
    "make_search",
    "parse_map",
    "read_map",
    "read_scenario",
    "solve_scenario",
    "summarize",
]

PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")
REL_TOL = 1e-5
"""Relative tolerance on lengths: the files print 6-8 significant digits."""
DEFAULT_LANDMARKS = 8
MAX_MAP_CELLS = 8192 * 8192
"""Cells in one map. The largest MovingAI maps are 8192 wide in their widest
dimension; the ALT search keeps ``landmarks + 2`` float64 tables of this size
(~5 GB at the limit with 8 landmarks). Planners do not import ``sim``, so this
bound lives here rather than in ``sim.io.limits``."""
MAX_MAP_BYTES = 2 * MAX_MAP_CELLS + 2**16
"""Bytes of a ``.map`` file: the cells, a line ending per row, the header."""
MAX_SCEN_BYTES = 2**28
"""Bytes of a ``.scen`` file (the largest published ones are a few MB)."""


class MovingAIFormatError(ValueError):
    """A ``.map`` or ``.scen`` file that does not follow the format."""


@dataclass(frozen=True)
class MovingAIMap:
    """A parsed ``.map``.

    Attributes:
        name: file name (``.scen`` rows refer to it).
        occupancy: ``(height, width)`` bool array, True = blocked, indexed ``[y, x]``.
        map_type: the header's ``type`` (``"octile"``).
    """

    name: str
    occupancy: np.ndarray
    map_type: str = "octile"

    @property
    def height(self) -> int:
        return int(self.occupancy.shape[0])

    @property
    def width(self) -> int:
        return int(self.occupancy.shape[1])


@dataclass(frozen=True)
class ScenarioQuery:
    """One ``.scen`` row (coordinates are x = column, y = row, in cells)."""

    bucket: int
    map_name: str
    width: int
    height: int
    start_x: int
    start_y: int
    goal_x: int
    goal_y: int
    optimal_length: float
    line: int = 0  # 1-based line number in the .scen file, for messages

    @property
    def start_cell(self) -> tuple[int, int]:
        """Start as ``(row, col)`` grid indices."""
        return (self.start_y, self.start_x)

    @property
    def goal_cell(self) -> tuple[int, int]:
        """Goal as ``(row, col)`` grid indices."""
        return (self.goal_y, self.goal_x)

    @property
    def expected_reachable(self) -> bool:
        """False for the GPPC convention "length 0 with start != goal"."""
        return self.optimal_length > 0 or self.start_cell == self.goal_cell


@dataclass(frozen=True)
class QueryResult:
    """Our answer to one query and whether it matches the file.

    Attributes:
        query: the query.
        length: our optimal length in cells (``inf`` when unreachable).
        success: a path was found.
        matches: reachability agrees and lengths agree within ``REL_TOL``.
        time_s: search wall time in seconds (excluding validation).
        expanded: A* expansions.
    """

    query: ScenarioQuery
    length: float
    success: bool
    matches: bool
    time_s: float
    expanded: int


def parse_map(text: str, name: str = "") -> MovingAIMap:
    """Parse the text of a ``.map`` file.

    Raises:
        MovingAIFormatError: missing/invalid header, wrong row count or width,
            unknown terrain characters.
    """
    lines = text.splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise MovingAIFormatError(f"{name}: bad header line {i + 1}: {lines[i]!r}")
        i += 1
    if i == len(lines):
        raise MovingAIFormatError(f"{name}: no 'map' line")
    try:
        height = int(header["height"])
        width = int(header["width"])
    except (KeyError, ValueError):
        raise MovingAIFormatError(f"{name}: header needs integer 'height' and 'width'") from None
    if height <= 0 or width <= 0:
        raise MovingAIFormatError(f"{name}: non-positive size {height}x{width}")
    if height * width > MAX_MAP_CELLS:
        raise MovingAIFormatError(
            f"{name}: a map of {height}x{width} cells exceeds the limit of {MAX_MAP_CELLS:,}"
        )
    rows = [r.rstrip("\r\n") for r in lines[i + 1 :]]
    while rows and not rows[-1].strip():
        rows.pop()
    if len(rows) != height:
        raise MovingAIFormatError(f"{name}: expected {height} rows, found {len(rows)}")
    grid = np.frombuffer("".join(rows).encode("latin-1", "replace"), dtype=np.uint8)
    for r, row in enumerate(rows):
        if len(row) != width:
            raise MovingAIFormatError(
                f"{name}: row {r} (line {i + 2 + r}) has {len(row)} cells, expected {width}"
            )
    grid = grid.reshape(height, width)
    known = np.frombuffer("".join(sorted(PASSABLE | BLOCKED)).encode(), np.uint8)
    bad = ~np.isin(grid, known)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise MovingAIFormatError(
            f"{name}: unknown terrain {chr(grid[r, c])!r} at row {r}, column {c}"
        )
    blocked = np.isin(grid, np.frombuffer("".join(sorted(BLOCKED)).encode(), np.uint8))
    return MovingAIMap(name=name, occupancy=blocked, map_type=header.get("type", ""))


def read_map(path: str | Path) -> MovingAIMap:
    """Read a ``.map`` file (see :func:`parse_map`; ``OSError`` if unreadable)."""
    path = Path(path)
    return parse_map(_read_bounded(path, MAX_MAP_BYTES), name=path.name)


def _read_bounded(path: Path, limit: int) -> str:
    """The file's text (latin-1), refusing one over ``limit`` bytes before reading it all."""
    with path.open("rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise MovingAIFormatError(f"{path.name}: file exceeds the limit of {limit:,} bytes")
    return data.decode("latin-1")


def read_scenario(path: str | Path) -> list[ScenarioQuery]:
    """Read a ``.scen`` file (version 1) into queries, in file order.

    Raises:
        MovingAIFormatError: bad version line or a row without 9 valid fields.
        OSError: the file cannot be read.
    """
    path = Path(path)
    lines = _read_bounded(path, MAX_SCEN_BYTES).splitlines()
    if not lines or lines[0].split()[:1] != ["version"]:
        raise MovingAIFormatError(f"{path.name}: first line must be 'version 1'")
    queries = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split("\t") if "\t" in line else line.split()
        if len(fields) != 9:
            raise MovingAIFormatError(
                f"{path.name}:{n}: expected 9 fields, found {len(fields)}: {line!r}"
            )
        try:
            ints = [int(f) for f in (fields[0], *fields[2:8])]
            length = float(fields[8])
        except ValueError:
            raise MovingAIFormatError(f"{path.name}:{n}: non-numeric field in {line!r}") from None
        if not math.isfinite(length) or length < 0:
            raise MovingAIFormatError(f"{path.name}:{n}: bad optimal length {fields[8]!r}")
        bucket, width, height, sx, sy, gx, gy = ints
        queries.append(
            ScenarioQuery(bucket, fields[1].strip(), width, height, sx, sy, gx, gy, length, n)
        )
    return queries


def _check_query(grid: MovingAIMap, q: ScenarioQuery) -> None:
    where = f"{q.map_name or grid.name} line {q.line}"
    if (q.width, q.height) != (grid.width, grid.height):
        raise MovingAIFormatError(
            f"{where}: query is for a {q.width}x{q.height} map, map is {grid.width}x{grid.height}"
        )
    for label, (y, x) in (("start", q.start_cell), ("goal", q.goal_cell)):
        if not (0 <= x < grid.width and 0 <= y < grid.height):
            raise MovingAIFormatError(f"{where}: {label} (x={x}, y={y}) is outside the map")
        if grid.occupancy[y, x]:
            raise MovingAIFormatError(f"{where}: {label} (x={x}, y={y}) is on a blocked cell")


def make_search(grid: MovingAIMap, *, landmarks: int = DEFAULT_LANDMARKS) -> GridSearch:
    """The benchmark's search: 8-connected, sqrt(2) diagonals, no corner cutting.

    ``landmarks`` ALT tables are built here; their cost is ``search.preprocess_s``.
    """
    return GridSearch(grid.occupancy, connectivity=8, cost=GridCost.EUCLIDEAN, landmarks=landmarks)


def solve_scenario(
    grid: MovingAIMap,
    queries: Sequence[ScenarioQuery],
    *,
    rel_tol: float = REL_TOL,
    landmarks: int = DEFAULT_LANDMARKS,
    search: GridSearch | None = None,
) -> list[QueryResult]:
    """Solve every query 8-connected, sqrt(2) diagonals, no corner cutting.

    Args:
        grid: the map.
        queries: its queries.
        rel_tol: relative tolerance on the optimal length.
        landmarks: ALT landmarks when ``search`` is not given (0 = plain A*).
        search: a prebuilt :func:`make_search` for ``grid`` (to time preprocessing
            separately, or to reuse it).

    Returns:
        One :class:`QueryResult` per query, in order.

    Raises:
        MovingAIFormatError: a query that does not fit the map (size, bounds, start
            or goal on a blocked cell) -- checked for all queries before solving.
    """
    for q in queries:
        _check_query(grid, q)
    if search is None:
        search = make_search(grid, landmarks=landmarks)
    elif search.shape != grid.occupancy.shape or search.connectivity != 8:
        raise ValueError("search was not built for this map with 8-connectivity")
    results = []
    for q in queries:
        t0 = time.perf_counter()
        res = search.plan(q.start_cell, q.goal_cell)
        elapsed = time.perf_counter() - t0
        if q.expected_reachable:
            ok = res.success and math.isclose(res.cost, q.optimal_length, rel_tol=rel_tol)
        else:
            ok = not res.success
        results.append(QueryResult(q, res.cost, res.success, ok, elapsed, res.expanded))
    return results


def summarize(
    results: Sequence[QueryResult], *, preprocess_s: float = 0.0
) -> dict[str, float | int]:
    """Summary numbers of a batch.

    Returns:
        ``queries``, ``mismatches``, ``unreachable`` (by our search), per-query
        search time ``median_ms`` / ``p99_ms`` / ``max_ms``, ``search_s`` (sum of
        query times), ``preprocess_s`` (as given) and ``total_s`` (both).
    """
    times = np.array([r.time_s for r in results], dtype=float)
    ms = times * 1e3 if len(times) else np.zeros(1)
    search_s = float(times.sum())
    return {
        "queries": len(results),
        "mismatches": sum(not r.matches for r in results),
        "unreachable": sum(not r.success for r in results),
        "median_ms": float(np.median(ms)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
        "search_s": search_s,
        "preprocess_s": float(preprocess_s),
        "total_s": search_s + float(preprocess_s),
    }
