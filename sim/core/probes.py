"""Query-only MuJoCo models: obstacles plus probe bodies that ask collision questions.

A probe is a body on a free joint carrying a sphere of the robot's radius (point
queries) and a capsule (swept-segment queries). Probes sit on joints because
MuJoCo never collides two geoms welded to the world, and obstacles are static
world geoms. These models are never stepped. A batch of ``count`` probes lets one
``mj_collision`` answer ``count`` queries; parked probes sit far outside any
workspace, where the broadphase drops them.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.core.obstacles import PARK, Slots, add_obstacle_slots, disable_midphase
from sim.core.scene import Scene

PROBE_CONTYPE = 2
PROBE_GROUP = 5
MIN_SEGMENT = 1e-4  # m: shorter swept segments are checked as two spheres
#: Penetration (m) below which a contact is "touching", not a collision. Lattice
#: points often sit exactly one robot radius from a face; without a tolerance,
#: rounding decides whether they collide.
CONTACT_TOLERANCE = 1e-6
_Z_AXIS_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def quat_z_to(directions: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(N, 4)`` rotating +z onto each row of ``directions`` (N, 3)."""
    norms = np.linalg.norm(directions, axis=1, keepdims=True)
    u = np.divide(directions, norms, out=np.zeros_like(directions), where=norms > 0)
    quat = np.stack([1.0 + u[:, 2], -u[:, 1], u[:, 0], np.zeros(len(u))], axis=1)
    flipped = quat[:, 0] < 1e-12  # u == -z: any half turn about a horizontal axis
    quat[flipped] = (0.0, 1.0, 0.0, 0.0)
    quat[norms[:, 0] == 0] = _Z_AXIS_QUAT
    return quat / np.linalg.norm(quat, axis=1, keepdims=True)


def add_probe_bodies(spec: mujoco.MjSpec, count: int, radius: float, contype: int) -> None:
    """``count`` parked free bodies ``probe_k``, each with a sphere ``probe_sphere_k`` and a
    capsule ``probe_capsule_k`` of ``radius`` (the capsule's half-length is set per query)
    that collide with ``contype`` and are hit by nothing."""
    for k in range(count):
        body = spec.worldbody.add_body(name=f"probe_{k}", pos=[PARK, PARK, PARK])
        body.add_freejoint(name=f"probe_{k}")
        for kind, gtype in (
            ("sphere", mujoco.mjtGeom.mjGEOM_SPHERE),
            ("capsule", mujoco.mjtGeom.mjGEOM_CAPSULE),
        ):
            body.add_geom(name=f"probe_{kind}_{k}", type=gtype, size=[radius, 0.01, 0.0],
                          contype=contype, conaffinity=0, group=PROBE_GROUP, mass=1.0)  # fmt: skip


