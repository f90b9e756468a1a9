"""The joint-space lattice that ``mjpath/ArmReach-v0`` moves on, and its geodesic distances.

ArmReach starts every episode at the ``home`` configuration and turns joints by
``delta`` per step (eight moves, :data:`MOVES`), so every
configuration it can reach is ``home + delta * k`` for an integer offset ``k``
inside the joint limits: a 3-D lattice (125 x 63 x 101 = 795k points at delta 0.05).
A move is legal when its target is inside the limits and free of contact (the env
checks the new configuration only).

Geometry comes from the MuJoCo model (:class:`sim.arm.world.ArmWorld`) once per lattice, in
the ``(shoulder, elbow)`` plane only: without obstacles the arm's contacts (floor,
forearm against the base column, which turns with the yaw) and its end-effector radius
and height do not depend on the base yaw, which turns the end-effector about the
vertical axis through the base. ``tests/test_arm_lattice.py`` checks both against
MuJoCo at random lattice points.

:meth:`ArmLattice.goal_distances` is the fewest legal moves from every lattice point
to the set of points within ``sigma`` of a goal (a compiled multi-source breadth-first
search, ~14 ms on the full lattice): the yardstick of ArmReach's optimal path
length (:meth:`ArmLattice.steps_to_goal`, ``ArmReachEnv.optimal_steps``) and the
geodesic potential of :class:`learning.dqn.shaping.ArmGeodesicProgress`.

**Among boxes** (an :class:`ArmWorld` holding boxes: the arm-boxes scenes) the yaw no longer
drops out. The floor and self contacts still come from the yaw-0 plane; the boxes are
answered per point and per edge by :mod:`sim.arm.sweep`: a point is free when its
MuJoCo clearance to the boxes is positive, and an edge (a move) is legal only when
its whole swept motion is certified free (clearance certificate with a displacement
bound, never sampled). :attr:`ArmLattice.legal` holds the legal moves and the search
follows it. Building it costs seconds at delta 0.05 with three boxes (4.5-7.6 s on
2026-12-15, ~750k MuJoCo clearance queries; most points are settled by a NumPy lower
bound, MuJoCo answers the ones near a box). :func:`bounded_box_lattice` is the
bounds-only stand-in (~0.3 s) where no certificate is needed.
"""

from __future__ import annotations

import copy

import numpy as np

from sim.arm import sweep as arm_sweep
from sim.arm.lattice_bfs import multi_source_bfs, multi_source_bfs_edges
from sim.arm.world import ArmWorld

#: Joint increments of the eight ArmReach actions, in units of delta (thesis table 3.3).
MOVES = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [1, 1, 1], [-1, -1, -1]],
    dtype=np.int64,
)


