"""The arm's sampling planners (OMPL in joint space) as a baseline of the reliability test.

:class:`ArmSamplingPlanner` plans each trial of an ArmReach env (its boxes, goal and home
start) with :func:`sim.arm.planning.plan_arm_scene`, as ``learning.experiments.arm_results``
does for arm scenes, so ``mjpath evaluate --planner rrt_connect --env
mjpath/ArmReachObstacles-v0 --mode dynamic`` scores it beside the lattice and the learned
policies on the same trials. Like the UAV's :class:`ContinuousPlanner` it is not a
step-by-step policy: *found* = a joint path whose end is within sigma of the goal;
*collided* is False (OMPL checks its motions); the path ratio is n/a (its joint path is
not made of lattice moves); its waypoints are the joint path (rad), which ``--mode
dynamic`` executes with the servos.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from learning.evaluation.planner_policies import ContinuousPlanner
from sim.arm.planning import ARM_PLANNERS, plan_arm_scene
from sim.arm.scene import ArmScene, check_arm_scene
from sim.core.scene import SceneError
from sim.uav.planning import PlanningError

#: the arm's sampling planners (every arm planner but the lattice)
SAMPLING = tuple(p for p in ARM_PLANNERS if p != "lattice")


class ArmSamplingPlanner(ContinuousPlanner):
    """An OMPL planner in the arm's joint space on each ArmReach trial (module docstring)."""

    def __init__(self, planner: str = "rrt_connect", smoothed: bool = False) -> None:
        if planner not in SAMPLING:
            raise ValueError(
                f"--planner {planner}: not an arm sampling planner ({', '.join(SAMPLING)})"
            )
        super().__init__(planner, smoothed=smoothed)

    def trial(self, env: gym.Env, seed: int):
        from learning.evaluation.trial import TrialResult

        env.reset(seed=seed)
        task = getattr(env.unwrapped, "task", None)
        if task is None or not hasattr(task, "arm"):
            raise ValueError("the arm's sampling planners need an ArmReach env")
        cfg = task.config
        scene = ArmScene(task.arm.boxes, tuple(float(v) for v in task.goal),
                         tuple(float(v) for v in task.home), sigma=cfg.sigma, delta=cfg.delta)  # fmt: skip
        try:
            arm = check_arm_scene(scene)
            result = plan_arm_scene(scene, arm, self.planner, seed=seed, smoothed=self.smoothed)
        except (PlanningError, SceneError):  # a goal with no room to sample
            return TrialResult(seed, False, False, math.nan, 0, 0.0, math.nan, [])
        path = np.asarray(result.path, np.float64) if result.success else np.zeros((0, 3))
        found = (
            bool(result.success)
            and len(path) > 0
            and float(np.linalg.norm(arm.ee_position(path[-1]) - np.asarray(scene.target)))
            < scene.sigma
        )
        length = float(np.abs(np.diff(path, axis=0)).max(axis=1).sum()) if len(path) > 1 else 0.0
        return TrialResult(seed, found, False, math.nan, max(0, len(path) - 1), length / cfg.delta,
                           math.nan, path.tolist())  # fmt: skip
