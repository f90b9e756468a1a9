"""Planning on an arm scene: the box-aware joint lattice, OMPL in joint space, shortcuts.

* ``lattice``: the fewest-move path on :class:`sim.arm.lattice.ArmLattice` (origin
  ``start_q``, step ``delta``), every move's swept motion certified free of the boxes.
* ``rrt_connect``, ``rrt_star``, ``prm``, ... (:mod:`planners.sampling` through
  :func:`sim.uav.planning.plan_arm`): joint space to a collision-free IK goal, motions
  checked by MuJoCo every ``resolution`` rad.
* ``smooth``: greedy shortcuts whose straight joint motions are certified free of the
  boxes as the lattice's edges are (:func:`sim.arm.sweep.motion_free`).

Every result is a :class:`planners.base.PlanResult` with a ``(N, 3)`` joint path (rad);
:func:`sim.arm.replay.ee_polyline` draws its end-effector curve for the path file.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from planners.base import PlanResult
from sim.arm import sweep as arm_sweep
from sim.arm.lattice import ArmLattice
from sim.arm.scene import ArmScene
from sim.arm.world import ArmWorld
from sim.uav.planning import PlanningError, plan_arm

ARM_PLANNERS = ("lattice", "rrt", "rrt_connect", "rrt_star", "informed_rrt_star", "bit_star",
                "prm", "prm_star")  # fmt: skip


def plan_lattice_arm(scene: ArmScene, arm: ArmWorld) -> PlanResult:
    """Fewest-move joint path on the box-aware lattice (see the module doc)."""
    t0 = time.perf_counter()
    lattice = ArmLattice(arm, scene.delta, origin=np.asarray(scene.start_q))
    path = lattice.path_to_goal(np.asarray(scene.start_q), np.asarray(scene.target), scene.sigma)
    elapsed = time.perf_counter() - t0
    settings = {"delta": scene.delta, "sigma": scene.sigma}
    if path is None:
        return PlanResult(np.zeros((0, 3)), False, float("inf"), 0, elapsed, "lattice", settings)
    cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return PlanResult(path, True, cost, len(path) - 1, elapsed, "lattice", settings)


def shortcut(arm: ArmWorld, path: np.ndarray) -> np.ndarray:
    """Greedy shortcuts of a joint path ``(N, 3)``: from each kept waypoint, jump to the
    farthest later one whose straight motion is certified free of the boxes."""
    if len(path) < 3:
        return path
    reach = arm_sweep.joint_reach(arm)
    pairs = arm.box_pairs()
    cap = 10.0
    clear = [arm.clearance_boxes(q, cap, pairs) if pairs else cap for q in path]
    out, i = [path[0]], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1:
            bound = arm_sweep.displacement(reach, path[j] - path[i])
            if not pairs or arm_sweep.motion_free(
                arm, path[i], path[j], clear[i], clear[j], bound, depth=8, pairs=pairs
            ):
                break
            j -= 1
        out.append(path[j])
        i = j
    return np.array(out)


def plan_arm_scene(
    scene: ArmScene,
    arm: ArmWorld,
    planner: str,
    *,
    seed: int = 0,
    smoothed: bool = False,
    **overrides: object,
) -> PlanResult:
    """Plan ``scene`` with ``planner`` (one of :data:`ARM_PLANNERS`); joint path in rad.

    Raises PlanningError for an unknown planner or an unusable start/target.
    """
    if planner not in ARM_PLANNERS:
        raise PlanningError(
            f"planner: {planner!r} is not an arm planner ({', '.join(ARM_PLANNERS)})"
        )
    t0 = time.perf_counter()
    if planner == "lattice":
        if overrides:
            raise PlanningError("--resolution/--max-iterations apply to sampling planners only")
        result = plan_lattice_arm(scene, arm)
    else:
        result = plan_arm(
            arm,
            np.asarray(scene.start_q),
            np.asarray(scene.target),
            planner,
            seed=seed,
            **overrides,
        )
    if smoothed and result.success:
        path = shortcut(arm, result.path)
        cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        result = replace(
            result, path=path, cost=cost, time_s=time.perf_counter() - t0,
            settings={**result.settings, "smoothed": True},
        )  # fmt: skip
    return result
