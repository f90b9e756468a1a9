"""Planning on a MuJoCo world: the bridge between :mod:`planners` and :mod:`sim.core.world`.

Planners know nothing of MuJoCo; this module hands them MuJoCo's answers.

* **Lattice** (``astar``: the thesis' six moves; ``astar26``: 26-connected with
  the no-corner-cutting rule). A move is legal when its swept segment is free
  (``World.edges_free``), which an occupancy-grid search alone cannot see: a thin
  pole between two free waypoints blocks the move. ``astar`` is a breadth-first
  wavefront over the edge table (exact). ``astar26`` runs the compiled grid A*
  on the occupancy lattice -- a supergraph of the legal one -- and checks the
  returned moves with MuJoCo; if all are free the path is optimal on the legal
  graph too, otherwise Dijkstra over the legal 26-move graph answers exactly.
* **Continuous** (the OMPL planners of :mod:`planners.sampling`): states are
  checked with the robot sphere inflated by half the motion-check resolution,
  so every sampled motion is provably free for the real sphere; the result is
  re-checked with exact swept segments before it is returned.
* **Arm**: joint-space planning among boxes with MuJoCo collision checks, to a
  goal configuration from inverse kinematics of an end-effector target.
"""

from __future__ import annotations

import time
from dataclasses import replace
from enum import StrEnum
from typing import Any

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from planners.base import PlanResult
from sim.core import lattice_graph
from sim.core.lattice import MOVES_26, THESIS_MOVES
from sim.core.world import World

#: The +z, +y, +x thesis moves: the "forward" half of the undirected edge table.
FORWARD_MOVES = THESIS_MOVES[[0, 2, 4]]
_FORWARD_AXES = (2, 1, 0)  # lattice axis of each FORWARD_MOVES column


class PlanningError(RuntimeError):
    """A query that cannot be planned (unknown planner, endpoint off the lattice, ...)."""


class UavPlanner(StrEnum):
    """Planners for the UAV, by the name the CLIs use."""

    ASTAR = "astar"
    ASTAR26 = "astar26"
    RRT = "rrt"
    RRT_CONNECT = "rrt_connect"
    RRT_STAR = "rrt_star"
    INFORMED_RRT_STAR = "informed_rrt_star"
    BIT_STAR = "bit_star"
    PRM = "prm"
    PRM_STAR = "prm_star"


# -- the thesis lattice --------------------------------------------------------------
def forward_edges(world: World) -> np.ndarray:
    """Legal +z, +y, +x moves of every waypoint, bool ``(nx, ny, nz, 3)``.

    A -axis move from ``i`` is the +axis move from ``i - e_axis`` (the same swept
    segment), so this table describes the whole undirected thesis-move graph.
    """
    return world.edges_free(FORWARD_MOVES)


def optimal_thesis_actions(
    forward: np.ndarray, dist: np.ndarray, here: tuple[int, int, int]
) -> np.ndarray:
    """``(6,)`` bool: the legal thesis actions from ``here`` that go one move closer.

    ``dist`` is :func:`sim.core.lattice_graph.distance_field`; all False at the goal or where unreachable.
    """
    out = np.zeros(len(THESIS_MOVES), bool)
    if dist[here] <= 0:
        return out
    shape = dist.shape
    for action, move in enumerate(THESIS_MOVES):
        target = tuple(int(v) for v in np.add(here, move))
        if not all(0 <= t < n for t, n in zip(target, shape, strict=True)):
            continue
        axis = int(np.flatnonzero(move)[0])
        column = _FORWARD_AXES.index(axis)
        low = here if move[axis] > 0 else target
        out[action] = bool(forward[(*low, column)]) and dist[target] == dist[here] - 1
    return out


def thesis_action_towards(
    forward: np.ndarray, dist: np.ndarray, here: tuple[int, int, int]
) -> int | None:
    """The first thesis action (in action order) that goes one move closer to the goal.

    ``dist`` is :func:`sim.core.lattice_graph.distance_field`; None at the goal or where unreachable.
    """
    best = np.flatnonzero(optimal_thesis_actions(forward, dist, here))
    return int(best[0]) if len(best) else None


def _lattice_bfs_path(world: World, start: tuple, goal: tuple) -> tuple[np.ndarray | None, int]:
    forward = forward_edges(world)
    dist = lattice_graph.distance_field(forward, goal, stop_at=start)
    if dist[start] < 0:
        return None, int((dist >= 0).sum())
    path = [start]
    while path[-1] != goal:
        action = thesis_action_towards(forward, dist, path[-1])
        path.append(tuple(int(v) for v in np.add(path[-1], THESIS_MOVES[action])))
    return np.array(path, dtype=np.int64), int((dist >= 0).sum())


