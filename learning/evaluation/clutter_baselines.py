"""The classical baselines of the sensing task: privileged A* and sense-plan-act, replanned every interval.

Both read the env's task object (``env.unwrapped.task``), whose contract is:
``lattice_shape`` ``(nx, ny, nz)``, ``cell`` (m), ``origin`` (3,) (m, the centre of cell
``(0, 0, 0)``), ``setpoint_index`` and ``goal_index`` (3,) int, ``position`` (3,) (m),
``max_range`` (m), ``edge_free()`` -> bool ``(nx, ny, nz, 6)`` (the moves free in truth) and
``last_scan`` -> ``(origin (3,), directions (R, 3), distances (R,), hit (R,))`` (a tuple, or a
record with those four attributes, as ``sim.sensing.rays.Scan``). Actions are
``Discrete(6)`` in the order 0 z+, 1 z-, 2 y+, 3 y-, 4 x+, 5 x- (``THESIS_MOVES``), each
moving the commanded setpoint one lattice cell; a plan starts from ``setpoint_index``.

* :class:`PrivilegedAStar` plans on the true edge table ``task.edge_free()``: the upper bound.
* :class:`SensePlanAct` feeds :class:`sim.sensing.occupancy.OccupancyMap` with
  ``task.last_scan`` every interval and plans on ``map.edge_free(radius)``, unknown cells
  free: the classical peer on the same sensors.

The planner is a breadth-first search from the goal on the edge table
(:func:`sim.core.lattice_graph.distance_field`), not the grid A* of :mod:`planners.astar`.
On this graph (6-connected, unit cost) breadth-first search returns the same optimal
lengths as A*; it takes an *edge* table, which the privileged planner needs (a thin pole
can block the swept move between two free cells, which no node-occupancy grid expresses);
and both baselines then share one planner, so their difference is the map alone. Each
step takes the first action, in action order, that goes one move closer
(:func:`sim.uav.planning.thesis_action_towards`, the rule of the harness' ``optimal``
expert), so a replanned privileged run is that expert's path.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import gymnasium as gym
import numpy as np

from sim.core import lattice_graph
from sim.core.lattice import THESIS_MOVES
from sim.sensing.occupancy import OccupancyMap
from sim.uav.planning import thesis_action_towards

#: what a task object must carry (see the module docstring)
TASK_FIELDS = (
    "lattice_shape",
    "cell",
    "origin",
    "setpoint_index",
    "goal_index",
    "position",
    "max_range",
    "edge_free",
    "last_scan",
)


def task_of(env: gym.Env) -> Any:
    """``env.unwrapped.task``, checked against :data:`TASK_FIELDS`.

    Raises:
        ValueError: the env has no task, or its task lacks a field (named).
    """
    task = getattr(env.unwrapped, "task", None)
    if task is None:
        raise ValueError(f"{env}: the clutter baselines need an env with a task object")
    missing = [name for name in TASK_FIELDS if not hasattr(task, name)]
    if missing:
        raise ValueError(f"task: missing {', '.join(missing)} (see clutter_baselines)")
    return task


def scan_fields(scan: Any) -> tuple[Any, Any, Any, Any]:
    """``(origin, directions, distances, hit)`` of a scan given as a record or a 4-tuple."""
    if all(hasattr(scan, name) for name in ("origin", "directions", "distances", "hit")):
        return scan.origin, scan.directions, scan.distances, scan.hit
    try:
        origin, directions, distances, hit = scan
    except (TypeError, ValueError):
        raise ValueError(
            f"last_scan: expected (origin, directions, distances, hit), got {type(scan).__name__}"
        ) from None
    return origin, directions, distances, hit


def forward_table(edges: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """The +z, +y, +x columns of a 6-move edge table, which then describe every edge.

    Raises:
        ValueError: ``edges`` is not bool ``(*shape, 6)``, or not symmetric (a move free
            where its reverse is not, or a move off the grid marked free).
    """
    table = np.asarray(edges)
    if table.shape != (*shape, 6) or table.dtype != np.bool_:
        raise ValueError(
            f"edge_free: expected a bool table of shape {(*shape, 6)}, "
            f"got {table.dtype} {table.shape}"
        )
    for plus, minus, axis in ((0, 1, 2), (2, 3, 1), (4, 5, 0)):
        up = np.moveaxis(table[..., plus], axis, 0)
        down = np.moveaxis(table[..., minus], axis, 0)
        # the -axis move from i is the +axis move from i - e_axis, read backwards
        if up[-1].any() or down[0].any() or not np.array_equal(up[:-1], down[1:]):
            raise ValueError(f"edge_free: columns {plus} and {minus} are not each other's reverse")
    return np.ascontiguousarray(table[..., [0, 2, 4]])


def _inside(cell: np.ndarray, shape: tuple[int, int, int]) -> bool:
    return bool(((cell >= 0) & (cell < np.asarray(shape))).all())


def _first_legal(edges: np.ndarray, here: tuple[int, int, int]) -> int:
    legal = np.flatnonzero(edges[here])
    return int(legal[0]) if len(legal) else 0


class PrivilegedAStar:
    """Replans on the true edge table every interval: an upper bound on any sensor policy.

    Each call searches ``task.edge_free()`` from the goal (stopping once the setpoint is
    labelled) and takes the first action one move closer. At the goal (where the env ends
    the episode) or where the goal is unreachable, it returns the first free move (0 when
    none is), so it never commands a move the table calls blocked unless all are.

    Implements the harness' ``Policy`` protocol (``reset``, ``act``) over slots.
    """

    name = "privileged_astar"

    def __init__(self) -> None:
        self.tasks: dict[int, Any] = {}

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        self.tasks[slot] = task_of(env)

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return np.array([self.action(self.tasks[int(s)]) for s in slots], np.int64)

    def action(self, task: Any) -> int:
        """The next action for ``task`` (see the class docstring)."""
        shape = tuple(int(n) for n in task.lattice_shape)
        edges = np.asarray(task.edge_free())
        forward = forward_table(edges, shape)
        here = tuple(int(i) for i in task.setpoint_index)
        goal = tuple(int(i) for i in task.goal_index)
        dist = lattice_graph.distance_field(forward, goal, stop_at=here)
        action = thesis_action_towards(forward, dist, here)
        return _first_legal(edges, here) if action is None else action


class SensePlanAct:
    """An online occupancy map from the task's scans, replanned on every interval.

    Each call adds ``task.last_scan`` to the slot's :class:`OccupancyMap` (one per slot,
    emptied at ``reset``) and plans from the setpoint, trying in turn:

    1. ``"plan"``: the map's edge table inflated by ``radius`` (unknown cells free); when
       the setpoint's own cell is blocked (an obstacle seen near it), the first move may
       leave it for any unblocked neighbour on a route;
    2. ``"bare"``: the same with ``radius = 0`` (only the occupied cells blocked), when
       inflation closes every route (e.g. a goal near an obstacle, or a narrow gap);
    3. ``"any"``: no route at all: the in-grid move whose target is not occupied that ends
       nearest the goal (Euclidean, ties in action order);
    4. ``"stuck"``: all six targets occupied or off the grid: action 0.

    So it never commands a move into a cell its map holds occupied, except in case 4.
    At the goal it returns the first free move of step 1's table (the env ends the
    episode there). ``modes`` counts the cases used.

    Args:
        radius: inflation (m) of :meth:`OccupancyMap.edge_free`. The vehicle's collision
            radius alone is too little with a sparse fan: a hit shows one patch of a
            surface, whose unseen rest runs on into the neighbouring cells, and a cell a
            ray has crossed may still hold an obstacle the ray missed. About the collision
            radius plus half a cell blocks the hit cells' neighbours too.
    """

    name = "sense_plan_act"

    def __init__(self, radius: float) -> None:
        if not (np.isfinite(radius) and radius >= 0):
            raise ValueError(f"radius: must be a finite number >= 0 m, got {radius}")
        self.radius = float(radius)
        self.tasks: dict[int, Any] = {}
        self.maps: dict[int, OccupancyMap] = {}
        self.modes: Counter[str] = Counter()

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        task = task_of(env)
        self.tasks[slot] = task
        self.maps[slot] = self.new_map(task)

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return np.array(
            [self.action(self.tasks[int(s)], self.maps[int(s)]) for s in slots], np.int64
        )

    @staticmethod
    def new_map(task: Any) -> OccupancyMap:
        """An empty map over the task's lattice, one cell centred on each lattice point."""
        return OccupancyMap(tuple(task.lattice_shape), float(task.cell), task.origin)

    def action(self, task: Any, occupancy: OccupancyMap) -> int:
        """Add ``task.last_scan`` to ``occupancy`` and return the next action."""
        occupancy.update(*scan_fields(task.last_scan), float(task.max_range))
        here = tuple(int(i) for i in task.setpoint_index)
        goal = tuple(int(i) for i in task.goal_index)
        if here == goal:
            self.modes["goal"] += 1
            return _first_legal(occupancy.edge_free(self.radius), here)
        for mode, radius in (("plan", self.radius), ("bare", 0.0)):
            action = self._towards(occupancy, radius, here, goal)
            if action is not None:
                self.modes[mode] += 1
                return action
        occupied = occupancy.occupied
        best, best_gap = None, np.inf
        for action, move in enumerate(THESIS_MOVES):
            target = np.add(here, move)
            if _inside(target, occupancy.shape) and not occupied[tuple(target)]:
                gap = float(np.linalg.norm(target - np.asarray(goal)))
                if gap < best_gap:
                    best, best_gap = action, gap
        self.modes["any" if best is not None else "stuck"] += 1
        return 0 if best is None else best

    @staticmethod
    def _towards(
        occupancy: OccupancyMap,
        radius: float,
        here: tuple[int, int, int],
        goal: tuple[int, int, int],
    ) -> int | None:
        """First action one move closer on the map inflated by ``radius``; None: no route."""
        shape = occupancy.shape
        forward = forward_table(occupancy.edge_free(radius), shape)
        dist = lattice_graph.distance_field(forward, goal, stop_at=here)
        if dist[here] > 0:
            return thesis_action_towards(forward, dist, here)
        # Not on a route: the setpoint's own cell may be blocked (then no edge leaves it,
        # and the search above ran to completion). Step to the unblocked neighbour with
        # the shortest route; a free cell's free neighbours share its component, so this
        # finds nothing when the setpoint is free and cut off.
        blocked = occupancy.inflated(radius)
        best, best_dist = None, np.iinfo(np.int32).max
        for action, move in enumerate(THESIS_MOVES):
            target = np.add(here, move)
            if not _inside(target, shape) or blocked[tuple(target)]:
                continue
            d = int(dist[tuple(target)])
            if 0 <= d < best_dist:
                best, best_dist = action, d
        return best
