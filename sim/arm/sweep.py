"""Swept joint motions of the arm among boxes: when is a straight joint move free?

A lattice edge ``q -> q + dq`` is legal when no configuration on the straight
joint-space segment touches a box. Checking sampled configurations cannot prove
that (a thin box between two samples is missed); a clearance certificate can:

* **Displacement bound.** Turning joint ``i`` by ``|dq_i|`` moves every point of
  the links beyond it by at most ``R_i |dq_i|``, with ``R_i`` the largest distance
  of an arm collision surface from joint ``i``'s anchor (read from the model: the
  chain of body offsets, the geom offset and its bounding radius ``geom_rbound``).
  Along the segment every point of the arm moves at most ``D = sum_i R_i |dq_i|``.
* **Certificate.** If the clearance to the boxes is ``c_a`` at ``q`` and ``c_b`` at
  ``q + dq`` (``mj_geomDistance``), the arm is free along the whole motion when
  ``c_a + c_b > D``: at fraction ``s`` a point has moved at most ``s D`` from ``q``
  and ``(1 - s) D`` from ``q + dq``. Otherwise the segment is halved and each half
  certified with the MuJoCo clearance at its midpoint (``D`` halves too), at most
  ``depth`` times; a motion still unproven then is refused. So a legal edge never
  clips a box; an edge that passes within about ``D / 2^depth`` of one may be refused.

**Bounds first, MuJoCo where they cannot decide.** Asking MuJoCo at each of the
795k points of the delta-0.05 lattice costs ~40-90 us a point, so
:func:`box_clearance_bounds` first brackets each point's clearance (compiled, ~0.3 s):
the links' capsules (segment and radius of each arm collision geom, read from the
model and placed by MuJoCo's kinematics in the yaw-0 plane, then turned by the yaw)
against each box, the axis sampled every ``h`` m. ``lower`` = nearest sample minus
``h/2`` minus the radius is a true lower bound on the distance of a free point
(every axis point is within ``h/2`` of a sample), and <= 0 at a contact, though not a
bound on its depth; ``upper`` = nearest sample minus the radius is a true upper bound while
positive, and proves a contact when negative (the capsule holds the ball about that
sample). MuJoCo (``mj_geomDistance``) answers the
points whose bracket straddles 0 and the edges the bounds cannot certify. This is
the same geometry as the model's (the capsules are read from it), used as a cached
lattice is, and ``tests/test_arm_lattice_boxes.py`` checks it against MuJoCo.

``tests/test_arm_lattice_boxes.py`` checks legal edges against 200 configurations a
move and the bounds against MuJoCo.
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np

from sim.arm.world import ARM_JOINTS, ArmWorld

SEGMENT_SAMPLES = 9  #: samples along each link capsule for the NumPy lower bound
DEPTH = 4  #: halvings of a motion before an unproven one is refused


def joint_reach(arm: ArmWorld) -> np.ndarray:
    """``(3,)`` bound ``R_i`` (m) on the distance of any arm collision surface from joint ``i``."""
    m = arm.model
    out = np.zeros(3)
    for i, name in enumerate(ARM_JOINTS):
        j = m.joint(name)
        body = int(j.bodyid[0])
        for g in arm.arm_geoms:
            b = int(m.geom_bodyid[g])
            chain, k = 0.0, b
            while k != body and k != 0:
                chain += float(np.linalg.norm(m.body_pos[k]))
                k = int(m.body_parentid[k])
            if k != body:
                continue  # not moved by this joint
            r = chain + float(np.linalg.norm(m.geom_pos[g])) + float(m.geom_rbound[g])
            r += float(np.linalg.norm(m.jnt_pos[j.id]))
            out[i] = max(out[i], r)
    return out


def displacement(reach: np.ndarray, dq: np.ndarray) -> float:
    """Bound (m) on how far any arm surface point moves along the joint motion ``dq`` (rad)."""
    return float(np.abs(np.asarray(dq, dtype=float)) @ reach)


def plane_capsules(
    arm: ArmWorld, shoulder: np.ndarray, elbow: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Capsules of the arm collision geoms at yaw 0 for every ``(shoulder, elbow)`` pair.

    Returns ``(ends, radius)``: ``ends`` ``(ns, ne, G, 2, 3)`` segment end points (m),
    ``radius`` ``(G,)`` (m). A capsule or cylinder geom is its axis segment and radius
    (a cylinder lies inside that capsule); any other geom is a point with its ``rbound``.
    """
    m = arm.model
    data = mujoco.MjData(m)
    qadr = [m.joint(n).qposadr[0] for n in ARM_JOINTS]
    geoms = arm.arm_geoms
    radius = np.empty(len(geoms))
    half = np.zeros(len(geoms))
    for k, g in enumerate(geoms):
        if int(m.geom_type[g]) in (
            int(mujoco.mjtGeom.mjGEOM_CAPSULE),
            int(mujoco.mjtGeom.mjGEOM_CYLINDER),
        ):
            radius[k], half[k] = m.geom_size[g, 0], m.geom_size[g, 1]
        else:
            radius[k] = m.geom_rbound[g]
    ends = np.empty((len(shoulder), len(elbow), len(geoms), 2, 3))
    for a, s in enumerate(shoulder):
        for b, e in enumerate(elbow):
            data.qpos[qadr] = (0.0, s, e)
            mujoco.mj_kinematics(m, data)
            axis = data.geom_xmat[geoms].reshape(-1, 3, 3)[:, :, 2] * half[:, None]
            ends[a, b, :, 0] = data.geom_xpos[geoms] - axis
            ends[a, b, :, 1] = data.geom_xpos[geoms] + axis
    return ends, radius