def _legal_26(world: World, occupancy: np.ndarray) -> np.ndarray:
    """Legal 26-moves ``(*shape, 26)``: free swept segment and no corner cut."""
    from planners.grid_moves import intermediate_cells

    legal = world.edges_free(MOVES_26)
    free = np.pad(~occupancy, 1, constant_values=False)
    shape = occupancy.shape
    for k, move in enumerate(MOVES_26):
        for cell in intermediate_cells(move):
            window = tuple(slice(1 + c, 1 + c + n) for c, n in zip(cell, shape, strict=True))
            legal[..., k] &= free[window]
    return legal


def _lattice_26_path(world: World, start: tuple, goal: tuple) -> tuple[np.ndarray | None, int]:
    from planners.astar import GridSearch  # numba: compiled on first use, not on import

    occupancy = world.occupancy()
    result = GridSearch(occupancy, connectivity=26).plan(start, goal)
    if not result.success:
        return None, result.expanded
    positions = world.lattice.position(result.path)
    if world.segments_free(positions[:-1], positions[1:]).all():
        return result.path.astype(np.int64), result.expanded
    # a move between two free waypoints clips an obstacle: search the legal graph
    legal = _legal_26(world, occupancy).reshape(-1, len(MOVES_26))
    shape = occupancy.shape
    index = np.argwhere(np.ones(shape, bool))
    rows, cols, costs = [], [], []
    for k, move in enumerate(MOVES_26):
        src = np.flatnonzero(legal[:, k])
        rows.append(src)
        cols.append(np.ravel_multi_index((index[src] + move).T, shape))
        costs.append(np.full(len(src), np.linalg.norm(move)))
    graph = sparse.csr_matrix(
        (np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))),
        shape=(index.shape[0],) * 2,
    )
    s, g = np.ravel_multi_index(start, shape), np.ravel_multi_index(goal, shape)
    dist, pred = dijkstra(graph, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None, int(np.isfinite(dist).sum())
    chain = [g]
    while chain[-1] != s:
        chain.append(pred[chain[-1]])
    return index[chain[::-1]], int(np.isfinite(dist).sum())


def plan_lattice(world: World, connectivity: int = 6) -> PlanResult:
    """Optimal lattice path from the scene's start to its goal; waypoints in metres.

    ``connectivity`` 6 (the thesis moves; cost = moves x delta) or 26 (Euclidean
    move lengths, no corner cutting). ``success=False`` when the goal is unreachable.
    """
    scene, lattice = world.scene, world.lattice
    try:
        start = tuple(int(v) for v in lattice.index(scene.start))
        goal = tuple(int(v) for v in lattice.index(scene.goal))
    except ValueError as exc:
        raise PlanningError(f"lattice planning: {exc}") from None
    for name, point, index in (("start", scene.start, start), ("goal", scene.goal, goal)):
        if np.linalg.norm(lattice.position(index) - np.asarray(point)) > 1e-6:
            raise PlanningError(f"lattice planning: {name} {list(point)} is not a lattice point")
    t0 = time.perf_counter()
    if connectivity == 6:
        path, expanded = _lattice_bfs_path(world, start, goal)
    elif connectivity == 26:
        path, expanded = _lattice_26_path(world, start, goal)
    else:
        raise PlanningError(f"lattice connectivity must be 6 or 26, got {connectivity}")
    elapsed = time.perf_counter() - t0
    name = "astar" if connectivity == 6 else "astar26"
    settings = {"connectivity": connectivity, "delta": scene.delta, "corner_cutting": False}
    if path is None:
        return PlanResult(np.empty((0, 3)), False, float("inf"), expanded, elapsed, name, settings)
    waypoints = lattice.position(path)
    cost = float(np.linalg.norm(np.diff(waypoints, axis=0), axis=1).sum())
    return PlanResult(waypoints, True, cost, expanded, elapsed, name, settings)


# -- continuous ----------------------------------------------------------------------
def plan_continuous(
    world: World,
    planner: str,
    *,
    seed: int = 0,
    resolution: float | None = None,
    **overrides: Any,
) -> PlanResult:
    """An OMPL planner in the workspace box; waypoints in metres.

    States are tested with the robot sphere inflated by ``resolution / 2`` (default
    ``delta / 10``, shrunk to fit when start or goal is closer to an obstacle), so a motion whose points at most ``resolution`` apart are free
    is free for the real sphere everywhere; the returned path is then re-checked
    with exact swept segments (``settings["verified"]``). ``overrides`` go to
    :class:`planners.sampling.SamplingConfig` (e.g. ``max_iterations``).
    """
    from planners import sampling  # OMPL loads only when a sampling planner is asked for

    scene = world.scene
    if resolution is None:
        # delta / 10, finer where start or goal sits closer than that to an obstacle
        room = min(world.clearance(scene.start), world.clearance(scene.goal))
        resolution = min(scene.delta / 10, 1.98 * room)
        if resolution < 1e-4:
            raise PlanningError(
                f"{planner}: start or goal touches an obstacle (clearance {room:.2e} m)"
            )
    inflated = world.inflated(resolution / 2)
    for name in ("start", "goal"):
        if inflated.collides(getattr(scene, name)):
            raise PlanningError(
                f"{planner}: {name} is within resolution/2 = {resolution / 2:.4f} m of an obstacle; "
                "use a finer --resolution"
            )
    bounds = np.array([[0.0, side] for side in scene.workspace])
    result = sampling.plan(
        planner,
        bounds,
        lambda x: not inflated.collides(x),
        scene.start,
        scene.goal,
        seed=seed,
        resolution=resolution,
        **overrides,
    )
    settings = {**result.settings, "inflation": resolution / 2, "verified": False}
    if result.success:
        free = world.segments_free(result.path[:-1], result.path[1:])
        settings["verified"] = bool(free.all())
        if not free.all():  # cannot happen by construction; refuse rather than lie
            return replace(result, success=False, settings=settings)
    return replace(result, settings=settings)


def smooth(world: World, result: PlanResult) -> PlanResult:
    """Greedy shortcuts of a successful path, each checked with ``World.segment_free``."""
    if not result.success:
        return result
    from planners.smoothing import shortcut_greedy

    t0 = time.perf_counter()
    path = shortcut_greedy(result.path, segment_valid=world.segment_free)
    cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    settings = {**result.settings, "smoothed": True, "unsmoothed_cost": result.cost}
    return replace(
        result,
        path=path,
        cost=cost,
        time_s=result.time_s + time.perf_counter() - t0,
        settings=settings,
    )


def plan_uav(
    world: World, planner: UavPlanner | str, *, seed: int = 0, smoothed: bool = False, **kwargs: Any
) -> PlanResult:
    """Plan the world's scene with any :class:`UavPlanner`; waypoints in metres."""
    try:
        kind = UavPlanner(planner)
    except ValueError:
        known = ", ".join(p.value for p in UavPlanner)
        raise PlanningError(f"unknown planner {planner!r} (known: {known})") from None
    if kind in (UavPlanner.ASTAR, UavPlanner.ASTAR26):
        result = plan_lattice(world, 6 if kind is UavPlanner.ASTAR else 26)
    else:
        result = plan_continuous(world, kind.value, seed=seed, **kwargs)
    return smooth(world, result) if smoothed else result


# -- the arm ---------------------------------------------------------------------------
def plan_arm(
    arm: Any,
    q_start: np.ndarray,
    target_xyz: np.ndarray,
    planner: str = "rrt_connect",
    *,
    seed: int = 0,
    resolution: float = 0.01,
    ik_tol: float = 1e-3,
    **overrides: Any,
) -> PlanResult:
    """Joint-space path ``(N, 3)`` (rad) of ``arm`` (:class:`sim.arm.world.ArmWorld`) to a target.

    The goal configuration comes from :meth:`ArmWorld.solve_ik` (collision-free,
    within limits, end-effector within ``ik_tol`` m of ``target_xyz``); motions are
    checked with MuJoCo collisions every ``resolution`` rad.
    """
    from planners import sampling

    q_start = np.asarray(q_start, dtype=float)
    if not arm.is_valid(q_start):
        raise PlanningError(f"arm start {q_start.tolist()} is in collision or outside the limits")
    q_goal, ok = arm.solve_ik(
        np.asarray(target_xyz, float), tol=ik_tol, rng=np.random.default_rng(seed)
    )
    if not ok:
        raise PlanningError(f"no collision-free IK solution for target {list(target_xyz)}")
    result = sampling.plan(
        planner, arm.joint_limits, arm.is_valid, q_start, q_goal, seed=seed,
        resolution=resolution, **overrides,
    )  # fmt: skip
    return replace(result, settings={**result.settings, "ik_goal": q_goal.tolist()})
