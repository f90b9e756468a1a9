"""Compiled multi-source breadth-first searches on :class:`sim.arm.lattice.ArmLattice`'s
padded, flattened lattice (a one-point border of blocked points, so no bounds checks):
the fewest moves from every point to the set of free points within ``sqrt(sigma2)`` of
the goal, ~14 ms on the 795k points of delta 0.05."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _goal_sources(free, ee, goal, sigma2):  # pragma: no cover - compiled
    """Both searches' start: distance 0 and a queue entry for every free point within
    ``sqrt(sigma2)`` of ``goal``, -1 elsewhere. Returns ``(dist, queue, tail)``."""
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
    return dist, queue, tail


@numba.njit(cache=True)
def multi_source_bfs(free, ee, offsets, goal, sigma2, stop):  # pragma: no cover - compiled
    """Flat distances to the nearest free point within sqrt(sigma2) of goal (-1: none);
    the search ends once ``stop`` is labelled (``stop`` < 0: never).

    ``free`` has a blocked border, so ``u + offset`` of a free ``u`` never leaves the array;
    the move set is symmetric, so the moves from ``u`` are also the moves into it.
    """
    dist, queue, tail = _goal_sources(free, ee, goal, sigma2)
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


@numba.njit(cache=True)
def multi_source_bfs_edges(free, legal, ee, offsets, goal, sigma2, stop):  # pragma: no cover
    """:func:`multi_source_bfs` over the legal moves ``legal`` ``(n, 8)`` only.

    The search runs from the goal set outwards, so it enters ``v = u + offsets[a]``
    through the reverse move of ``a`` from ``v`` (row ``a ^ 1`` of :data:`MOVES`),
    which is legal exactly when the forward one from ``u`` is.
    """
    dist, queue, tail = _goal_sources(free, ee, goal, sigma2)
    head = 0
    while head < tail:
        u = queue[head]
        head += 1
        if stop >= 0 and dist[stop] >= 0:
            break
        for a in range(offsets.shape[0]):
            v = u + offsets[a]
            if legal[u, a] and dist[v] < 0:
                dist[v] = dist[u] + 1
                queue[tail] = v
                tail += 1
    return dist
