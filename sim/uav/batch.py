"""Batched UavGrid rules: N kinematic moves, observations and rewards in one numba call.

:class:`sim.envs.uav_grid_vector.UavGridVectorEnv` steps N agents, each on its own
edge table, with :func:`step_batch`; it reproduces :meth:`UavGridTask.move`,
:meth:`UavGridEnv._obs` and the reward of :meth:`UavGridEnv.step` (``sim.envs.uav_grid``,
the spec) bit for bit, which ``tests/test_uav_grid_vector.py`` checks trajectory by
trajectory against single envs.

Bit-for-bit needs one piece of care: the single env measures distances with
``math.dist`` and ``math.hypot``, whose CPython 3.10/3.11 algorithm (``vector_norm``
in ``Modules/mathmodule.c``: power-of-two scaling, Veltkamp splitting, three compensated
accumulators, one differential correction of the square root) is *not* the plain
``sqrt(x*x + y*y + z*z)`` that NumPy computes; the two differ in the last bit for
some inputs (not on D4 T2's binary-exact 0.5 m lattice, but on the 0.1 m ones).
:func:`vector_norm` is that algorithm, operation for operation (numba compiles it
without fast-math, so no FMA contraction reorders it); ``tests/test_uav_grid_vector.py``
compares it with ``math.dist`` on random and lattice inputs, so a CPython that changes
the algorithm is caught there.

Array layout (N envs, lattice ``(nx, ny, nz)``): ``state`` int64 ``(N, 13)``
(columns ``S_*``: waypoint, start and goal indices, steps, collisions, moves, reset
pending); ``plus`` bool ``(N, nx, ny, nz, 3)`` forward edge tables
(:func:`sim.uav.planning.forward_edges`); ``blocked`` bool ``(N, nx, ny, nz, 6)``
(:func:`sim.envs.uav_grid.blocked_table`, or ``(N, 1, 1, 1, 6)`` unused); ``goal``
float64 ``(N, 3)`` (m); ``boxes`` float64 ``(N, n_boxes, 2, 3)`` centre and half
extents (m); ``cylinders`` float64 ``(N, n_cylinders, 3)`` centre x, y and radius (m).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sim.uav.config import ObsMode, RewardMode, UavGridConfig
from sim.uav.task import ACTION_AXES

#: ``ACTION_AXES`` of the single env as an array: per action (axis, sign, edge column).
ACTIONS = np.array(ACTION_AXES, dtype=np.int64)

# indices of step_batch's ``params`` and ``flags``
P_DELTA, P_SIGMA, P_SIDE, P_GOAL, P_STEP, P_DIST, P_PROG_STEP, P_CRASH = range(8)
F_RELATIVE, F_PROGRESS, F_BLOCKED, F_MAX_STEPS = range(4)
# columns of step_batch's int64 ``state``: waypoint, start and goal indices, counters, and
# whether the episode has ended (its reset is due)
S_INDEX, S_START, S_GOAL, S_STEPS, S_COLLISIONS, S_MOVES, S_PENDING = 0, 3, 6, 9, 10, 11, 12
STATE_COLUMNS = 13
# rows of step_batch's float64 and bool outputs
O_DISTANCE, O_PATH, O_TERMS, O_REWARD = 0, 1, 2, 7
B_TERMINATED, B_TRUNCATED, B_COLLISION, B_OUT_OF_BOUNDS, B_SUCCESS = range(5)
#: the reward terms (rows O_TERMS..O_TERMS + 4), in ``info`` order
TERMS = ("reward_step", "reward_distance", "reward_progress", "reward_collision", "reward_goal")


def kernel_constants(config: UavGridConfig) -> tuple[np.ndarray, np.ndarray]:
    """``(params float64 (8,), flags int64 (4,))`` of ``config`` for :func:`step_batch`."""
    params = np.array(
        [
            config.delta,
            config.tolerance,
            config.side,
            config.goal_reward,
            config.step_penalty,
            config.distance_weight,
            config.progress_step_cost,
            config.collision_penalty,
        ],
        dtype=np.float64,
    )
    flags = np.array(
        [
            config.obs_mode is ObsMode.RELATIVE,
            config.reward_mode is RewardMode.PROGRESS,
            config.observe_blocked,
            config.max_steps,
        ],
        dtype=np.int64,
    )
    return params, flags


# _split and _add are compiled as functions of their own: inlined into _norm by numba
# (inline="always") they cost each caller's first compile ~0.9 s more, for the same speed
# of step_batch (2026-12-24: 150 ns an env step at N = 64 either way); _norm and observe
# stay inlined, which halves step_batch's time
@numba.njit(cache=True)
def _split(x: float) -> tuple[float, float]:
    """Veltkamp split ``x = hi + lo`` into two 26-bit halves."""
    t = x * 134217729.0  # 2**27 + 1
    hi = t - (t - x)
    return hi, x - hi


@numba.njit(cache=True)
def _add(csum: float, frac: float, x: float) -> tuple[float, float]:
    """Neumaier step ``csum += x`` with the lost low part added to ``frac``
    (``|csum| >= |x|`` holds by construction: csum starts at 1)."""
    old = csum
    csum += x
    return csum, frac + ((old - csum) + x)


@numba.njit(cache=True, inline="always")
def _norm(x0: float, x1: float, x2: float, n: int) -> float:
    """CPython 3.11's ``vector_norm`` of the first ``n`` (2 or 3) of ``|x0|, |x1|, |x2|``
    (scalars, so that the step kernel allocates nothing). Finite, normal inputs (the
    scaling loop would not end on inf and take long on subnormals)."""
    x0, x1 = abs(x0), abs(x1)
    x2 = abs(x2) if n == 3 else 0.0
    big = max(x0, x1, x2)
    if big == 0.0 or not math.isfinite(big):
        return big  # (CPython: inf for an inf, nan for a nan; neither occurs on a lattice)
    # scale = 2**-e with big * scale in [0.5, 1): frexp's exponent, found by exact halving
    # and doubling (a few steps for lattice distances; faster than frexp + ldexp here)
    scale, m = 1.0, big
    while m >= 1.0:
        m *= 0.5
        scale *= 0.5
    while m < 0.5:
        m *= 2.0
        scale *= 2.0
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    # the loop over entries, unrolled (numba's tuple indexing in a loop is slow)
    hi, lo = _split(x0 * scale)
    csum, frac1 = _add(csum, frac1, hi * hi)
    csum, frac2 = _add(csum, frac2, 2.0 * hi * lo)
    frac3 += lo * lo
    hi, lo = _split(x1 * scale)
    csum, frac1 = _add(csum, frac1, hi * hi)
    csum, frac2 = _add(csum, frac2, 2.0 * hi * lo)
    frac3 += lo * lo
    if n == 3:
        hi, lo = _split(x2 * scale)
        csum, frac1 = _add(csum, frac1, hi * hi)
        csum, frac2 = _add(csum, frac2, 2.0 * hi * lo)
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    hi, lo = _split(h)
    csum, frac1 = _add(csum, frac1, -hi * hi)
    csum, frac2 = _add(csum, frac2, -2.0 * hi * lo)
    csum, frac3 = _add(csum, frac3, -lo * lo)
    x = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + x / (2.0 * h)) / scale


def vector_norm(v: np.ndarray) -> float:
    """``sqrt(sum(v**2))`` exactly as CPython 3.11's ``math.hypot(*v)`` / ``math.dist``.

    ``v``: 2 or 3 finite, not subnormal floats; signs are ignored. CPython 3.12 changed
    the squaring (``fma``) and the accumulators; the test against ``math.dist`` is what
    tells.
    """
    v = [float(x) for x in v]
    if len(v) not in (2, 3):
        raise ValueError(f"vector_norm: 2 or 3 entries, got {len(v)}")
    return _norm(v[0], v[1], v[2] if len(v) == 3 else 0.0, len(v))


@numba.njit(cache=True, inline="always")  # inlined into step_batch: no per-env call
def observe(n, state, goal, boxes, cylinders, blocked, params, flags, out) -> float:
    """Write env ``n``'s observation into ``out[n]``; returns its goal distance (m)."""
    d = params[P_DELTA]
    ax, ay, az = d * state[n, S_INDEX], d * state[n, S_INDEX + 1], d * state[n, S_INDEX + 2]
    gx, gy, gz = goal[n, 0], goal[n, 1], goal[n, 2]
    distance = _norm(ax - gx, ay - gy, az - gz, 3)
    relative = flags[F_RELATIVE] != 0
    lam = params[P_SIDE] if relative else 1.0
    row = out[n]
    row[0], row[1], row[2] = ax / lam, ay / lam, az / lam
    if relative:
        row[3], row[4], row[5] = (gx - ax) / lam, (gy - ay) / lam, (gz - az) / lam
    else:
        row[3], row[4], row[5] = gx, gy, gz
    j = 6
    for b in range(boxes.shape[1]):
        for c in range(3):  # low corner, then high corner (the thesis' O_i, O_f)
            low = boxes[n, b, 0, c] - boxes[n, b, 1, c]
            row[j + c] = (low - (ax, ay, az)[c]) / lam if relative else low
        for c in range(3):
            high = boxes[n, b, 0, c] + boxes[n, b, 1, c]
            row[j + 3 + c] = (high - (ax, ay, az)[c]) / lam if relative else high
        j += 6
    for k in range(cylinders.shape[1]):
        ox, oy, r = cylinders[n, k, 0], cylinders[n, k, 1], cylinders[n, k, 2]
        edge = _norm(ax - ox, ay - oy, 0.0, 2) - r
        if relative:
            row[j], row[j + 1], row[j + 2] = (ox - ax) / lam, (oy - ay) / lam, edge / lam
        else:
            row[j], row[j + 1], row[j + 2] = ox, oy, edge
        j += 3
    if flags[F_BLOCKED]:
        i0, i1, i2 = state[n, S_INDEX], state[n, S_INDEX + 1], state[n, S_INDEX + 2]
        for a in range(6):
            row[j + a] = 1.0 if blocked[n, i0, i1, i2, a] else 0.0
    return distance


