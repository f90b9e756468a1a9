"""The privileged expert of the sensing task: the exact lattice distance to the goal.

The expert sees what the learner does not: the episode's true edge table
(``task.edge_free()``, swept spheres checked by MuJoCo). Its breadth-first distance
field to the goal cell (:func:`sim.core.lattice_graph.distance_field`; the layout and
goal are fixed within an episode, so one field per episode is A* replanned at every
interval) labels each state by the *set* of optimal moves from the commanded
setpoint's cell: the free moves whose cell is one move closer. On the goal cell
itself no move is closer, yet the vehicle may still be on its way there (it lags its
setpoint); there every free move is labelled optimal, so the setpoint dithers next to
the goal until the vehicle arrives. The expert's own action is the first optimal one
in action order (:meth:`ClutterExpert.action`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.core import lattice_graph

#: the thesis' moves in action order (0 z+, 1 z-, 2 y+, 3 y-, 4 x+, 5 x-), as index steps
MOVES = np.array([(0, 0, 1), (0, 0, -1), (0, 1, 0), (0, -1, 0), (1, 0, 0), (-1, 0, 0)])


class ClutterExpert:
    """Optimal-move labels of one episode; :meth:`start` it after every ``env.reset``."""

    def __init__(self) -> None:
        self.edges: np.ndarray | None = None
        self.field: np.ndarray | None = None

    def start(self, task: Any) -> None:
        """Read the episode's truth: its edge table and the distance field to its goal."""
        self.edges = np.ascontiguousarray(task.edge_free(), dtype=bool)
        goal = tuple(int(i) for i in task.goal_index)
        self.field = lattice_graph.distance_field(self.edges, goal)

    def optimal(self, task: Any) -> np.ndarray:
        """bool ``(6,)``: the optimal moves from the setpoint's cell (see the module)."""
        cell = tuple(int(i) for i in task.setpoint_index)
        free = self.edges[cell]
        here = int(self.field[cell])
        if here < 0:  # cut off (never at a layout's start; the learner may get there)
            return free.copy()
        shape = np.array(self.field.shape)
        targets = np.asarray(cell) + MOVES
        inside = np.all((targets >= 0) & (targets < shape), axis=1)
        dist = np.full(6, -1)
        dist[inside] = self.field[tuple(targets[inside].T)]
        if here == 0:
            return free & (dist >= 0)
        return free & (dist == here - 1)

    def action(self, task: Any) -> int:
        """The first optimal move in action order (0 when none is free: never on a layout)."""
        best = np.flatnonzero(self.optimal(task))
        return int(best[0]) if len(best) else 0


class ExpertPolicy:
    """The expert as a :class:`learning.evaluation.harness.Policy` (slot 0 only): the
    privileged upper bound of the table, acting on the truth rather than the observation."""

    name = "privileged"

    def __init__(self) -> None:
        self.expert, self.task = ClutterExpert(), None

    def reset(self, slot: int, env: Any, obs: np.ndarray, info: dict[str, Any]) -> None:
        self.task = env.unwrapped.task
        self.expert.start(self.task)

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return np.array([self.expert.action(self.task)])
