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
def _node_moves(forward: np.ndarray, i: int, j: int, k: int) -> int:
    """The legal moves from lattice index ``i, j, k`` as bits: +z, -z, +y, -y, +x, -x are
    bits 0..5 (a -axis move is the +axis move of the node below)."""
    nx, ny, nz = forward.shape[0], forward.shape[1], forward.shape[2]
    m = 0
    if k + 1 < nz and forward[i, j, k, 0]:
        m |= 1
    if k > 0 and forward[i, j, k - 1, 0]:
        m |= 2
    if j + 1 < ny and forward[i, j, k, 1]:
        m |= 4
    if j > 0 and forward[i, j - 1, k, 1]:
        m |= 8
    if i + 1 < nx and forward[i, j, k, 2]:
        m |= 16
    if i > 0 and forward[i - 1, j, k, 2]:
        m |= 32
    return m


@numba.njit(cache=True, inline="always")
def _offsets(forward: np.ndarray) -> np.ndarray:
    """Each move bit's flat offset, in :func:`_node_moves`' order."""
    ny, nz = forward.shape[1], forward.shape[2]
    return np.array([1, -1, nz, -nz, ny * nz, -ny * nz], np.int64)


@numba.njit(cache=True)
def _moves(forward: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every node's :func:`_node_moves` bits, and each bit's flat offset. Reading the
    table once per node into bits, not branching on it per visit, halves a search on D4
    T2 (fewer mispredicted branches)."""
    nx, ny, nz = forward.shape[0], forward.shape[1], forward.shape[2]
    bits = np.zeros(nx * ny * nz, np.int64)
    u = 0
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                bits[u] = _node_moves(forward, i, j, k)
                u += 1
    return bits, _offsets(forward)


@numba.njit(cache=True)
def _bfs(forward: np.ndarray, source: int, stop: int) -> np.ndarray:
    """Flat int32 moves from ``source`` (-1 unreached); ends once every node as close as
    ``stop`` is labelled (``stop`` < 0: never)."""
    bits, offsets = _moves(forward)
    n = bits.shape[0]
    dist = np.full(n, -1, np.int32)
    queue = np.empty(n, np.int64)
    dist[source] = 0
    queue[0] = source
    head, tail = 0, 1
    while head < tail:
        u = queue[head]
        head += 1
        if stop >= 0 and dist[stop] >= 0 and dist[u] == dist[stop]:
            break  # the wavefront of stop's distance is complete
        m = bits[u]
        for b in range(6):
            if (m >> b) & 1:
                v = u + offsets[b]
                if dist[v] < 0:
                    dist[v] = dist[u] + 1
                    queue[tail] = v
                    tail += 1
    return dist


@numba.njit(cache=True)
def _components(forward: np.ndarray) -> np.ndarray:
    """Flat component labels, numbered in order of each component's smallest node."""
    bits, offsets = _moves(forward)
    n = bits.shape[0]
    labels = np.full(n, -1, np.int64)
    queue = np.empty(n, np.int64)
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
            m = bits[u]
            for b in range(6):
                if (m >> b) & 1:
                    v = u + offsets[b]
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


@numba.njit(cache=True)
def _fewest(forward: np.ndarray, source: int, target: int) -> int:
    """Fewest moves from ``source`` to ``target`` (-1: unreachable), by A* on the
    Manhattan distance to ``target``.

    The heuristic is exact on a free lattice and consistent (a move changes it by one),
    so ``f = g + h`` never falls along a path and rises by 0 (a move toward the target)
    or 2 (away). The search works one ``f`` level at a time: on level ``f`` every node
    has ``g = f - h``, whichever way it was reached, so the first time the target is
    taken off a level, ``f`` is its distance. Within a level a stack (last in, first out)
    dives toward the target, so an open lattice costs about a path's worth of nodes, not
    the breadth-first search's whole ball (~20x fewer on D4 T2).
    """
    nx, ny, nz = forward.shape[0], forward.shape[1], forward.shape[2]
    n = nx * ny * nz
    ti, tj, tk = target // (ny * nz), (target // nz) % ny, target % nz
    level = np.full(n, -1, np.int64)  # the lowest f a node was queued at (-1: never)
    done = np.zeros(n, np.bool_)
    now = np.empty(2 * n + 1, np.int64)  # this level's stack
    later = np.empty(n + 1, np.int64)  # the next level's (f + 2)
    offsets = _offsets(forward)
    si, sj, sk = source // (ny * nz), (source // nz) % ny, source % nz
    f = abs(si - ti) + abs(sj - tj) + abs(sk - tk)
    level[source] = f
    now[0] = source
    top, n_later = 1, 0
    while top > 0:
        while top > 0:
            top -= 1
            u = now[top]
            if done[u] or level[u] != f:
                continue  # expanded already, or queued again lower
            if u == target:
                return f
            done[u] = True
            i, j, k = u // (ny * nz), (u // nz) % ny, u % nz
            h = abs(i - ti) + abs(j - tj) + abs(k - tk)
            m = _node_moves(forward, i, j, k)
            for b in range(6):
                if not (m >> b) & 1:
                    continue
                v = u + offsets[b]
                if done[v]:
                    continue
                # the move changes one coordinate by one: h changes by exactly one
                vi, vj, vk = v // (ny * nz), (v // nz) % ny, v % nz
                fv = f - h + 1 + abs(vi - ti) + abs(vj - tj) + abs(vk - tk)
                if level[v] >= 0 and level[v] <= fv:
                    continue
                level[v] = fv
                if fv == f:
                    now[top] = v
                    top += 1
                else:
                    later[n_later] = v
                    n_later += 1
        # the next level: f + 2, its nodes those still queued there
        f += 2
        for q in range(n_later):
            v = later[q]
            if not done[v] and level[v] == f:
                now[top] = v
                top += 1
        n_later = 0
    return -1


def steps(forward: np.ndarray, start: tuple[int, ...], goal: tuple[int, ...]) -> int:
    """Fewest moves from ``start`` to ``goal``; -1 if unreachable."""
    forward = np.ascontiguousarray(forward, dtype=np.bool_)
    shape = forward.shape[:3]
    return int(_fewest(forward, _flat(shape, start), _flat(shape, goal)))


@numba.njit(cache=True)
def _steps_many(forward: np.ndarray, envs: np.ndarray, ends: np.ndarray) -> np.ndarray:
    ny, nz = forward.shape[2], forward.shape[3]
    out = np.empty(len(envs), np.int64)
    for m in range(len(envs)):
        s = (ends[m, 0] * ny + ends[m, 1]) * nz + ends[m, 2]
        g = (ends[m, 3] * ny + ends[m, 4]) * nz + ends[m, 5]
        out[m] = _fewest(forward[envs[m]], s, g)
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


@numba.njit(cache=True)
def _components_many(forward: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    out = np.empty((forward.shape[0], occupied.shape[1]), np.int64)
    for b in range(forward.shape[0]):
        labels = _components(forward[b])
        for p in range(occupied.shape[1]):  # element by element: a row assignment's shape
            out[b, p] = -1 if occupied[b, p] else labels[p]  # check costs ~1 s to compile
    return out


def component_labels_many(forward: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """:func:`component_labels` of many lattices in one compiled call, occupied points -1
    (:func:`sim.core.layouts.components`' labels): ``forward`` bool ``(B, nx, ny, nz,
    3)``, ``occupied`` bool ``(B, nx, ny, nz)``; returns int64 ``(B, nx, ny, nz)``."""
    forward = np.ascontiguousarray(forward, dtype=np.bool_)
    occupied = np.ascontiguousarray(occupied, dtype=np.bool_).reshape(len(forward), -1)
    return _components_many(forward, occupied).reshape(forward.shape[:4])


def component_labels(forward: np.ndarray) -> np.ndarray:
    """Connected-component label of every waypoint (int64, lattice shape)."""
    forward = np.ascontiguousarray(forward, dtype=np.bool_)
    return _components(forward).reshape(forward.shape[:3])
