"""The privileged expert of the sensing task: the exact lattice distance to the goal.

The expert sees what the learner does not: the episode's true edge table
(``task.edge_free()``, swept spheres checked by MuJoCo). Its breadth-first distance
field to the goal cell (:func:`sim.core.lattice_graph.distance_field`; the layout and
goal are fixed within an episode, so one field per episode is A* replanned at every
interval) labels each state by the *set* of optimal moves from the commanded
setpoint's cell: the free moves whose cell is one move closer. On the goal cell
itself no move is closer, yet the vehicle may still be on its way there (it lags its
setpoint); there every free move is labelled optimal, so the setpoint dithers next to
the goal until the vehicle arrives. A setpoint pushed into a blocked cell is led back
to the nearest connected neighbour. The expert's own action is the first optimal one
in action order (:meth:`ClutterExpert.action`), the move
:class:`learning.evaluation.clutter_baselines.PrivilegedAStar` takes: that baseline is
this expert acting.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from learning.evaluation.clutter_baselines import forward_table
from sim.core import lattice_graph
from sim.core.lattice import THESIS_MOVES
from sim.core.world import World

#: the thesis' moves in action order (0 z+, 1 z-, 2 y+, 3 y-, 4 x+, 5 x-), as index steps
MOVES = np.array([(0, 0, 1), (0, 0, -1), (0, 1, 0), (0, -1, 0), (1, 0, 0), (-1, 0, 0)])


class ClutterExpert:
    """Optimal-move labels of one episode; :meth:`start` it after every ``env.reset``.

    Args:
        margin: extra clearance (m) the expert keeps where it can: it plans on the edge
            table of the same obstacles probed with a sphere ``margin`` larger
            (:class:`sim.core.world.World`, MuJoCo collision), wherever that table
            still joins the setpoint's cell to the goal; elsewhere (a narrow gap) on the
            task's own table. The vehicle lags its setpoint and wind pushes it off the
            lattice, so a route that grazes an obstacle at the task's margin is one a
            flight can clip. 0: the task's table only.
    """

    def __init__(self, margin: float = 0.0) -> None:
        if not (np.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin: must be a finite number >= 0 m, got {margin}")
        self.margin = float(margin)
        self.edges: np.ndarray | None = None
        self.field: np.ndarray | None = None
        self._plain: tuple[np.ndarray, np.ndarray] | None = None
        self._safe: tuple[np.ndarray, np.ndarray] | None = None
        self._world: World | None = None
        self._seen: tuple[tuple[bool, int], tuple[np.ndarray, np.ndarray]] | None = None

    def start(self, task: Any) -> None:
        """Read the episode's truth: its edge tables and their distance fields to the goal."""
        goal = tuple(int(i) for i in task.goal_index)
        edges = np.ascontiguousarray(task.edge_free(), dtype=bool)
        shape = edges.shape[:3]
        self._plain = edges, lattice_graph.distance_field(forward_table(edges, shape), goal)
        self._safe = None
        self._seen = None
        if self.margin > 0:
            scene = replace(task.scene, robot_radius=task.scene.robot_radius + self.margin)
            if self._world is None:
                self._world = World(scene, capacity=(task.cfg.n_obstacles,) * 2)
            else:
                self._world.set_obstacles(scene)
            safe = np.ascontiguousarray(self._world.edges_free(THESIS_MOVES), dtype=bool)
            self._safe = safe, lattice_graph.distance_field(forward_table(safe, shape), goal)
        self.edges, self.field = self._plain

    def optimal(self, task: Any, seen: Any = None) -> np.ndarray:
        """bool ``(6,)``: the optimal moves from the setpoint's cell (see the module).

        ``seen``: the learner's :class:`~learning.imitation.clutter.map_view.MapView`. The
        expert then plans on its table and-ed with the view's (the learner's own map,
        inflated), wherever that still joins the setpoint's cell, or one of its
        neighbours, to the goal: it routes around what the learner has seen, and out of a
        blocked cell the way the learner's mask allows
        (:class:`~learning.imitation.clutter.map_view.MapViewPolicy`).

        A setpoint the learner has pushed into a blocked cell (no free move, or cut off
        from the goal) is labelled with the moves to the neighbours nearest the goal that
        are connected to it: the way back into free space. All False only where no
        neighbour is (such rows teach nothing and are dropped by the learner)."""
        cell = tuple(int(i) for i in task.setpoint_index)
        use_safe = self._safe is not None and self._safe[1][cell] >= 0
        self.edges, self.field = self._safe if use_safe else self._plain
        if seen is not None:
            key = (use_safe, int(seen.map.occupied.sum()))  # occupied only grows
            if self._seen is None or self._seen[0] != key:
                both = self.edges & seen.free_table()
                goal = tuple(int(i) for i in task.goal_index)
                field = lattice_graph.distance_field(forward_table(both, both.shape[:3]), goal)
                self._seen = key, (both, field)
            field = self._seen[1][1]
            if field[cell] >= 0 or (_neighbour_distances(field, cell) >= 0).any():
                self.edges, self.field = self._seen[1]  # on a route, or one move off it
        free = self.edges[cell]
        here = int(self.field[cell])
        dist = _neighbour_distances(self.field, cell)
        if here < 0 or not free.any():
            reach = dist >= 0
            return reach & (dist == dist[reach].min()) if reach.any() else reach
        if here == 0:
            return free & (dist >= 0)
        return free & (dist == here - 1)

    def action(self, task: Any) -> int:
        """The first optimal move in action order (0 when none is free: never on a layout)."""
        best = np.flatnonzero(self.optimal(task))
        return int(best[0]) if len(best) else 0


def _neighbour_distances(field: np.ndarray, cell: tuple[int, ...]) -> np.ndarray:
    """int ``(6,)``: ``field`` at the cell each move (action order) leads to; -1 off the grid."""
    targets = np.asarray(cell) + MOVES
    inside = np.all((targets >= 0) & (targets < np.array(field.shape)), axis=1)
    dist = np.full(6, -1)
    dist[inside] = field[tuple(targets[inside].T)]
    return dist


class ExpertPolicy:
    """The expert acting, as a :class:`learning.evaluation.harness.Policy` (one task per
    slot): the privileged row of the scorecard. With ``margin = 0`` it takes the moves of
    :class:`learning.evaluation.clutter_baselines.PrivilegedAStar`."""

    def __init__(self, margin: float = 0.0) -> None:
        self.name = f"privileged_margin_{margin:g}"
        self.margin = margin
        self.experts: dict[int, ClutterExpert] = {}
        self.tasks: dict[int, Any] = {}

    def reset(self, slot: int, env: Any, obs: np.ndarray, info: dict[str, Any]) -> None:
        self.tasks[slot] = env.unwrapped.task
        expert = self.experts.setdefault(slot, ClutterExpert(self.margin))
        expert.start(self.tasks[slot])

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return np.array([self.experts[int(s)].action(self.tasks[int(s)]) for s in slots])