@numba.njit(cache=True)
def start_episodes(
    envs, cells, goals, optimal, state, goal, optimal_out, boxes, cylinders, blocked, params,
    flags, obs, distance,
) -> None:  # fmt: skip
    """Start a new episode in each env of ``envs`` (int64 ``(k,)``): its state row zeroed
    but for the waypoint and start (``cells[m, :3]``) and goal (``cells[m, 3:]``) indices,
    its goal (m, ``goals[m]``) and optimal length, then its observation and goal
    distance (:func:`observe`), as ``UavGridTask.reset`` leaves them."""
    for m in range(envs.shape[0]):
        n = envs[m]
        state[n, :] = 0
        for a in range(3):
            state[n, S_INDEX + a] = cells[m, a]
            state[n, S_START + a] = cells[m, a]
            state[n, S_GOAL + a] = cells[m, 3 + a]
            goal[n, a] = goals[m, a]
        optimal_out[n] = optimal[m]
        distance[n] = observe(n, state, goal, boxes, cylinders, blocked, params, flags, obs)


@numba.njit(cache=True)
def step_batch(
    actions, state, distance, goal, plus, blocked, boxes, cylinders, params, flags,
    obs, out_f, out_b, out_collisions,
) -> int:  # fmt: skip
    """One thesis action for every env ``n`` whose ``state[n, S_PENDING]`` is 0.

    ``state`` int64 ``(N, 13)`` (columns ``S_*``) and ``distance`` (m, the previous
    one) are updated in place; ``obs`` gets the new observations; ``out_f`` float64
    ``(8, N)`` rows ``O_*`` (distance, path length, the :data:`TERMS`, reward),
    ``out_b`` bool ``(5, N)`` rows ``B_*`` (terminated, truncated, collision,
    out_of_bounds, is_success) and ``out_collisions`` int64 ``(N,)`` the step's
    ``info``; pending envs get zeros there. This is the step rule and reward of
    :meth:`sim.envs.uav_grid.UavGridEnv.step`, in its order of operations. Returns -1
    (and changes nothing) if an action is outside 0..5, else how many episodes ended
    (their ``S_PENDING`` is set).
    """
    n_envs = actions.shape[0]
    for n in range(n_envs):
        if state[n, S_PENDING] == 0 and (actions[n] < 0 or actions[n] >= 6):
            return -1
    shape = plus.shape[1:4]
    delta = params[P_DELTA]
    ended = 0
    for n in range(n_envs):
        if state[n, S_PENDING]:
            out_f[:, n] = 0.0
            out_b[:, n] = False
            out_collisions[n] = 0
            continue
        axis, sign, column = ACTIONS[actions[n], 0], ACTIONS[actions[n], 1], ACTIONS[actions[n], 2]
        target = state[n, S_INDEX + axis] + sign
        crash = oob = False
        if target < 0 or target >= shape[axis]:
            oob = True
        else:
            i, j, k = state[n, S_INDEX], state[n, S_INDEX + 1], state[n, S_INDEX + 2]
            if sign < 0:  # the same segment, seen from its low end
                if axis == 0:
                    i -= 1
                elif axis == 1:
                    j -= 1
                else:
                    k -= 1
            if plus[n, i, j, k, column]:
                state[n, S_INDEX + axis] = target
                state[n, S_MOVES] += 1
            else:
                crash = True
                state[n, S_COLLISIONS] += 1
        state[n, S_STEPS] += 1
        previous = distance[n]
        d = observe(n, state, goal, boxes, cylinders, blocked, params, flags, obs)
        distance[n] = d
        success = d <= params[P_SIGMA]
        t_step = t_dist = t_prog = t_crash = t_goal = 0.0
        if flags[F_PROGRESS] == 0:
            if success:
                t_goal = params[P_GOAL]
            else:
                t_step = -params[P_STEP]
                t_dist = -params[P_DIST] * d
        else:
            t_prog = (previous - d) / delta
            t_step = -params[P_PROG_STEP]
            t_crash = -params[P_CRASH] if crash else 0.0
            t_goal = params[P_GOAL] if success else 0.0
        out_f[O_DISTANCE, n] = d
        out_f[O_PATH, n] = state[n, S_MOVES] * delta
        out_f[O_TERMS, n], out_f[O_TERMS + 1, n], out_f[O_TERMS + 2, n] = t_step, t_dist, t_prog
        out_f[O_TERMS + 3, n], out_f[O_TERMS + 4, n] = t_crash, t_goal
        out_f[O_REWARD, n] = t_step + t_dist + t_prog + t_crash + t_goal
        truncated = (not success) and state[n, S_STEPS] >= flags[F_MAX_STEPS]
        out_b[B_TERMINATED, n], out_b[B_TRUNCATED, n] = success, truncated
        out_b[B_COLLISION, n], out_b[B_OUT_OF_BOUNDS, n] = crash, oob
        out_b[B_SUCCESS, n] = success
        out_collisions[n] = state[n, S_COLLISIONS]
        if success or truncated:
            state[n, S_PENDING] = 1
            ended += 1
    return ended