class ArmLattice:
    """Lattice ``origin + delta * k`` within the limits of an :class:`ArmWorld`.

    Args:
        arm: the geometry; its boxes (if any) are modelled, see the module doc.
        delta: joint increment (rad).
        origin: ``(3,)`` joint angles (rad) of offset 0; the ``home`` keyframe when None.

    Attributes:
        home: ``(3,)`` joint angles (rad) of lattice offset 0 (the origin).
        delta: joint increment (rad).
        low: ``(3,)`` integer offset of index 0 on each axis (negative).
        shape: points per axis (yaw, shoulder, elbow).
        free: bool ``shape``, no contact at the point.
        ee: float ``(*shape, 3)`` end-effector positions (m).
        legal: bool ``(*shape, 8)`` the :data:`MOVES` allowed from each point (the
            target free and, among boxes, the swept motion certified free); None
            without boxes, where a move is legal exactly when its target is free.
        box_clearance: float ``shape`` (m) lower bound on the clearance to the boxes
            (MuJoCo's, capped at the largest move's displacement, where it was asked);
            None without boxes.
    """

    def __init__(self, arm: ArmWorld, delta: float, origin: np.ndarray | None = None) -> None:
        if not delta > 0:
            raise ValueError(f"delta must be > 0, got {delta}")
        self.home = arm.home if origin is None else np.asarray(origin, dtype=float).copy()
        self.delta = float(delta)
        limits = arm.joint_limits
        # offsets k with home + delta * k inside [low, high] (the env's own test, q < low / q > high)
        self.low = np.ceil((limits[:, 0] - self.home) / delta - 1e-9).astype(np.int64)
        high = np.floor((limits[:, 1] - self.home) / delta + 1e-9).astype(np.int64)
        self.shape = tuple(int(n) for n in high - self.low + 1)
        yaw, shoulder, elbow = (self.home[a] + delta * (self.low[a] + np.arange(self.shape[a]))
                                for a in range(3))  # fmt: skip
        self.axes = (yaw, shoulder, elbow)
        boxes = arm.boxes
        if boxes:
            arm.set_boxes(())  # the plane pass sees the floor and self contacts only
        try:
            plane_free = np.empty(self.shape[1:], dtype=bool)
            radius = np.empty(self.shape[1:])
            height = np.empty(self.shape[1:])
            for j, s in enumerate(shoulder):
                for k, e in enumerate(elbow):
                    q = np.array([0.0, s, e])
                    plane_free[j, k] = not arm.collides_arm(q)
                    radius[j, k], _, height[j, k] = arm.ee_position(q)
        finally:
            if boxes:
                arm.set_boxes(boxes)
        self.free = np.broadcast_to(plane_free, self.shape).copy()
        self.ee = np.empty((*self.shape, 3))
        self.ee[..., 0] = np.cos(yaw)[:, None, None] * radius
        self.ee[..., 1] = np.sin(yaw)[:, None, None] * radius
        self.ee[..., 2] = height
        self.legal: np.ndarray | None = None
        self.box_clearance: np.ndarray | None = None
        if boxes:
            self._model_boxes(arm)
        self._pad()

    def _model_boxes(self, arm: ArmWorld) -> None:
        """Box-aware ``free`` and ``legal`` (see :mod:`sim.arm.sweep`)."""
        yaw, shoulder, elbow = self.axes
        reach = arm_sweep.joint_reach(arm)
        bounds = np.array([arm_sweep.displacement(reach, self.delta * m) for m in MOVES[0::2]])
        margin = float(bounds.max())  # MuJoCo's clearance is capped here: no edge needs more
        ends, radius = arm_sweep.plane_capsules(arm, shoulder, elbow)
        centres = np.array([b.center for b in arm.boxes], dtype=float)
        halves = np.array([b.half_extents for b in arm.boxes], dtype=float)
        clear, upper = arm_sweep.box_clearance_bounds(ends, radius, yaw, centres, halves)
        self.free &= upper >= 0  # upper < 0: a capsule ball reaches into a box
        exact = np.zeros(self.shape, dtype=bool)
        pairs = arm.box_pairs()

        def settle(idx: np.ndarray) -> None:
            """MuJoCo's clearance at the points ``idx`` (K, 3) not yet asked."""
            for i, j, k in idx:
                if not exact[i, j, k]:
                    q = np.array([yaw[i], shoulder[j], elbow[k]])
                    clear[i, j, k] = arm.clearance_boxes(q, margin, pairs)
                    exact[i, j, k] = True

        settle(np.argwhere(self.free & (clear <= 0)))
        self.free &= clear > 0
        self.box_clearance = clear  # m: MuJoCo's (capped) where asked, else the lower bound
        legal = np.zeros((*self.shape, 8), dtype=bool)
        for f, move in enumerate(MOVES[0::2]):  # +yaw, +shoulder, +elbow, +all
            lo = tuple(slice(0, n - int(m)) for n, m in zip(self.shape, move, strict=True))
            hi = tuple(slice(int(m), n) for n, m in zip(self.shape, move, strict=True))
            both = self.free[lo] & self.free[hi]
            hard = np.argwhere(both & (clear[lo] + clear[hi] <= bounds[f]))
            settle(hard)  # exact clearances at both ends before any halving
            settle(hard + move)
            easy = both & (clear[lo] + clear[hi] > bounds[f])
            ok = easy.copy()
            for idx in np.argwhere(both & ~easy):
                a = tuple(idx)
                b = tuple(idx + move)
                qa = np.array([self.axes[d][a[d]] for d in range(3)])
                ok[a] = arm_sweep.motion_free(
                    arm, qa, qa + self.delta * move, clear[a], clear[b], bounds[f], pairs=pairs
                )
            legal[(*lo, 2 * f)] = ok  # the forward move from the low end
            legal[(*hi, 2 * f + 1)] = ok  # and its reverse from the high end
        self.legal = legal
        self.box_clearance = clear

    def move_legal(self, index: tuple[int, int, int], action: int) -> bool:
        """Whether move ``action`` (a :data:`MOVES` row) from lattice ``index`` is legal."""
        target = np.array(index) + MOVES[action]
        if np.any(target < 0) or np.any(target >= self.shape):
            return False
        if self.legal is not None:
            return bool(self.legal[(*index, action)])
        return bool(self.free[tuple(target)])

    def q_of(self, index: tuple[int, int, int]) -> np.ndarray:
        """``(3,)`` joint angles (rad) of a lattice index."""
        return self.home + self.delta * (self.low + np.asarray(index))

    def index(self, q: np.ndarray) -> tuple[int, int, int]:
        """Lattice index of joint angles ``q`` (rad); ValueError off the lattice."""
        offset = (np.asarray(q, dtype=float) - self.home) / self.delta
        k = np.rint(offset).astype(np.int64)
        index = k - self.low
        if np.any(np.abs(offset - k) > 1e-6) or np.any(index < 0) or np.any(index >= self.shape):
            raise ValueError(f"q = {np.asarray(q).tolist()} is not on the lattice")
        return int(index[0]), int(index[1]), int(index[2])

    def goal_distances(self, goal: np.ndarray, sigma: float) -> np.ndarray:
        """Fewest legal moves from each point to one within ``sigma`` of ``goal`` (int32 ``shape``).

        -1 where no goal point can be reached, and on points in contact.
        """
        return self._search(goal, sigma, -1).reshape(self._padded_shape)[1:-1, 1:-1, 1:-1]

    def steps_to_goal(self, q: np.ndarray, goal: np.ndarray, sigma: float) -> int:
        """Fewest legal moves from joint angles ``q`` to within ``sigma`` of ``goal`` (-1: none)."""
        index = np.array(self.index(q)) + 1
        _, ny, nz = self._padded_shape
        stop = int((index[0] * ny + index[1]) * nz + index[2])
        return int(self._search(goal, sigma, stop)[stop])

    def _search(self, goal: np.ndarray, sigma: float, stop: int) -> np.ndarray:
        goal = np.asarray(goal, dtype=np.float64)
        if self._padded_legal is not None:
            return multi_source_bfs_edges(
                self._padded_free, self._padded_legal, self._padded_ee, self._offsets, goal,
                sigma**2, stop,
            )  # fmt: skip
        return multi_source_bfs(
            self._padded_free, self._padded_ee, self._offsets, goal, sigma**2, stop
        )

    def path_to_goal(self, q: np.ndarray, goal: np.ndarray, sigma: float) -> np.ndarray | None:
        """Fewest-move joint path ``(N, 3)`` (rad) from ``q`` to within ``sigma`` of ``goal``.

        Descends the distance field, taking the first :data:`MOVES` row that lowers it
        (deterministic). None when no goal point can be reached.
        """
        dist = self.goal_distances(goal, sigma)
        index = self.index(q)
        if dist[index] < 0:
            return None
        out = [self.q_of(index)]
        while dist[index] > 0:
            for action, move in enumerate(MOVES):
                nxt = tuple(int(v) for v in np.array(index) + move)
                if self.move_legal(index, action) and dist[nxt] == dist[index] - 1:
                    index = nxt
                    break
            else:  # pragma: no cover - a BFS field always has a lower neighbour
                raise RuntimeError("distance field without a descent")
            out.append(self.q_of(index))
        return np.array(out)

    def with_edges(self) -> ArmLattice:
        """A copy with its own explicit :attr:`legal` table, for :meth:`forbid`.

        Without a table a move is legal when both its ends are free (the answers do not
        change); with one, the table is copied. ``free`` and ``ee`` stay shared (read-only).
        """
        out = copy.copy(self)
        if self.legal is None:
            legal = np.zeros((*self.shape, 8), dtype=bool)
            for a, move in enumerate(MOVES):
                src = tuple(
                    slice(max(0, -m), n - max(0, m)) for n, m in zip(self.shape, move, strict=True)
                )
                dst = tuple(
                    slice(max(0, m), n + min(0, m)) for n, m in zip(self.shape, move, strict=True)
                )
                legal[(*src, a)] = self.free[src] & self.free[dst]
        else:
            legal = self.legal.copy()
        out.legal = legal
        out._pad_legal()
        return out

    def forbid(self, index: tuple[int, int, int], actions: np.ndarray) -> int:
        """Make the moves ``actions`` (:data:`MOVES` rows) from lattice ``index`` illegal, and
        their reverses into it, so the search stops using them. Needs an explicit table
        (:meth:`with_edges`). Returns how many were legal before."""
        if self.legal is None:
            raise ValueError("forbid needs an explicit legal table: use ArmLattice.with_edges()")
        here = np.asarray(index, dtype=np.int64)
        _, ny, nz = self._padded_shape
        flat = int(((here[0] + 1) * ny + here[1] + 1) * nz + here[2] + 1)
        dropped = 0
        for a in np.asarray(actions, dtype=np.int64).reshape(-1):
            if not self.legal[(*index, a)]:
                continue  # already illegal (a legal move's target is always inside the lattice)
            back = a ^ 1  # MOVES pairs each move with its reverse
            self.legal[(*index, a)] = False
            self.legal[(*(here + MOVES[a]), back)] = False
            self._padded_legal[flat, a] = False
            self._padded_legal[flat + self._offsets[a], back] = False
            dropped += 1
        return dropped

    def _pad(self) -> None:
        """Copies with a one-point border of blocked points, so the search needs no bounds checks."""
        self._padded_shape = tuple(n + 2 for n in self.shape)
        free = np.zeros(self._padded_shape, dtype=bool)
        free[1:-1, 1:-1, 1:-1] = self.free
        ee = np.full((*self._padded_shape, 3), np.inf)
        ee[1:-1, 1:-1, 1:-1] = self.ee
        self._padded_free, self._padded_ee = free.reshape(-1), ee.reshape(-1, 3)
        _, ny, nz = self._padded_shape
        self._offsets = MOVES @ np.array([ny * nz, nz, 1], dtype=np.int64)
        self._pad_legal()

    def _pad_legal(self) -> None:
        self._padded_legal = None
        if self.legal is not None:
            legal = np.zeros((*self._padded_shape, 8), dtype=bool)
            legal[1:-1, 1:-1, 1:-1] = self.legal
            self._padded_legal = legal.reshape(-1, 8)


