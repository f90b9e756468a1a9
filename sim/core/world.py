"""Scene -> MuJoCo, and every geometry question the project asks.

A :class:`World` compiles a :class:`~sim.core.scene.Scene` into MuJoCo once and answers
collision, swept-segment, clearance, ray and occupancy queries through MuJoCo's
own collision pipeline (``mj_collision``, ``mj_geomDistance``, ``mj_ray``). No
other module keeps a copy of the geometry.

Three models are built from the same obstacle-building code:

* ``World.model`` -- the physics model: the UAV of ``models/uav/scene.xml`` plus
  the obstacles. This is what replay steps with ``mj_step``.
* a query model with one *probe* body on a free joint -- single point and
  segment queries. A probe sits on a joint because MuJoCo never collides two
  geoms that are both welded to the world (obstacles are static world geoms).
* a batch model with ``batch`` probes -- one ``mj_collision`` answers up to
  ``batch`` points or segments at once, which is what makes a full occupancy
  lattice cheap.

The query models (:mod:`sim.core.probes`) are never stepped, so their free joints
cost nothing in the physics. A point query is a sphere of the robot's radius; a
segment query is the capsule from ``a`` to ``b`` -- the exact swept volume of the
sphere, so a step cannot tunnel through a thin cylinder.

A collision is a contact deeper than :data:`CONTACT_TOLERANCE` (1 um): exact
touching is free. Collision bits: the UAV has contype 1, probes contype 2, obstacles conaffinity
1|2 and contype 0, so robots and probes only ever touch obstacles.

This module holds the compiled models and the point, segment, ray and clearance
queries; the lattice-wide tables (:meth:`World.occupancy`, :meth:`World.edges_free`
and their caches) are :class:`sim.core.world_lattice.LatticeTables`, which World mixes in.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np

from sim.core.lattice import Lattice
from sim.core.obstacles import (
    OBSTACLE_GROUP,
    Slots,
    add_obstacle_slots,
    disable_midphase,
    place_obstacles,
)
from sim.core.paths import model_path
from sim.core.probes import CONTACT_TOLERANCE, MIN_SEGMENT, PROBE_CONTYPE, ProbeModel
from sim.core.scene import Scene, SceneError
from sim.core.world_lattice import LatticeTables

ROBOT_CONTYPE = 1


class World(LatticeTables):
    """A compiled Scene and the geometry queries on it.

    Args:
        scene: the scene to compile.
        batch: probes in the batch model (points/segments per ``mj_collision``).
        capacity: obstacle slots ``(boxes, cylinders)`` to compile; defaults to the
            scene's counts. :meth:`set_obstacles` recompiles when a later scene
            needs more.

    Attributes:
        model, data: the physics model (UAV + obstacles) and its data.
        scene: the scene currently placed.
        lattice: the scene's waypoint lattice.
        compiles: how many times the models were compiled (1 unless capacity grew).
    """

    def __init__(
        self, scene: Scene, *, batch: int = 64, capacity: tuple[int, int] | None = None
    ) -> None:
        self._batch_size = batch
        self._quat = np.zeros(4)
        self._inflated: World | None = None
        self.compiles = 0
        self._clear_caches()
        self._compile(scene, capacity or (len(scene.boxes), len(scene.cylinders)))
        self.set_obstacles(scene)

    # -- building ---------------------------------------------------------------
    def _compile(self, scene: Scene, capacity: tuple[int, int]) -> None:
        n_boxes, n_cylinders = capacity
        spec = mujoco.MjSpec.from_file(str(model_path("uav/scene.xml")))
        add_obstacle_slots(spec, n_boxes, n_cylinders)
        self.model = spec.compile()
        disable_midphase(self.model)
        self.data = mujoco.MjData(self.model)
        self._slots = Slots.of(self.model, n_boxes, n_cylinders)
        self._robot_geoms = np.array(
            [self.model.geom("uav_collision").id, self.model.geom("uav_visual").id]
        )
        self._single = ProbeModel(scene, n_boxes, n_cylinders, 1)
        self._batch = ProbeModel(scene, n_boxes, n_cylinders, self._batch_size)
        self.capacity = capacity
        self.compiles += 1

    def set_obstacles(self, scene: Scene) -> None:
        """Place ``scene``'s obstacles, radius, start and goal without recompiling.

        Gives the same answers as ``World(scene)``; recompiles only when the scene
        has more boxes or cylinders than the compiled slots.
        """
        old = self.__dict__.get("scene")
        if (
            old is not None
            and scene.obstacles == old.obstacles
            and scene.robot_radius == old.robot_radius
            and scene.workspace == old.workspace
            and scene.delta == old.delta
        ):
            # same geometry (e.g. only start/goal changed): every model array and
            # cached table is already right
            self.scene = scene
            return
        self._clear_caches()
        need = (len(scene.boxes), len(scene.cylinders))
        if need[0] > self.capacity[0] or need[1] > self.capacity[1]:
            self._compile(scene, (max(need[0], self.capacity[0]), max(need[1], self.capacity[1])))
        for model, slots in (
            (self.model, self._slots),
            (self._single.model, self._single.slots),
            (self._batch.model, self._batch.slots),
        ):
            place_obstacles(model, slots, scene.obstacles)
        if scene.robot_radius != self._single.radius:
            self._single.set_radius(scene.robot_radius)
            self._batch.set_radius(scene.robot_radius)
        self.model.geom_size[self._robot_geoms, 0] = scene.robot_radius
        self.model.geom_rbound[self._robot_geoms] = scene.robot_radius
        self.model.geom_aabb[self._robot_geoms, 3:] = scene.robot_radius
        self.scene = scene
        self.lattice = Lattice.over(scene.workspace, scene.delta)
        self.obstacle_geoms = self._slots.ids(scene.obstacles)
        self._query_obstacles = self._single.slots.ids(scene.obstacles)
        mujoco.mj_kinematics(self._single.model, self._single.data)
        mujoco.mj_kinematics(self._batch.model, self._batch.data)
        self._aabb_low, self._aabb_high = self._obstacle_aabbs()

    def _obstacle_aabbs(self) -> tuple[np.ndarray, np.ndarray]:
        """World-frame AABBs ``(K, 3)`` of the obstacles, read from MuJoCo's model."""
        model, data = self._batch.model, self._batch.data
        ids = self._batch.slots.ids(self.scene.obstacles)
        if len(ids) == 0:
            return np.empty((0, 3)), np.empty((0, 3))
        rot = data.geom_xmat[ids].reshape(-1, 3, 3)
        center = data.geom_xpos[ids] + np.einsum("kij,kj->ki", rot, model.geom_aabb[ids, :3])
        half = np.einsum("kij,kj->ki", np.abs(rot), model.geom_aabb[ids, 3:])
        return center - half, center + half

    def _near_obstacles(self, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """True for each box ``[low, high]`` (N, 3) that the robot-inflated obstacle AABBs touch."""
        near = np.zeros(len(low), dtype=bool)
        if len(self._aabb_low) == 0:
            return near
        r = self.scene.robot_radius
        lo = self._aabb_low - r
        hi = self._aabb_high + r
        # one obstacle and one axis at a time: a (N, K, 3) temporary costs more than the test
        for k in range(len(lo)):
            hit = (high[:, 0] >= lo[k, 0]) & (low[:, 0] <= hi[k, 0])
            hit &= (high[:, 1] >= lo[k, 1]) & (low[:, 1] <= hi[k, 1])
            hit &= (high[:, 2] >= lo[k, 2]) & (low[:, 2] <= hi[k, 2])
            near |= hit
        return near

    # -- queries ----------------------------------------------------------------
    @property
    def probe(self) -> ProbeModel:
        """The one-point model :meth:`collides` moves (a benchmark times MuJoCo on it raw)."""
        return self._single

    def collides(self, p: np.ndarray | tuple[float, float, float]) -> bool:
        """Does the robot sphere centred at ``p`` (m) touch an obstacle?

        The hot path of kinematic env steps: one probe, no array bookkeeping.
        """
        probe = self._single
        if probe.mode != "point":
            probe.use("point")
        probe.data.qpos[:3] = p
        mujoco.mj_kinematics(probe.model, probe.data)
        mujoco.mj_collision(probe.model, probe.data)
        ncon = probe.data.ncon
        return bool(ncon) and bool((probe.data.contact.dist[:ncon] < -CONTACT_TOLERANCE).any())

    def collides_many(self, points: np.ndarray) -> np.ndarray:
        """:meth:`collides` for each row of ``points`` (N, 3) -> bool (N,)."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(points), dtype=bool)
        near = self._near_obstacles(points, points)
        if near.any():
            out[near] = self._batch.points(points[near])
        return out

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Is the sphere swept along the segment ``a -> b`` (m) free of obstacles?

        The hot path of every env step: scalar writes into the single-probe model
        and MuJoCo's own ``mju_quatZ2Vec``, no per-call array bookkeeping.
        """
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        vec = b - a
        length = math.sqrt(vec @ vec)
        if length < MIN_SEGMENT:
            return not (self.collides(a) or self.collides(b))
        probe = self._single
        model, data = probe.model, probe.data
        sphere, capsule = probe.sphere_ids[0], probe.capsule_ids[0]
        model.geom_contype[sphere] = 0
        model.geom_contype[capsule] = PROBE_CONTYPE
        half = 0.5 * length
        model.geom_size[capsule, 1] = half
        model.geom_rbound[capsule] = probe.radius + half
        model.geom_aabb[capsule, 5] = probe.radius + half
        data.qpos[:3] = 0.5 * (a + b)
        mujoco.mju_quatZ2Vec(self._quat, vec)
        data.qpos[3:7] = self._quat
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        ncon = data.ncon
        hit = bool(ncon) and bool((data.contact.dist[:ncon] < -CONTACT_TOLERANCE).any())
        model.geom_contype[sphere] = PROBE_CONTYPE if probe.mode == "point" else 0
        model.geom_contype[capsule] = 0 if probe.mode == "point" else PROBE_CONTYPE
        return not hit

    def segments_free(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """:meth:`segment_free` for each row pair of ``a``, ``b`` (N, 3) -> bool (N,)."""
        a = np.asarray(a, dtype=np.float64).reshape(-1, 3)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 3)
        free = np.ones(len(a), dtype=bool)
        near = self._near_obstacles(np.minimum(a, b), np.maximum(a, b))
        if near.any():
            free[near] = ~self._batch.segments(a[near], b[near])
        return free

    def clearance(self, p: np.ndarray | tuple[float, float, float], distmax: float = 10.0) -> float:
        """Signed distance (m) from the robot's surface at ``p`` to the nearest obstacle.

        Negative means penetration; ``distmax`` caps the search (and the answer).
        Computed with ``mj_geomDistance`` against every obstacle geom.
        """
        probe = self._single
        probe._qpos[0, :3] = p
        mujoco.mj_kinematics(probe.model, probe.data)
        best = distmax
        gid = int(probe.sphere_ids[0])
        for obstacle in self._query_obstacles:
            dist = mujoco.mj_geomDistance(probe.model, probe.data, gid, int(obstacle), best, None)
            best = min(best, dist)
        probe._qpos[0] = probe._park[0]
        return float(best)

    def ray(self, origin: np.ndarray, direction: np.ndarray, max_range: float = np.inf) -> float:
        """Distance (m) along the unit ``direction`` from ``origin`` to the first obstacle.

        Returns ``max_range`` when nothing is hit within it. Uses ``mj_ray`` on
        obstacle geoms only.
        """
        groups = np.zeros(6, dtype=np.uint8)
        groups[OBSTACLE_GROUP] = 1
        probe = self._single
        dist = mujoco.mj_ray(
            probe.model,
            probe.data,
            np.asarray(origin, dtype=np.float64),
            np.asarray(direction, dtype=np.float64),
            groups,
            True,
            -1,
            None,
        )
        return float(max_range) if dist < 0 or dist > max_range else float(dist)

    def inflated(self, margin: float) -> World:
        """The same obstacles for a robot ``margin`` (m) larger; one sibling, kept in step.

        Sampling planners check states with an inflated robot so that a motion
        sampled at resolution ``2 * margin`` is free for the real one. The margin
        varies per scene (it shrinks near obstacles), so a single sibling World
        is re-placed with :meth:`set_obstacles` rather than one compiled per margin.
        """
        scene = replace(self.scene, robot_radius=self.scene.robot_radius + margin)
        if self._inflated is None:
            self._inflated = World(scene, batch=self._batch_size, capacity=self.capacity)
        elif self._inflated.scene != scene:
            self._inflated.set_obstacles(scene)
        return self._inflated

    # -- physics model helpers --------------------------------------------------
    def reset_physics(self, position: np.ndarray | None = None) -> None:
        """Reset the physics data with the UAV at rest at ``position`` (default: start)."""
        mujoco.mj_resetData(self.model, self.data)
        target = self.scene.start if position is None else position
        for axis, value in zip("xyz", target, strict=True):
            self.data.joint(axis).qpos[0] = value
        mujoco.mj_forward(self.model, self.data)

    def contacts(self) -> list[tuple[str, str, float]]:
        """Current contacts of the physics data as ``(geom1, geom2, dist)`` (m)."""
        out = []
        for i in range(self.data.ncon):
            g1, g2 = self.data.contact.geom[i]
            out.append(
                (
                    self.model.geom(g1).name,
                    self.model.geom(g2).name,
                    float(self.data.contact.dist[i]),
                )
            )
        return out


def check_scene(scene: Scene, world: World | None = None) -> World:
    """Raise :class:`SceneError` when start or goal is in collision; return the World.

    A given ``world`` is first made to hold ``scene``.
    """
    if world is None:
        world = World(scene)
    elif world.scene != scene:
        world.set_obstacles(scene)
    for name in ("start", "goal"):
        point = getattr(scene, name)
        if world.collides(point):
            raise SceneError(f"{name}: {list(point)} is in collision with an obstacle")
    return world
