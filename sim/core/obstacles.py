"""Obstacle slots: static world geoms that are placed and resized at run time.

A model is compiled once with a number of box and cylinder *slots*
(:func:`add_obstacle_slots`); :func:`place_obstacles` then moves, resizes,
enables or parks them, so an env can draw a new layout every episode without
recompiling. Both :class:`sim.core.world.World` (the UAV) and :class:`sim.arm.world.ArmWorld`
use this.

Two things MuJoCo reads besides ``geom_pos``/``geom_size`` must follow: the
broadphase's per-geom bounds ``geom_rbound`` and ``geom_aabb`` (rewritten here),
and the world body's bounding-volume tree for the midphase, which the compiler
builds once from the compile-time poses. That tree would go stale, so
:func:`disable_midphase` switches the midphase off: with a handful of geoms per
body it saves nothing, and it would miss contacts with moved obstacles.

Collision bits: obstacles have contype 0 and conaffinity 1|2 (robots use bit 1,
the query probes of :mod:`sim.core.world` bit 2), so obstacles never collide with each
other.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.core.scene import Box, Obstacle

OBSTACLE_CONAFFINITY = 0b11
OBSTACLE_GROUP = 0
PARK = 1.0e3  #: parked geoms sit this far outside any workspace (m)


@dataclass(frozen=True)
class Slots:
    """Geom ids of the obstacle slots of one compiled model, by type."""

    boxes: np.ndarray
    cylinders: np.ndarray

    @classmethod
    def of(cls, model: mujoco.MjModel, n_boxes: int, n_cylinders: int) -> Slots:
        return cls(
            np.array([model.geom(f"box_{i}").id for i in range(n_boxes)], dtype=np.int64),
            np.array([model.geom(f"cylinder_{i}").id for i in range(n_cylinders)], dtype=np.int64),
        )

    def ids(self, obstacles: Sequence[Obstacle]) -> np.ndarray:
        """Geom ids holding ``obstacles`` (as placed by :func:`place_obstacles`), in order."""
        next_box = next_cylinder = 0
        out = []
        for obstacle in obstacles:
            if isinstance(obstacle, Box):
                out.append(self.boxes[next_box])
                next_box += 1
            else:
                out.append(self.cylinders[next_cylinder])
                next_cylinder += 1
        return np.array(out, dtype=np.int64)


def add_obstacle_slots(spec: mujoco.MjSpec, n_boxes: int, n_cylinders: int) -> None:
    """Add geoms ``box_<i>`` and ``cylinder_<i>`` to the world body, parked far away."""
    has_material = "obstacle" in [m.name for m in spec.materials]
    for kind, count, gtype in (
        ("box", n_boxes, mujoco.mjtGeom.mjGEOM_BOX),
        ("cylinder", n_cylinders, mujoco.mjtGeom.mjGEOM_CYLINDER),
    ):
        for i in range(count):
            geom = spec.worldbody.add_geom(
                name=f"{kind}_{i}",
                type=gtype,
                size=[0.1, 0.1, 0.1],
                pos=[PARK, PARK, PARK],
                contype=0,
                # compiled colliding: the compiler ORs geom bits into body_conaffinity,
                # which the broadphase reads, so a slot compiled inert stays inert
                conaffinity=OBSTACLE_CONAFFINITY,
                group=OBSTACLE_GROUP,
            )
            if has_material:
                geom.material = "obstacle"
            else:
                geom.rgba = [0.15, 0.15, 0.18, 1.0]


def disable_midphase(model: mujoco.MjModel) -> None:
    """Switch off MuJoCo's midphase (see the module docstring for why)."""
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)


def place_obstacles(model: mujoco.MjModel, slots: Slots, obstacles: Sequence[Obstacle]) -> None:
    """Put ``obstacles`` into the slots of ``model``; unused slots are parked and inert.

    Raises ValueError when there are more obstacles of a type than slots.
    """
    boxes = [o for o in obstacles if isinstance(o, Box)]
    cylinders = [o for o in obstacles if not isinstance(o, Box)]
    for ids, group in ((slots.boxes, boxes), (slots.cylinders, cylinders)):
        if len(group) > len(ids):
            raise ValueError(
                f"{len(group)} obstacles of one type but only {len(ids)} slots in the model"
            )
        set_geoms(model, ids[: len(group)], group)
        park(model, ids[len(group) :])


def park(model: mujoco.MjModel, ids: np.ndarray) -> None:
    """Park slot geoms ``ids``: far away, inert and invisible."""
    model.geom_pos[ids] = PARK
    model.geom_conaffinity[ids] = 0
    model.geom_rgba[ids, 3] = 0.0


def set_geoms(model: mujoco.MjModel, ids: np.ndarray, obstacles: Sequence[Obstacle]) -> None:
    """Write ``obstacles[i]`` into slot geom ``ids[i]`` (its type's slot), enabled: pose,
    size, the broadphase bounds, collision bits. One array write per field, whatever the
    count (a batch of layouts places hundreds at once)."""
    if len(obstacles) == 0:
        return
    ids = np.asarray(ids, dtype=np.int64)
    half = np.array([o.half_extents for o in obstacles])
    box = np.array([isinstance(o, Box) for o in obstacles])
    # a box's size is its half extents; a cylinder's (radius, half height, 0)
    size = np.where(box[:, None], half, np.stack([half[:, 0], half[:, 2], np.zeros(len(half))], 1))
    rbound = np.hypot(size[:, 0], size[:, 1])  # a cylinder's bounding sphere
    for i in np.flatnonzero(box):  # a box's: np.linalg.norm, row by row (its own float)
        rbound[i] = float(np.linalg.norm(size[i]))
    model.geom_pos[ids] = [o.center for o in obstacles]
    model.geom_size[ids] = size
    model.geom_rbound[ids] = rbound
    model.geom_aabb[ids, :3] = 0.0
    model.geom_aabb[ids, 3:] = half
    model.geom_conaffinity[ids] = OBSTACLE_CONAFFINITY
    model.geom_rgba[ids, 3] = 1.0