_CACHE: dict[tuple, ArmLattice] = {}
_CAPSULES: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def bounded_box_lattice(arm: ArmWorld, delta: float, *, optimistic: bool = True) -> ArmLattice:
    """The obstacle-free lattice of ``arm`` less the points its boxes occupy, by bounds alone.

    A fast stand-in (~0.1 s against seconds) for the MuJoCo-certified box-aware
    :class:`ArmLattice` where a search over free points is enough, as for a shaping
    potential: no MuJoCo query per point, only the NumPy capsule-to-box bounds of
    :func:`sim.arm.sweep.box_clearance_bounds`. ``optimistic``: a point is removed only when
    a capsule ball certainly reaches into a box (``upper < 0``), so the free set holds every
    point MuJoCo calls free; otherwise only the points proved free are kept (``lower > 0``),
    a subset of them. Moves are legal when their target is free, the kinematic step rule of
    ``ArmReachObstacles-v0``; swept motions are not certified (:attr:`ArmLattice.legal` is
    None). Without boxes this is :func:`lattice_for` itself.
    """
    boxes = arm.boxes
    if not boxes:
        return lattice_for(arm, delta)
    arm.set_boxes(())
    try:
        base = lattice_for(arm, delta)
    finally:
        arm.set_boxes(boxes)
    yaw, shoulder, elbow = base.axes
    key = (float(delta), arm.home.tobytes(), arm.config.model)
    if key not in _CAPSULES:  # the yaw-0 capsules depend on the arm only
        _CAPSULES[key] = arm_sweep.plane_capsules(arm, shoulder, elbow)
    ends, radius = _CAPSULES[key]
    centres = np.array([b.center for b in boxes], dtype=float)
    halves = np.array([b.half_extents for b in boxes], dtype=float)
    lower, upper = arm_sweep.box_clearance_bounds(ends, radius, yaw, centres, halves)
    out = copy.copy(base)
    out.free = base.free & ((upper >= 0) if optimistic else (lower > 0))
    out._pad()
    return out


def lattice_for(arm: ArmWorld, delta: float) -> ArmLattice:
    """The :class:`ArmLattice` of an obstacle-free ``arm`` and ``delta``, built once per process
    (~40 MB, 0.15 s) and shared by every env of that geometry."""
    if arm.boxes:
        raise ValueError("lattice_for caches obstacle-free lattices; build ArmLattice(arm, delta)")
    key = (float(delta), arm.home.tobytes(), arm.joint_limits.tobytes(), arm.config.model)
    if key not in _CACHE:
        _CACHE[key] = ArmLattice(arm, delta)
    return _CACHE[key]
