"""Breadth-first searches over the thesis-move graph of a waypoint lattice (numba).

The graph is given by its forward edge table ``forward`` (bool ``(nx, ny, nz, 3)``,
columns +z, +y, +x; :func:`sim.uav.planning.forward_edges`): a -axis move from ``i`` is
the +axis move from ``i - e_axis``, so the table describes every undirected edge.
Nodes are flat C-order indices ``(i * ny + j) * nz + k``.

Every UavGrid episode runs three of these searches (solvability at reset, the geodesic
shaping field, the optimal length at the end) on lattices of 343 (delta 0.5) to 29 791
(delta 0.1) points; as NumPy wavefronts they were ~15 % of a training run's time, as
compiled queue searches they are a few microseconds on D4 T2.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _neighbours(forward: np.ndarray, u: int, out: np.ndarray) -> int:
    """Write the nodes one legal move from ``u`` into ``out``; returns how many."""
    nx, ny, nz = forward.shape[0], forward.shape[1], forward.shape[2]
    i = u // (ny * nz)
    j = (u // nz) % ny
    k = u % nz
    count = 0
    if k + 1 < nz and forward[i, j, k, 0]:
        out[count] = u + 1
        count += 1
    if k > 0 and forward[i, j, k - 1, 0]:
        out[count] = u - 1
        count += 1
    if j + 1 < ny and forward[i, j, k, 1]:
        out[count] = u + nz
        count += 1
    if j > 0 and forward[i, j - 1, k, 1]:
        out[count] = u - nz
        count += 1
    if i + 1 < nx and forward[i, j, k, 2]:
        out[count] = u + ny * nz
        count += 1
    if i > 0 and forward[i - 1, j, k, 2]:
        out[count] = u - ny * nz
        count += 1
    return count


@numba.njit(cache=True)
def _bfs(forward: np.ndarray, source: int, stop: int) -> np.ndarray:
    """Flat int32 moves from ``source`` (-1 unreached); ends once every node as close as
    ``stop`` is labelled (``stop`` < 0: never)."""
    n = forward.shape[0] * forward.shape[1] * forward.shape[2]
    dist = np.full(n, -1, np.int32)
    queue = np.empty(n, np.int64)
    near = np.empty(6, np.int64)
    dist[source] = 0
    queue[0] = source
    head, tail = 0, 1
    while head < tail:
        u = queue[head]
        head += 1
        if stop >= 0 and dist[stop] >= 0 and dist[u] == dist[stop]:
            break  # the wavefront of stop's distance is complete
        for m in range(_neighbours(forward, u, near)):
            v = near[m]
            if dist[v] < 0:
                dist[v] = dist[u] + 1
                queue[tail] = v
                tail += 1
    return dist


@numba.njit(cache=True)
def _components(forward: np.ndarray) -> np.ndarray:
    """Flat component labels, numbered in order of each component's smallest node."""
    n = forward.shape[0] * forward.shape[1] * forward.shape[2]
    labels = np.full(n, -1, np.int64)
    queue = np.empty(n, np.int64)
    near = np.empty(6, np.int64)
    label = 0
    for s in range(n):
        if labels[s] >= 0:
            continue
        labels[s] = label
        queue[0] = s
        head, tail = 0, 1
        while head < tail:
            u = queue[head]
            head += 1
            for m in range(_neighbours(forward, u, near)):
                v = near[m]
                if labels[v] < 0:
                    labels[v] = label
                    queue[tail] = v
                    tail += 1
        label += 1
    return labels


def _flat(shape: tuple[int, ...], index: tuple[int, ...]) -> int:
    return int(np.ravel_multi_index(tuple(int(i) for i in index), shape))


def distance_field(
    forward: np.ndarray, goal: tuple[int, ...], stop_at: tuple[int, ...] | None = None
) -> np.ndarray:
    """Fewest moves from every waypoint to ``goal``; -1 where unreachable (int32, lattice shape).

    With ``stop_at``, only the waypoints at most as far from the goal as ``stop_at``
    are labelled (the search ends there); farther ones stay -1.
    """
    forward = np.ascontiguousarray(forward, dtype=np.bool_)
    shape = forward.shape[:3]
    stop = -1 if stop_at is None else _flat(shape, stop_at)
    return _bfs(forward, _flat(shape, goal), stop).reshape(shape)


def steps(forward: np.ndarray, start: tuple[int, ...], goal: tuple[int, ...]) -> int:
    """Fewest moves from ``start`` to ``goal``; -1 if unreachable."""
    forward = np.ascontiguousarray(forward, dtype=np.bool_)
    shape = forward.shape[:3]
    goal_flat = _flat(shape, goal)
    return int(_bfs(forward, _flat(shape, start), goal_flat)[goal_flat])


@numba.njit(cache=True)
def _steps_many(forward: np.ndarray, envs: np.ndarray, ends: np.ndarray) -> np.ndarray:
    ny, nz = forward.shape[2], forward.shape[3]
    out = np.empty(len(envs), np.int64)
    for m in range(len(envs)):
        s = (ends[m, 0] * ny + ends[m, 1]) * nz + ends[m, 2]
        g = (ends[m, 3] * ny + ends[m, 4]) * nz + ends[m, 5]
        out[m] = _bfs(forward[envs[m]], s, g)[g]
    return out


def steps_many(forward: np.ndarray, envs: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """:func:`steps` of many lattices in one compiled call: ``forward`` bool ``(N, nx, ny,
    nz, 3)``, the lattices ``envs`` int ``(k,)`` asked for, ``ends`` int ``(k, 6)`` each one's
    start and goal indices; returns int64 ``(k,)`` (-1 where unreachable). A batched env
    asks this at every step where episodes end, as many searches as ended."""
    forward = np.ascontiguousarray(forward, dtype=np.bool_)
    envs = np.ascontiguousarray(envs, dtype=np.int64)
    ends = np.ascontiguousarray(ends, dtype=np.int64).reshape(len(envs), 6)
    return _steps_many(forward, envs, ends)


def component_labels(forward: np.ndarray) -> np.ndarray:
    """Connected-component label of every waypoint (int64, lattice shape)."""
    forward = np.ascontiguousarray(forward, dtype=np.bool_)
    return _components(forward).reshape(forward.shape[:3])
