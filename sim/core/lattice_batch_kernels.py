"""The query lists of :class:`sim.core.lattice_batch.LatticeBatch`, compiled (numba).

``LatticeBatch.tables`` asks MuJoCo only what its rule cannot settle: a point only
inside a robot-inflated obstacle AABB, a move only when it stays inside the lattice,
both its ends are free and its segment's box meets an inflated AABB. Deciding which
queries those are, over a group of up to 30 layouts and three moves, was NumPy masks
per move, a few tens of microseconds a layout; here it is one loop per group. Nothing
here decides a collision: every entry is either free by that rule or MuJoCo's answer.

Spans (:func:`sim.core.world_lattice.move_span`, per move and axis): ``lo[m, a, i]`` and
``hi[m, a, i]`` bound the coordinates the robot covers along axis ``a`` from lattice
index ``i`` under move ``m`` (move 0 is "stay": the point itself), padded to the
longest axis. An obstacle ``k`` of layout ``b`` is near when, on every axis, the span
meets ``[low[b, k, a], high[b, k, a]]`` -- the test ``LatticeBatch._near`` applied
with NumPy before, comparison for comparison.

``tests/test_lattice_batch.py`` holds the tables these lists produce equal to
``World``'s, entry for entry.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _near(low, high, lo, hi, b, m, i, j, k):
    for o in range(low.shape[1]):
        if (
            hi[m, 0, i] >= low[b, o, 0]
            and lo[m, 0, i] <= high[b, o, 0]
            and hi[m, 1, j] >= low[b, o, 1]
            and lo[m, 1, j] <= high[b, o, 1]
            and hi[m, 2, k] >= low[b, o, 2]
            and lo[m, 2, k] <= high[b, o, 2]
        ):
            return True
    return False


@numba.njit(cache=True)
def point_queries(low, high, lo, hi, nx, ny, nz):
    """The points near an obstacle of their layout -> ``(layout, flat point)`` int64 arrays,
    layout-major, points in C order (``np.nonzero`` of the near mask)."""
    n_layouts = low.shape[0]
    size = nx * ny * nz
    which = np.empty(n_layouts * size, np.int64)
    where = np.empty(n_layouts * size, np.int64)
    count = 0
    for b in range(n_layouts):
        for i in range(nx):
            for j in range(ny):
                for k in range(nz):
                    if _near(low, high, lo, hi, b, 0, i, j, k):
                        which[count] = b
                        where[count] = (i * ny + j) * nz + k
                        count += 1
    return which[:count], where[:count]


@numba.njit(cache=True)
def edge_queries(occupied, low, high, lo, hi, moves, nx, ny, nz, legal):
    """Fill ``legal`` (bool ``(B, size, K)``, zeroed) with the moves that stay inside the
    lattice between two free points, and return the ones of them a MuJoCo query must
    settle, ``(layout, source, move)`` int64 arrays, move-major then as
    :func:`point_queries`. ``occupied`` is bool ``(B, size)``; move ``m`` uses spans
    ``m + 1``."""
    n_layouts = occupied.shape[0]
    size = nx * ny * nz
    total = n_layouts * size * moves.shape[0]
    which = np.empty(total, np.int64)
    source = np.empty(total, np.int64)
    move = np.empty(total, np.int64)
    count = 0
    for m in range(moves.shape[0]):
        di, dj, dk = moves[m, 0], moves[m, 1], moves[m, 2]
        step = (di * ny + dj) * nz + dk
        for b in range(n_layouts):
            for i in range(nx):
                if not 0 <= i + di < nx:
                    continue
                for j in range(ny):
                    if not 0 <= j + dj < ny:
                        continue
                    for k in range(nz):
                        if not 0 <= k + dk < nz:
                            continue
                        src = (i * ny + j) * nz + k
                        dst = src + step
                        if occupied[b, src] or occupied[b, dst]:
                            continue
                        legal[b, src, m] = True
                        if _near(low, high, lo, hi, b, m + 1, i, j, k):
                            which[count] = b
                            source[count] = src
                            move[count] = m
                            count += 1
    return which[:count], source[:count], move[:count]


@numba.njit(cache=True)
def contact_hits(dist, geom, probe_of_geom, tolerance, hit):
    """Mark ``hit[probe]`` for every contact deeper than ``tolerance`` whose geom pair
    holds a probe's geom (``probe_of_geom`` -1 elsewhere)."""
    for c in range(dist.shape[0]):
        if dist[c] < -tolerance:
            probe = max(probe_of_geom[geom[c, 0]], probe_of_geom[geom[c, 1]])
            if probe >= 0:
                hit[probe] = True


@numba.njit(cache=True)
def arm_probes(qpos, size, rbound, aabb, contype, body_contype, geom, body, mid, quat, half,
               bits, radius, group_bits, start, n, capsule):  # fmt: skip
    """Pose probes ``0..n-1`` for queries ``start..start+n-1`` and let them collide: the
    sphere (``capsule`` False) at ``mid`` or the capsule of half-length ``half`` turned
    by ``quat``; geom ``contype`` the query's layout bit, body contype every group's.
    ``geom`` is the first probe's sphere or capsule id (a probe's two geoms alternate),
    ``body`` the first probe body's id; the model arrays are written in place."""
    for p in range(n):
        q = start + p
        g = geom + 2 * p
        qpos[p, 0], qpos[p, 1], qpos[p, 2] = mid[q, 0], mid[q, 1], mid[q, 2]
        if capsule:
            qpos[p, 3], qpos[p, 4], qpos[p, 5], qpos[p, 6] = (
                quat[q, 0],
                quat[q, 1],
                quat[q, 2],
                quat[q, 3],
            )
            h = half[q]
            size[g, 1] = h
            rbound[g] = radius + h
            aabb[g, 3] = radius
            aabb[g, 4] = radius
            aabb[g, 5] = radius + h
        else:
            qpos[p, 3], qpos[p, 4], qpos[p, 5], qpos[p, 6] = 1.0, 0.0, 0.0, 0.0
        contype[g] = bits[q]
        body_contype[body + p] = group_bits


@numba.njit(cache=True)
def park_probes(qpos, park, contype, body_contype, geom, body, n):
    """Undo :func:`arm_probes` for probes ``0..n-1``: parked, colliding with nothing."""
    for p in range(n):
        contype[geom + 2 * p] = 0
        body_contype[body + p] = 0
        for c in range(7):
            qpos[p, c] = park[p, c]
