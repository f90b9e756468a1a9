"""The joint-space lattice that ``mjpath/ArmReach-v0`` moves on, and its geodesic distances.

ArmReach starts every episode at the ``home`` configuration and turns joints by
``delta`` per step (eight moves, :data:`MOVES`), so every
configuration it can reach is ``home + delta * k`` for an integer offset ``k``
inside the joint limits: a 3-D lattice (125 x 63 x 101 = 795k points at delta 0.05).
A move is legal when its target is inside the limits and free of contact (the env
checks the new configuration only).

Geometry comes from the MuJoCo model (:class:`sim.arm.ArmWorld`) once per lattice, in
the ``(shoulder, elbow)`` plane only: without obstacles the arm's contacts (floor,
forearm against the base column, which turns with the yaw) and its end-effector radius
and height do not depend on the base yaw, which turns the end-effector about the
vertical axis through the base. ``tests/test_arm_lattice.py`` checks both against
MuJoCo at random lattice points.

:meth:`ArmLattice.goal_distances` is the fewest legal moves from every lattice point
to the set of points within ``sigma`` of a goal (a compiled multi-source breadth-first
search, ~14 ms on the full lattice): the yardstick of ArmReach's optimal path
length (:meth:`ArmLattice.steps_to_goal`, ``ArmReachEnv.optimal_steps``) and the
geodesic potential of :class:`learning.shaping.ArmGeodesicProgress`.
"""

from __future__ import annotations

import numba
import numpy as np

from sim.arm import ArmWorld

#: Joint increments of the eight ArmReach actions, in units of delta (thesis table 3.3).
MOVES = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [1, 1, 1], [-1, -1, -1]],
    dtype=np.int64,
)


class ArmLattice:
    """Lattice ``home + delta * k`` within the limits of an obstacle-free :class:`ArmWorld`.

    Attributes:
        home: ``(3,)`` joint angles (rad) of lattice offset 0.
        delta: joint increment (rad).
        low: ``(3,)`` integer offset of index 0 on each axis (negative).
        shape: points per axis (yaw, shoulder, elbow).
        free: bool ``shape``, no contact at the point.
        ee: float ``(*shape, 3)`` end-effector positions (m).
    """

    def __init__(self, arm: ArmWorld, delta: float) -> None:
        if arm.boxes:
            raise ValueError("ArmLattice assumes no obstacles (its contacts ignore the base yaw)")
        if not delta > 0:
            raise ValueError(f"delta must be > 0, got {delta}")
        self.home, self.delta = arm.home, float(delta)
        limits = arm.joint_limits
        # offsets k with home + delta * k inside [low, high] (the env's own test, q < low / q > high)
        self.low = np.ceil((limits[:, 0] - self.home) / delta - 1e-9).astype(np.int64)
        high = np.floor((limits[:, 1] - self.home) / delta + 1e-9).astype(np.int64)
        self.shape = tuple(int(n) for n in high - self.low + 1)
        yaw, shoulder, elbow = (self.home[a] + delta * (self.low[a] + np.arange(self.shape[a]))
                                for a in range(3))  # fmt: skip
        plane_free = np.empty(self.shape[1:], dtype=bool)
        radius = np.empty(self.shape[1:])
        height = np.empty(self.shape[1:])
        for j, s in enumerate(shoulder):
            for k, e in enumerate(elbow):
                q = np.array([0.0, s, e])
                plane_free[j, k] = not arm.collides_arm(q)
                radius[j, k], _, height[j, k] = arm.ee_position(q)
        self.free = np.broadcast_to(plane_free, self.shape).copy()
        self.ee = np.empty((*self.shape, 3))
        self.ee[..., 0] = np.cos(yaw)[:, None, None] * radius
        self.ee[..., 1] = np.sin(yaw)[:, None, None] * radius
        self.ee[..., 2] = height
        self._pad()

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
        return _multi_source_bfs(
            self._padded_free, self._padded_ee, self._offsets, goal, sigma**2, stop
        )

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


_CACHE: dict[tuple, ArmLattice] = {}


def lattice_for(arm: ArmWorld, delta: float) -> ArmLattice:
    """The :class:`ArmLattice` of an obstacle-free ``arm`` and ``delta``, built once per process
    (~40 MB, 0.15 s) and shared by every env of that geometry."""
    key = (float(delta), arm.home.tobytes(), arm.joint_limits.tobytes(), arm.config.model)
    if key not in _CACHE:
        _CACHE[key] = ArmLattice(arm, delta)
    return _CACHE[key]


@numba.njit(cache=True)
def _multi_source_bfs(free, ee, offsets, goal, sigma2, stop):  # pragma: no cover - compiled
    """Flat distances to the nearest free point within sqrt(sigma2) of goal (-1: none);
    the search ends once ``stop`` is labelled (``stop`` < 0: never).

    ``free`` has a blocked border, so ``u + offset`` of a free ``u`` never leaves the array;
    the move set is symmetric, so the moves from ``u`` are also the moves into it.
    """
    n = free.shape[0]
    dist = np.full(n, -1, np.int32)
    queue = np.empty(n, np.int64)
    tail = 0
    for u in range(n):
        if free[u]:
            d2 = (ee[u, 0] - goal[0]) ** 2 + (ee[u, 1] - goal[1]) ** 2 + (ee[u, 2] - goal[2]) ** 2
            if d2 < sigma2:
                dist[u] = 0
                queue[tail] = u
                tail += 1
    head = 0
    while head < tail:
        u = queue[head]
        head += 1
        if stop >= 0 and dist[stop] >= 0:
            break
        for offset in offsets:
            v = u + offset
            if free[v] and dist[v] < 0:
                dist[v] = dist[u] + 1
                queue[tail] = v
                tail += 1
    return dist
