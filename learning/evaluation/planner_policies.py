"""Classical planners as policies of the reliability harness (:mod:`learning.evaluation.harness`).

:class:`LatticePlannerPolicy` plays a lattice path planned at reset (the project's
grid A*, or the exact optimum that is the path ratio's yardstick);
:class:`ContinuousPlanner` scores an OMPL planner's path on the same trials.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from learning.evaluation.trial import TrialResult
from planners.astar import astar
from sim.core import lattice_graph
from sim.core.lattice import THESIS_MOVES
from sim.uav.planning import PlanningError, plan_uav, thesis_action_towards


class LatticePlannerPolicy:
    """Follows a lattice path planned at reset: the project's A*, or the exact optimum.

    ``planner="astar"``: :func:`planners.astar.astar` (6-connected, unit cost) on the
    episode's occupancy lattice (``World.occupancy``: the robot collides at a point),
    its moves played in order. Occupancy cannot see a segment that clips a thin
    cylinder between two free waypoints, so the env may refuse one of its moves
    (a *collision*; the rest of the plan is then played from where the UAV stands):
    this is the classical planner as a user would run it, scored like any policy.

    ``planner="optimal"`` (the expert of the imitation and reproduce figures): a
    breadth-first distance field from the goal on the episode's edge table
    (``task.plus``, the very edges the step rule accepts), each step taking the first
    thesis action (in action order) one move closer. It is the path ratio's
    yardstick, so its ratio is 1 and it is never refused, by construction.
    Sampling planners are scored by :class:`ContinuousPlanner` instead.
    """

    PLANNERS = ("astar", "optimal")

    def __init__(self, planner: str = "optimal") -> None:
        if planner not in self.PLANNERS:
            raise ValueError(
                f"LatticePlannerPolicy follows lattice paths ({', '.join(self.PLANNERS)}); "
                f"{planner!r} is not one"
            )
        self.planner, self.name = planner, planner
        self.tasks: dict[int, Any] = {}
        self.fields: dict[int, np.ndarray] = {}
        self.plans: dict[int, list[int]] = {}

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        task = getattr(env.unwrapped, "task", None)
        if task is None or not hasattr(task, "plus"):
            raise ValueError(
                f"{env.spec.id if env.spec else env}: planner baselines need a UavGrid env"
            )
        self.tasks[slot] = task
        if self.planner == "optimal":
            self.fields[slot] = lattice_graph.distance_field(task.plus, tuple(task.goal_index))
            return
        result = astar(task.world.occupancy(), tuple(task.index), tuple(task.goal_index),
                       connectivity=6, cost="unit")  # fmt: skip
        steps = np.diff(result.path, axis=0) if result.success else np.empty((0, 3))
        # each unit step is one thesis move: its action is the row of THESIS_MOVES it equals
        actions = [int(np.flatnonzero((THESIS_MOVES == d).all(axis=1))[0]) for d in steps]
        self.plans[slot] = actions[::-1]  # popped from the end

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        out = np.zeros(len(slots), np.int64)
        for n, s in enumerate(slots):
            if self.planner == "astar":
                plan = self.plans[s]
                out[n] = plan.pop() if plan else 0  # no plan (or spent): wait for the limit
                continue
            task, dist = self.tasks[s], self.fields[s]
            action = thesis_action_towards(task.plus, dist, tuple(task.index))
            out[n] = 0 if action is None else action
        return out


class ContinuousPlanner:
    """A sampling planner (OMPL through :func:`sim.uav.planning.plan_uav`) on each trial's scene.

    Not a step-by-step policy: for each trial the env is reset with the trial's seed
    (same layout, start and goal as every other policy) and the planner searches the
    continuous workspace with MuJoCo checks (robot inflated by half the motion
    resolution ``delta / 10``, path re-checked with exact swept segments). *found* =
    the planner returned a path; *collided* is always False (its motions are
    checked); the path ratio is its **continuous** Euclidean length over the
    lattice-optimal length, so it can be below 1 (no snapping to lattice moves).
    """

    def __init__(
        self, planner: str = "rrt_connect", max_iterations: int = 20_000, smoothed: bool = False
    ) -> None:
        self.planner, self.max_iterations, self.smoothed = planner, max_iterations, smoothed
        # smoothed: shortcut + re-checked by sim.uav.planning.smooth (a vehicle flies fewer corners)
        self.name = f"{planner}_smoothed" if smoothed else planner

    def trial(self, env: gym.Env, seed: int) -> TrialResult:
        env.reset(seed=seed)
        base = env.unwrapped
        task = getattr(base, "task", None)
        if task is None or not hasattr(task, "world"):
            raise ValueError("sampling-planner baselines need a UavGrid env")
        world, delta = task.world, float(base.config.delta)
        optimal = float(base.optimal_steps())
        try:
            result = plan_uav(
                world, self.planner, seed=seed, smoothed=self.smoothed,
                max_iterations=self.max_iterations,
            )  # fmt: skip
        except PlanningError:  # start or goal grazes an obstacle: no room to sample
            return TrialResult(seed, False, False, math.nan, 0, 0.0, optimal, [])
        moves = result.cost / delta if result.success else 0.0
        path = [list(map(float, p)) for p in result.path]
        return TrialResult(seed, bool(result.success), False, math.nan, max(0, len(path) - 1),
                           moves, optimal, path)  # fmt: skip