class ProbeModel:
    """Obstacles plus ``count`` probe bodies; answers batched queries.

    Each probe body carries a sphere (point queries) and a capsule (segment
    queries); only one of the two kinds collides at a time. A capsule is not
    used as a sphere by shrinking it: MuJoCo's capsule-box collider misses
    contacts at box edges for a near-zero-length capsule.
    """

    def __init__(self, scene: Scene, n_boxes: int, n_cylinders: int, count: int) -> None:
        spec = mujoco.MjSpec()
        spec.modelname = "mjpath_probes"
        spec.option.gravity = [0.0, 0.0, 0.0]
        add_obstacle_slots(spec, n_boxes, n_cylinders)
        add_probe_bodies(spec, count, scene.robot_radius, PROBE_CONTYPE)
        self.model = spec.compile()
        disable_midphase(self.model)
        self.data = mujoco.MjData(self.model)
        self.count = count
        self.slots = Slots.of(self.model, n_boxes, n_cylinders)
        self.sphere_ids = np.array([self.model.geom(f"probe_sphere_{k}").id for k in range(count)])
        self.capsule_ids = np.array(
            [self.model.geom(f"probe_capsule_{k}").id for k in range(count)]
        )
        self._probe_of_geom = np.full(self.model.ngeom, -1, dtype=np.int64)
        self._probe_of_geom[self.sphere_ids] = np.arange(count)
        self._probe_of_geom[self.capsule_ids] = np.arange(count)
        self._qpos = self.data.qpos.reshape(count, 7)
        self._park = np.zeros((count, 7))
        self._park[:, :3] = PARK + 3.0 * np.arange(count)[:, None]
        self._park[:, 3] = 1.0
        self._qpos[:] = self._park
        self.mode = ""
        self.use("point")
        self.radius = scene.robot_radius
        self.set_radius(scene.robot_radius)

    def use(self, mode: str) -> None:
        """Make the sphere (``"point"``) or the capsule (``"segment"``) geoms collide."""
        point = mode == "point"
        self.model.geom_contype[self.sphere_ids] = PROBE_CONTYPE if point else 0
        self.model.geom_contype[self.capsule_ids] = 0 if point else PROBE_CONTYPE
        self.mode = mode

    def set_radius(self, radius: float) -> None:
        self.radius = radius
        self.model.geom_size[self.sphere_ids, 0] = radius
        self.model.geom_rbound[self.sphere_ids] = radius
        self.model.geom_aabb[self.sphere_ids, 3:] = radius
        self.model.geom_size[self.capsule_ids, 0] = radius
        self._set_half_lengths(np.full(self.count, 0.01))

    def _set_half_lengths(self, half: np.ndarray) -> None:
        ids = self.capsule_ids[: len(half)]
        self.model.geom_size[ids, 1] = half
        self.model.geom_rbound[ids] = self.radius + half
        self.model.geom_aabb[ids, 3:5] = self.radius
        self.model.geom_aabb[ids, 5] = self.radius + half

    def _collide(self, n: int) -> np.ndarray:
        """Run MuJoCo on the first ``n`` probes; True where a probe touches an obstacle."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        hit = np.zeros(self.count, dtype=bool)
        ncon = self.data.ncon
        if ncon:
            deep = self.data.contact.dist[:ncon] < -CONTACT_TOLERANCE
            geoms = self.data.contact.geom[:ncon][deep]
            probe = self._probe_of_geom[geoms].max(axis=1)
            hit[probe[probe >= 0]] = True
        self._qpos[:n] = self._park[:n]
        return hit[:n]

    def points(self, points: np.ndarray) -> np.ndarray:
        """Collision of the robot sphere at each of ``points`` (N, 3) -> bool (N,)."""
        out = np.empty(len(points), dtype=bool)
        if self.mode != "point":
            self.use("point")
        for start in range(0, len(points), self.count):
            chunk = points[start : start + self.count]
            self._qpos[: len(chunk), :3] = chunk
            out[start : start + len(chunk)] = self._collide(len(chunk))
        return out

    def segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Collision of the sphere swept from ``a`` to ``b`` (both (N, 3)) -> bool (N,).

        Segments shorter than :data:`MIN_SEGMENT` are checked as spheres at both ends.
        """
        out = np.empty(len(a), dtype=bool)
        length = np.linalg.norm(b - a, axis=1)
        short = length < MIN_SEGMENT
        if short.any():
            out[short] = self.points(a[short]) | self.points(b[short])
        long_ = np.flatnonzero(~short)
        if len(long_):
            self.use("segment")
            # poses of every segment at once (row-wise arithmetic: the same floats as
            # per chunk), then one mj_collision per chunk
            ca, cb = a[long_], b[long_]
            half, mid, quat = length[long_] / 2, (ca + cb) / 2, quat_z_to(cb - ca)
            for start in range(0, len(long_), self.count):
                chunk = slice(start, start + self.count)
                n = len(half[chunk])
                self._set_half_lengths(half[chunk])
                self._qpos[:n, :3] = mid[chunk]
                self._qpos[:n, 3:] = quat[chunk]
                out[long_[chunk]] = self._collide(n)
            self.use("point")
        return out
