"""The compiled loops of :mod:`planners.astar`: heuristic, binary-heap A*/Dijkstra, path trace.

numba-compiled (``cache=True``: compiled once per machine, kept on disk) over flat
indices of a grid padded with one blocked border cell, so no bounds checks. The
heap is a plain deterministic data structure, so results are reproducible.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _heuristic(vc, goal_c, w, alpha, a):
    d = vc.shape[0]
    total = 0.0
    for k in range(d):
        x = abs(vc[k] - goal_c[k])
        a[k] = x
        total += x
    # insertion sort, descending: d is tiny (2 or 3)
    for i in range(1, d):
        x = a[i]
        j = i - 1
        while j >= 0 and a[j] < x:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = x
    weighted = 0.0
    for k in range(d):
        weighted += w[k] * a[k]
    return max(weighted, alpha * total)


@numba.njit(cache=True)
def search_grid(
    free,
    offsets,
    moves,
    costs,
    checks,
    nchecks,
    start,
    goal,
    strides,
    w,
    alpha,
    lm,
    g,
    parent,
    stamp,
    qid,
):
    """A* from ``start`` to ``goal`` (flat padded indices); Dijkstra over all when goal < 0.

    ``stamp[v] == 2 * qid`` marks ``g[v]``/``parent[v]`` as set by this query and
    ``2 * qid + 1`` marks ``v`` closed, so the arrays never need clearing.
    Returns (goal reached, expansions).
    """
    d = strides.shape[0]
    opened = 2 * qid
    closed = opened + 1
    use_h = goal >= 0
    goal_c = np.zeros(d, np.int64)
    if use_h:
        rem = goal
        for k in range(d):
            goal_c[k] = rem // strides[k]
            rem -= goal_c[k] * strides[k]
    n_lm = lm.shape[1]
    lm_goal = lm[max(goal, 0)].copy()
    uc = np.zeros(d, np.int64)
    vc = np.zeros(d, np.int64)
    scratch = np.zeros(d, np.float64)
    cap = 4096
    hf = np.empty(cap, np.float64)
    hg = np.empty(cap, np.float64)
    hn = np.empty(cap, np.int64)

    stamp[start] = opened
    g[start] = 0.0
    parent[start] = -1
    hf[0] = 0.0
    hg[0] = 0.0
    hn[0] = start
    size = 1
    expanded = 0
    n_moves = offsets.shape[0]
    while size > 0:
        u = hn[0]
        gu = hg[0]
        size -= 1
        if size > 0:
            # sift the last entry down from the root, moving a hole instead of swapping
            lf = hf[size]
            lg = hg[size]
            ln = hn[size]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                r = c + 1
                if r < size and (hf[r] < hf[c] or (hf[r] == hf[c] and hg[r] > hg[c])):
                    c = r
                if hf[c] < lf or (hf[c] == lf and hg[c] > lg):
                    hf[i] = hf[c]
                    hg[i] = hg[c]
                    hn[i] = hn[c]
                    i = c
                else:
                    break
            hf[i] = lf
            hg[i] = lg
            hn[i] = ln
        if stamp[u] == closed or gu > g[u]:
            continue  # stale duplicate (lazy deletion instead of decrease-key)
        stamp[u] = closed
        expanded += 1
        if u == goal:
            return True, expanded
        if use_h:
            rem = u
            for k in range(d):
                uc[k] = rem // strides[k]
                rem -= uc[k] * strides[k]
        for m in range(n_moves):
            v = u + offsets[m]
            if not free[v]:
                continue
            sv = stamp[v]
            if sv == closed:
                continue
            ng = gu + costs[m]
            if sv == opened and ng >= g[v]:
                continue
            legal = True
            for c in range(nchecks[m]):
                if not free[u + checks[m, c]]:
                    legal = False
                    break
            if not legal:
                continue
            h = 0.0
            if use_h:
                for k in range(d):
                    vc[k] = uc[k] + moves[m, k]
                h = _heuristic(vc, goal_c, w, alpha, scratch)
                for j in range(n_lm):
                    a = lm[v, j]
                    b = lm_goal[j]
                    if a == np.inf or b == np.inf:
                        if a != b:
                            h = np.inf  # v and goal lie in different components
                            break
                        continue
                    if abs(a - b) > h:
                        h = abs(a - b)
                if h == np.inf:
                    continue
            stamp[v] = opened
            g[v] = ng
            parent[v] = u
            if size == cap:
                cap *= 2
                hf2 = np.empty(cap, np.float64)
                hg2 = np.empty(cap, np.float64)
                hn2 = np.empty(cap, np.int64)
                for k in range(size):  # a loop, not slices: numba's slice copy compiles
                    hf2[k] = hf[k]  # its shape-mismatch error path (~1.8 s a fresh cache)
                    hg2[k] = hg[k]
                    hn2[k] = hn[k]
                hf, hg, hn = hf2, hg2, hn2
            # sift up with a hole; ties: larger g wins (deeper node first)
            nf = ng + h
            i = size
            size += 1
            while i > 0:
                p = (i - 1) // 2
                if nf < hf[p] or (nf == hf[p] and ng > hg[p]):
                    hf[i] = hf[p]
                    hg[i] = hg[p]
                    hn[i] = hn[p]
                    i = p
                else:
                    break
            hf[i] = nf
            hg[i] = ng
            hn[i] = v
    return False, expanded


@numba.njit(cache=True)
def trace_parents(parent, goal):
    """The flat indices from the search's start to ``goal``, start first, read off ``parent``."""
    n = 0
    v = goal
    while v >= 0:
        n += 1
        v = parent[v]
    out = np.empty(n, np.int64)
    v = goal
    for i in range(n - 1, -1, -1):
        out[i] = v
        v = parent[v]
    return out
