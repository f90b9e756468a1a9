"""The quadrotor's MuJoCo model beside a World's obstacles: one compiled twin per World.

A :class:`sim.core.world.World` compiles the point mass among obstacle slots; the
quadrotor's flights (:mod:`sim.flight.replay_quadrotor`), its lattice moves
(:mod:`sim.uav.quadrotor_move`) and its films (:mod:`sim.render.video`) need the
quadrotor of ``models/quadrotor`` among the same slots. :func:`physics_for` compiles that
twin once per World and motor-lag setting and keeps it while the World lives, so a
batch of flights compiles once; the obstacles follow whatever scene it is placed in.
"""

from __future__ import annotations

import weakref

import mujoco
import numpy as np

from sim.core.obstacles import Slots, place_obstacles
from sim.core.scene import Scene
from sim.core.world import World
from sim.quadrotor.model import (
    COLLISION_GEOM,
    QuadrotorModelConfig,
    QuadrotorParams,
    compile_quadrotor,
)


class QuadrotorPhysics:
    """The quadrotor model with a World's obstacle slots; obstacles follow the World's scene."""

    def __init__(self, world: World, model_cfg: QuadrotorModelConfig) -> None:
        self.capacity = world.capacity
        self.model_cfg = model_cfg
        self.model = compile_quadrotor(model_cfg, *world.capacity)
        self.data = mujoco.MjData(self.model)
        self.params = QuadrotorParams.of(self.model)
        self.slots = Slots.of(self.model, *world.capacity)
        self.geom = self.model.geom(COLLISION_GEOM).id
        self.scene: Scene | None = None

    def place(self, scene: Scene) -> np.ndarray:
        """Put ``scene``'s obstacles into the slots; returns their geom ids."""
        if self.scene is None or self.scene.obstacles != scene.obstacles:
            place_obstacles(self.model, self.slots, scene.obstacles)
        self.scene = scene
        return self.slots.ids(scene.obstacles)


# one quadrotor model per World (and lag setting): a batch of flights compiles once
_PHYSICS: weakref.WeakKeyDictionary[World, dict[QuadrotorModelConfig, QuadrotorPhysics]] = (
    weakref.WeakKeyDictionary()
)


def physics_for(world: World, model_cfg: QuadrotorModelConfig) -> QuadrotorPhysics:
    """The cached :class:`QuadrotorPhysics` of ``world`` (recompiled if its slots grew)."""
    per_world = _PHYSICS.setdefault(world, {})
    phys = per_world.get(model_cfg)
    if phys is None or phys.capacity != world.capacity:
        phys = per_world[model_cfg] = QuadrotorPhysics(world, model_cfg)
    return phys
