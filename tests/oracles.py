"""Test oracles: slow, plain implementations that the library's fast paths are held to.

They live here, not in the library, because nothing but a test calls them:

* :func:`se3_wrench` / :func:`se3_thrusts` -- Lee-Leok-McClamroch's SE(3) law in NumPy,
  written from :class:`sim.quadrotor.se3.Se3Controller`'s public params and gains; the
  compiled kernel (``Se3Controller.step``) must give the same thrusts.
* :func:`snap_cost_matrix` -- the minimum-snap cost ``Q`` of one segment, the yardstick of
  :func:`sim.quadrotor.min_snap.solve_spline`'s optimality.
* :func:`read_metrics_csv` -- a run's ``metrics.csv`` as floats (training only appends).
* :func:`autograd_step` / :func:`margin_loss` -- a gradient step through autograd and
  ``torch.optim`` and the large-margin loss as tensor ops: what the written-out steps
  (:class:`learning.dqn.td_step.TDStep`, :class:`learning.pqn.q_step.QStep`) must equal.
"""

from __future__ import annotations

import csv
import math
import os
from math import factorial

import mujoco
import numpy as np
import torch

from sim.quadrotor.min_snap import N_COEFF
from sim.quadrotor.se3 import Se3Controller


def se3_wrench(
    ctl: Se3Controller,
    p_ref: np.ndarray,
    v_ref: np.ndarray,
    a_ref: np.ndarray,
    pos: np.ndarray,
    quat: np.ndarray,
    vel: np.ndarray,
    omega: np.ndarray,
    j_ref: np.ndarray | None = None,
) -> tuple[float, np.ndarray]:
    """Collective thrust (N) and body moment ``(3,)`` (N m) of ``ctl``'s law, before mixing.

    ``p_ref, v_ref, a_ref``: reference position (m), velocity (m/s), accel (m/s^2); ``pos,
    vel``: world position and velocity; ``quat``: ``(w, x, y, z)``; ``omega``: body-frame
    angular velocity (rad/s); ``j_ref``: reference jerk (m/s^3) for the feed-forward.
    """
    g, p = ctl.gains, ctl.params
    s = np.array([1.0, 1.0, g.kyaw])
    kR, kW = g.kR * s, g.kW * np.sqrt(s)
    tan_tilt = math.tan(math.radians(g.max_tilt_deg))
    b1c = np.array([math.cos(g.yaw), math.sin(g.yaw), 0.0])
    f_min, f_max = g.min_thrust * p.mass * p.gravity, g.max_collective * 4 * p.thrust_max
    acc = g.kx * (p_ref - pos) + g.kv * (v_ref - vel) + a_ref
    acc[2] += p.gravity
    # tilt limit: keep the vertical demand, shrink the horizontal one
    horiz = math.hypot(acc[0], acc[1])
    vert = max(acc[2], 1e-3)
    clamped = horiz > tan_tilt * vert
    if clamped:
        k = tan_tilt * vert / horiz
        acc[0] *= k
        acc[1] *= k
        acc[2] = vert
    flat = np.zeros(9)
    mujoco.mju_quat2Mat(flat, quat)
    R = flat.reshape(3, 3)
    b3 = R[:, 2]
    force = p.mass * acc
    thrust = min(max(float(force @ b3), f_min), f_max)
    b3d = acc / math.sqrt(float(acc @ acc))
    b2d = np.cross(b3d, b1c)
    b2d /= math.sqrt(float(b2d @ b2d))
    b1d = np.cross(b2d, b3d)
    Rd = np.column_stack((b1d, b2d, b3d))
    E = Rd.T @ R
    # e_R = 1/2 vee(Rd^T R - R^T Rd); E - E^T is skew, read its vee directly
    e_R = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    e_W = omega.copy()
    if j_ref is not None and not clamped:
        w_d = np.cross(b3d, j_ref) / math.sqrt(float(acc @ acc))
        e_W -= R.T @ w_d
    J = p.inertia
    moment = J * (-kR * e_R - kW * e_W) + np.cross(omega, J * omega)
    return thrust, moment


def se3_thrusts(ctl: Se3Controller, *args: np.ndarray) -> tuple[np.ndarray, bool]:
    """Rotor thrusts ``(4,)`` (N) and whether the mixer saturated; args as :func:`se3_wrench`."""
    thrust, moment = se3_wrench(ctl, *args)
    return ctl.mixer.mix(thrust, moment)


def snap_cost_matrix() -> np.ndarray:
    """``(8, 8)`` Q with ``c^T Q c = int_0^1 (d^4 p / d tau^4)^2 d tau``."""
    q = np.zeros((N_COEFF, N_COEFF))
    for i in range(4, N_COEFF):
        for j in range(4, N_COEFF):
            ci = factorial(i) / factorial(i - 4)
            cj = factorial(j) / factorial(j - 4)
            q[i, j] = ci * cj / (i + j - 7)
    return q


def read_metrics_csv(path: str | os.PathLike[str]) -> list[dict[str, float]]:
    """Every row of a run's ``metrics.csv``, each value a float."""
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def autograd_step(q, optimizer, loss, max_grad_norm: float):
    """Backpropagate ``loss`` (a tensor built from ``q``), clip as
    ``torch.nn.utils.clip_grad_norm_`` does and step ``optimizer``; returns the loss and
    the clipped gradients, in ``q.parameters()`` order."""
    optimizer.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(q.parameters(), max_grad_norm)
    grads = [p.grad.clone() for p in q.parameters()]
    optimizer.step()
    return loss.item(), grads


def margin_loss(q, expert, margin: float):
    """DQfD's large-margin loss over a set of expert actions, per row then averaged
    (0 for rows with no expert action, or only expert ones)."""
    best_expert = q.masked_fill(~expert, float("-inf")).max(dim=1).values
    best_other = (q + margin).masked_fill(expert, float("-inf")).max(dim=1).values
    gap = best_other - best_expert
    active = (gap > 0) & expert.any(dim=1) & ~expert.all(dim=1)
    return torch.where(active, gap, torch.zeros_like(gap)).mean()
