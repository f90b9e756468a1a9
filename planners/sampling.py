"""Sampling-based planners in a box-bounded R^d, through OMPL's Python bindings.

References:
    S. M. LaValle, "Rapidly-exploring random trees", TR 98-11, 1998 (RRT).
    J. J. Kuffner, S. M. LaValle, "RRT-Connect", ICRA 2000.
    S. Karaman, E. Frazzoli, "Sampling-based algorithms for optimal motion
    planning", IJRR 30(7), 2011 (RRT*, PRM*).
    J. D. Gammell, S. S. Srinivasa, T. D. Barfoot, "Informed RRT*", IROS 2014;
    "Batch Informed Trees (BIT*)", ICRA 2015.
    L. E. Kavraki, P. Svestka, J.-C. Latombe, M. H. Overmars, "Probabilistic roadmaps
    for path planning in high-dimensional configuration spaces", IEEE TRA 12(4), 1996.
    I. A. Sucan, M. Moll, L. E. Kavraki, "The Open Motion Planning Library",
    IEEE RAM 19(4), 2012.

Contract. The caller gives a box ``bounds`` and a point test ``is_valid(x)``; a
straight motion is accepted when ``is_valid`` holds at points at most
``resolution`` apart along it (OMPL's discrete motion validator; the end point is
checked too). ``resolution`` is an **absolute length in the state's units** (m or
rad); it is converted to OMPL's fraction of the space's extent. Sampled checks can
miss an obstacle thinner than ``resolution`` or clip a corner by up to
``resolution / 2``: inflate obstacles by ``resolution / 2`` for a guarantee.

Determinism. ``plan(seed=s)`` calls ``ompl.util.RNG.setSeed(s + 1)`` (OMPL reserves
0) before the space and planner are made, and the planner stops on counted
iterations (termination-condition evaluations, about one per tree extension or
roadmap sample) rather than on wall-clock time. So a seed gives the same path, bit
for bit, unless the ``time_limit_s`` safety net fires (``settings["stopped_by"]``
says ``"time"`` then). The seed is process-global in OMPL: do not plan from two
threads at once.

Stopping. RRT, RRT-Connect and PRM stop at the first exact solution. The
optimizing planners (RRT*, Informed RRT*, BIT*, PRM*) use the whole iteration
budget unless ``cost_threshold`` is set (``math.inf`` = stop at the first solution).

PRM note: OMPL's ``PRM.solve`` grows the roadmap on the calling thread while a
second thread looks for a solution and alternates growth phases on a timer, which
is not reproducible, and a Python termination condition called from that thread
deadlocks on the GIL. So PRM/PRM* are driven here with ``growRoadmap`` (single
threaded, counted) in doubling batches, and the roadmap is searched with
``scipy.sparse.csgraph.dijkstra`` between batches. LazyPRM has no binding in OMPL
2.0.1 and is not offered.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from enum import StrEnum
from typing import Any

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from planners.base import PlanResult

__all__ = ["SamplingConfig", "SamplingPlanner", "plan"]

StateValidity = Callable[[np.ndarray], bool]


class SamplingPlanner(StrEnum):
    """Planners offered by :func:`plan`."""

    RRT = "rrt"
    RRT_CONNECT = "rrt_connect"
    RRT_STAR = "rrt_star"
    INFORMED_RRT_STAR = "informed_rrt_star"
    BIT_STAR = "bit_star"
    PRM = "prm"
    PRM_STAR = "prm_star"

    @property
    def optimizing(self) -> bool:
        """True for the asymptotically optimal planners (they use the full budget)."""
        return self in _OPTIMIZING


_OPTIMIZING = frozenset(
    {
        SamplingPlanner.RRT_STAR,
        SamplingPlanner.INFORMED_RRT_STAR,
        SamplingPlanner.BIT_STAR,
        SamplingPlanner.PRM_STAR,
    }
)


@dataclass(frozen=True)
class SamplingConfig:
    """Settings of one :func:`plan` call.

    Attributes:
        resolution: motion-check spacing, absolute length in state units; ``None``
            = 1 % of the bounds' diagonal (OMPL's default).
        max_iterations: deterministic budget of planner iterations.
        time_limit_s: wall-clock safety net in seconds (breaks determinism if hit).
        goal_tolerance: a path may end this close (Euclidean) to the goal; when the
            last state is not the goal, the goal is appended if that segment is valid.
        range: longest tree extension step (RRT family), state units; ``None`` = OMPL
            default (20 % of the diagonal).
        goal_bias: probability of sampling the goal (RRT, RRT*, Informed RRT*).
        cost_threshold: optimizing planners stop once the path length is at most
            this; ``None`` = use the whole budget; ``math.inf`` = first solution.
    """

    resolution: float | None = None
    max_iterations: int = 20_000
    time_limit_s: float = 10.0
    goal_tolerance: float = 1e-6
    range: float | None = None
    goal_bias: float = 0.05
    cost_threshold: float | None = None

    def __post_init__(self) -> None:
        if self.resolution is not None and not self.resolution > 0:
            raise ValueError(f"resolution must be > 0, got {self.resolution}")
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if not self.time_limit_s > 0:
            raise ValueError(f"time_limit_s must be > 0, got {self.time_limit_s}")
        if not self.goal_tolerance > 0:
            raise ValueError(f"goal_tolerance must be > 0, got {self.goal_tolerance}")
        if self.range is not None and not self.range > 0:
            raise ValueError(f"range must be > 0, got {self.range}")
        if not 0.0 <= self.goal_bias <= 1.0:
            raise ValueError(f"goal_bias must be in [0, 1], got {self.goal_bias}")


class _Budget:
    """Counted termination condition with a wall-clock safety net."""

    def __init__(self, max_iterations: int, time_limit_s: float) -> None:
        self.limit = max_iterations
        self.used = 0
        self.deadline = time.perf_counter() + time_limit_s
        self.stopped_by = "planner"

    def __call__(self) -> bool:
        if self.used >= self.limit:
            self.stopped_by = "iterations"
            return True
        if time.perf_counter() > self.deadline:
            self.stopped_by = "time"
            return True
        self.used += 1
        return False

    def batch(self, size: int) -> Callable[[], bool]:
        """A condition that also stops after ``size`` more iterations."""
        end = self.used + size
        return lambda: self.used >= end or self()

    @property
    def exhausted(self) -> bool:
        return self.stopped_by != "planner"


def _segment_valid(is_valid: StateValidity, a: np.ndarray, b: np.ndarray, res: float) -> bool:
    n = max(1, math.ceil(float(np.linalg.norm(b - a)) / res))
    return all(is_valid(a + (b - a) * (i / n)) for i in range(1, n + 1))


def _make_planner(kind: SamplingPlanner, si: ob.SpaceInformation, cfg: SamplingConfig):
    cls = {
        SamplingPlanner.RRT: og.RRT,
        SamplingPlanner.RRT_CONNECT: og.RRTConnect,
        SamplingPlanner.RRT_STAR: og.RRTstar,
        SamplingPlanner.INFORMED_RRT_STAR: og.InformedRRTstar,
        SamplingPlanner.BIT_STAR: og.BITstar,
        SamplingPlanner.PRM: og.PRM,
        SamplingPlanner.PRM_STAR: og.PRMstar,
    }[kind]
    planner = cls(si)
    if cfg.range is not None and hasattr(planner, "setRange"):
        planner.setRange(cfg.range)
    if hasattr(planner, "setGoalBias"):
        planner.setGoalBias(cfg.goal_bias)
    return planner


def _roadmap_path(planner, si: ob.SpaceInformation, d: int) -> np.ndarray | None:
    """Shortest start-goal path through a PRM roadmap (``None`` if disconnected)."""
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    if data.numStartVertices() == 0 or data.numGoalVertices() == 0:
        return None
    n = data.numVertices()
    states = [data.getVertex(i).getState() for i in range(n)]
    pts = np.array([[s[k] for k in range(d)] for s in states], dtype=float)
    rows, cols = [], []
    for i in range(n):
        for j in data.getEdges(i):
            rows.append(i)
            cols.append(j)
    if not rows:
        return None
    rows_a, cols_a = np.array(rows), np.array(cols)
    w = np.maximum(np.linalg.norm(pts[rows_a] - pts[cols_a], axis=1), 1e-12)
    graph = sp.csr_matrix((w, (rows_a, cols_a)), shape=(n, n))
    start, goal = data.getStartIndex(0), data.getGoalIndex(0)
    dist, pred = dijkstra(graph, directed=False, indices=start, return_predecessors=True)
    if not np.isfinite(dist[goal]):
        return None
    order = [goal]
    while order[-1] != start:
        order.append(int(pred[order[-1]]))
    return pts[order[::-1]]


def _solve_prm(planner, si, d, budget: _Budget, cfg: SamplingConfig, optimizing: bool):
    planner.setup()
    # Adds the start and goal milestones (and an edge between them if the straight
    # motion is valid) without growing the roadmap.
    planner.solve(ob.plannerAlwaysTerminatingCondition())
    path = None
    batch = 64
    while True:
        found = _roadmap_path(planner, si, d)
        if found is not None:
            path = found
            length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
            threshold = cfg.cost_threshold
            if not optimizing or (threshold is not None and length <= threshold):
                break
        if budget.exhausted:
            break
        planner.growRoadmapPtc(ob.PlannerTerminationCondition(budget.batch(batch)))
        batch *= 2
    return path


def plan(
    planner: SamplingPlanner | str,
    bounds: np.ndarray | Sequence[Sequence[float]],
    is_valid: StateValidity,
    start: np.ndarray | Sequence[float],
    goal: np.ndarray | Sequence[float],
    *,
    seed: int,
    config: SamplingConfig | None = None,
    **overrides: Any,
) -> PlanResult:
    """Plan a collision-free polyline from ``start`` to ``goal``.

    Args:
        planner: which planner (a :class:`SamplingPlanner` or its value).
        bounds: ``(d, 2)`` array of ``[low, high]`` per coordinate, state units.
        is_valid: ``is_valid(x) -> bool`` for a ``(d,)`` float array (a fresh copy).
        start, goal: ``(d,)`` states inside ``bounds``.
        seed: integer >= 0; same seed, same result (see module docstring).
        config: settings; ``overrides`` replace single fields, e.g.
            ``plan(..., seed=0, resolution=0.01, max_iterations=5000)``.

    Returns:
        :class:`PlanResult`: ``path`` ``(N, d)`` float waypoints (the planner's
        vertices; segments between them were checked at ``resolution``), start first
        and goal last; ``cost`` its Euclidean length; ``expanded`` the vertices of
        the planner's tree/roadmap. ``success=False`` with an empty path when no
        exact solution was found within the budget.

    Raises:
        ValueError: bad bounds, or start/goal outside the bounds or invalid.
    """
    cfg = replace(config or SamplingConfig(), **overrides)
    kind = SamplingPlanner(planner)
    box = np.asarray(bounds, dtype=float)
    if box.ndim != 2 or box.shape[1] != 2 or len(box) == 0 or np.any(box[:, 0] >= box[:, 1]):
        raise ValueError(f"bounds must be (d, 2) with low < high, got {box.tolist()}")
    d = len(box)
    q0 = np.asarray(start, dtype=float).reshape(-1)
    q1 = np.asarray(goal, dtype=float).reshape(-1)
    for name, q in (("start", q0), ("goal", q1)):
        if q.shape != (d,):
            raise ValueError(f"{name} must have {d} coordinates, got {q.tolist()}")
        if np.any(q < box[:, 0]) or np.any(q > box[:, 1]):
            raise ValueError(f"{name} {q.tolist()} is outside the bounds")
        if not is_valid(q.copy()):
            raise ValueError(f"{name} {q.tolist()} is not a valid state")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    resolution = cfg.resolution or 0.01 * float(np.linalg.norm(box[:, 1] - box[:, 0]))

    previous = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)  # planners never print
    try:
        t0 = time.perf_counter()
        ou.RNG.setSeed(int(seed) % (2**32 - 1) + 1)
        space = ob.RealVectorStateSpace(d)
        rb = ob.RealVectorBounds(d)
        for i, (lo, hi) in enumerate(box):
            rb.setLow(i, float(lo))
            rb.setHigh(i, float(hi))
        space.setBounds(rb)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(
            lambda s: bool(is_valid(np.array([s[k] for k in range(d)], dtype=float)))
        )
        si.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
        si.setup()
        pdef = ob.ProblemDefinition(si)
        s0, s1 = space.allocState(), space.allocState()
        for k in range(d):
            s0[k] = float(q0[k])
            s1[k] = float(q1[k])
        pdef.setStartAndGoalStates(s0, s1, cfg.goal_tolerance)
        objective = ob.PathLengthOptimizationObjective(si)
        if cfg.cost_threshold is not None:
            objective.setCostThreshold(ob.Cost(float(cfg.cost_threshold)))
        pdef.setOptimizationObjective(objective)
        algo = _make_planner(kind, si, cfg)
        algo.setProblemDefinition(pdef)
        budget = _Budget(cfg.max_iterations, cfg.time_limit_s)

        if kind in (SamplingPlanner.PRM, SamplingPlanner.PRM_STAR):
            path = _solve_prm(algo, si, d, budget, cfg, kind.optimizing)
        else:
            algo.setup()
            algo.solve(ob.PlannerTerminationCondition(budget))
            path = None
            if pdef.hasExactSolution():
                sol = pdef.getSolutionPath()
                path = np.array([[s[k] for k in range(d)] for s in sol.getStates()], float)
        if kind is SamplingPlanner.BIT_STAR:
            # BIT*'s getPlannerData leaves a reference cycle in the bindings (nanobind
            # then reports leaks at exit); report its iteration count instead.
            expanded = budget.used
        else:
            data = ob.PlannerData(si)
            algo.getPlannerData(data)
            expanded = int(data.numVertices())
        elapsed = time.perf_counter() - t0
    finally:
        ou.setLogLevel(previous)

    if path is not None and not np.array_equal(path[-1], q1):
        if _segment_valid(is_valid, path[-1], q1, resolution):
            path = np.vstack([path, q1])
    settings = {
        "seed": int(seed),
        **asdict(cfg),
        "resolution": resolution,
        "iterations": budget.used,
        "stopped_by": budget.stopped_by,
    }
    if path is None:
        return PlanResult(
            path=np.zeros((0, d)),
            success=False,
            cost=math.inf,
            expanded=expanded,
            time_s=elapsed,
            planner=str(kind),
            settings=settings,
        )
    return PlanResult(
        path=path,
        success=True,
        cost=float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()),
        expanded=expanded,
        time_s=elapsed,
        planner=str(kind),
        settings=settings,
    )