def box_clearance_bounds(
    ends: np.ndarray,
    radius: np.ndarray,
    yaw: np.ndarray,
    boxes_c: np.ndarray,
    boxes_h: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (m) on the arm's clearance to the boxes at every lattice point.

    Args:
        ends, radius: :func:`plane_capsules` (the yaw-0 plane).
        yaw: ``(ny,)`` base yaw angles (rad); the capsules turn about the z axis.
        boxes_c, boxes_h: ``(B, 3)`` box centres and half extents (m).

    Returns:
        ``(lower, upper)``, each ``(ny, ns, ne)``. ``lower``: every sample of a capsule
        axis minus half the sample spacing and the radius (so ``lower > 0`` proves the
        point free). ``upper``: the nearest axis sample minus the radius, an upper
        bound on the clearance where it is >= 0; ``upper < 0`` proves a contact (a ball
        of the capsule reaches into a box), though not its depth.
        ``inf`` without boxes.
    """
    return _bounds(
        np.ascontiguousarray(ends, dtype=np.float64),
        np.asarray(radius, dtype=np.float64),
        np.asarray(yaw, dtype=np.float64),
        np.asarray(boxes_c, dtype=np.float64).reshape(-1, 3),
        np.asarray(boxes_h, dtype=np.float64).reshape(-1, 3),
        SEGMENT_SAMPLES,
    )


@numba.njit(cache=True)
def _bounds(ends, radius, yaw, centres, halves, samples):  # pragma: no cover - compiled
    ny, ns, ne, ng = yaw.shape[0], ends.shape[0], ends.shape[1], ends.shape[2]
    lower = np.full((ny, ns, ne), np.inf)
    upper = np.full((ny, ns, ne), np.inf)
    for i in range(ny):
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        for a in range(ns):
            for b in range(ne):
                lo, up = np.inf, np.inf
                for g in range(ng):
                    x0 = c * ends[a, b, g, 0, 0] - s * ends[a, b, g, 0, 1]
                    y0 = s * ends[a, b, g, 0, 0] + c * ends[a, b, g, 0, 1]
                    z0 = ends[a, b, g, 0, 2]
                    x1 = c * ends[a, b, g, 1, 0] - s * ends[a, b, g, 1, 1]
                    y1 = s * ends[a, b, g, 1, 0] + c * ends[a, b, g, 1, 1]
                    z1 = ends[a, b, g, 1, 2]
                    length = np.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2)
                    gap = length / (2 * (samples - 1))
                    for k in range(centres.shape[0]):
                        best = np.inf
                        for t in range(samples):
                            f = t / (samples - 1)
                            dx = max(abs(x0 + f * (x1 - x0) - centres[k, 0]) - halves[k, 0], 0.0)
                            dy = max(abs(y0 + f * (y1 - y0) - centres[k, 1]) - halves[k, 1], 0.0)
                            dz = max(abs(z0 + f * (z1 - z0) - centres[k, 2]) - halves[k, 2], 0.0)
                            best = min(best, np.sqrt(dx * dx + dy * dy + dz * dz))
                        lo = min(lo, best - gap - radius[g])
                        up = min(up, best - radius[g])
                lower[i, a, b] = lo
                upper[i, a, b] = up
    return lower, upper


def motion_free(
    arm: ArmWorld,
    q0: np.ndarray,
    q1: np.ndarray,
    c0: float,
    c1: float,
    bound: float,
    depth: int = DEPTH,
    *,
    pairs: list[tuple[int, int]] | None = None,
    slack: float = 0.0,
) -> bool:
    """Certify the straight joint motion ``q0 -> q1`` free of the boxes (see the module doc).

    ``c0``, ``c1``: clearances (m, or lower bounds) at the ends; ``bound``: the
    displacement bound (m) of the whole motion; ``pairs``: the (arm, box) geom pairs
    (:meth:`ArmWorld.clearance_boxes`); ``slack``: the clearance (m) the whole motion
    must keep (0: free of contact). At fraction ``s`` the clearance is at least
    ``max(c0 - s D, c1 - (1 - s) D) >= (c0 + c1 - D) / 2``, hence the test ``c0 + c1 > D + 2 slack``.
    """
    if c0 <= slack or c1 <= slack:
        return False
    if c0 + c1 > bound + 2.0 * slack:
        return True
    if depth == 0:
        return False
    qm = 0.5 * (q0 + q1)
    cm = arm.clearance_boxes(qm, bound + 2.0 * slack, pairs)
    half = 0.5 * bound
    return motion_free(
        arm, q0, qm, c0, cm, half, depth - 1, pairs=pairs, slack=slack
    ) and motion_free(arm, qm, q1, cm, c1, half, depth - 1, pairs=pairs, slack=slack)
