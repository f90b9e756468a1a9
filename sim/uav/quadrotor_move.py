"""One lattice move flown by the rotor-level quadrotor: ``UavGrid(mode="dynamic", vehicle="quadrotor")``.

:class:`QuadrotorHop` is the quadrotor's twin of the point mass's PD hop in
:mod:`sim.envs.uav_grid`. A move from waypoint ``a`` to ``b`` is a rest-to-rest
minimum-snap reference (:func:`sim.quadrotor.min_snap.min_snap_through`, timed by its
thrust/tilt rule) flown by the SE(3) controller for ``max(flight_time, reference
duration + settle_time)`` seconds on the World's quadrotor model
(:func:`sim.quadrotor.physics.physics_for`). Any contact of the quadrotor's sphere
with an obstacle refuses the move, and the vehicle is put back hovering at rest at
the waypoint it left, as the point mass is.

The reference of a move depends only on its offset ``b - a`` (six lattice moves),
so each is solved once and shifted.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sim.core.mjutil import raise_on_warnings
from sim.core.scene import Scene
from sim.core.world import World
from sim.quadrotor.min_snap import MinSnapConfig, min_snap_through
from sim.quadrotor.model import QuadrotorModelConfig
from sim.quadrotor.physics import physics_for
from sim.quadrotor.se3 import Se3Controller, Se3Gains


class QuadrotorHop:
    """Fly single lattice moves with the quadrotor on ``world``'s obstacles.

    Args:
        world: the env's World (its obstacle slots and current scene).
        flight_time: least time (s) flown per move.
        settle_time: time (s) flown after the reference arrives.
        gains, trajectory: controller and reference settings (default: their defaults).
    """

    def __init__(
        self,
        world: World,
        flight_time: float,
        *,
        settle_time: float = 0.3,
        gains: Se3Gains | None = None,
        trajectory: MinSnapConfig | None = None,
    ) -> None:
        self.world = world
        self.phys = physics_for(world, QuadrotorModelConfig())
        self.controller = Se3Controller(self.phys.params, gains or Se3Gains())
        self.trajectory = trajectory or MinSnapConfig()
        self.flight_time = flight_time
        self.settle_time = settle_time
        self._moves: dict[tuple[float, float, float], tuple[np.ndarray, ...]] = {}
        self._obstacles: set[int] = set()

    def reset(self, scene: Scene, position: np.ndarray | tuple[float, float, float]) -> None:
        """Place ``scene``'s obstacles and hover at rest at ``position`` (m)."""
        self._obstacles = {int(g) for g in self.phys.place(scene)}
        self.phys.model.geom_conaffinity[self.phys.model.geom("floor").id] = 0  # no take-off
        self._hover_at(position)

    def _hover_at(self, position) -> None:
        model, data = self.phys.model, self.phys.data
        mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
        data.qpos[:3] = position
        mujoco.mj_forward(model, data)

    @property
    def position(self) -> np.ndarray:
        """The flown position (m), ``(3,)``."""
        return self.phys.data.qpos[:3].copy()

    def _reference(self, offset: tuple[float, float, float]) -> tuple[np.ndarray, ...]:
        ref = self._moves.get(offset)
        if ref is None:
            p = self.phys.params
            traj = min_snap_through(
                np.array([(0.0, 0.0, 0.0), offset]),
                self.trajectory,
                gravity=p.gravity,
                max_specific_thrust=4 * p.thrust_max / p.mass,
            )
            dt = float(self.phys.model.opt.timestep)
            seconds = max(self.flight_time, traj.duration + self.settle_time)
            ref = self._moves[offset] = traj.sample_many(np.arange(math.ceil(seconds / dt)) * dt)
        return ref

    def fly(self, start: tuple[float, float, float], target: tuple[float, float, float]) -> bool:
        """Fly from waypoint ``start`` to ``target`` (m); False (and back at ``start``) on contact."""
        offset = tuple(round(t - s, 12) for s, t in zip(start, target, strict=True))
        ref_p, ref_v, ref_a = self._reference(offset)
        model, data = self.phys.model, self.phys.data
        qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
        origin = np.asarray(start, dtype=np.float64)
        geom, obstacles = self.phys.geom, self._obstacles
        step = self.controller.step
        for k in range(len(ref_p)):
            ctrl[:], _ = step(origin + ref_p[k], ref_v[k], ref_a[k], qpos, qvel)
            mujoco.mj_step(model, data)
            for i in range(data.ncon):
                g1, g2 = int(data.contact.geom1[i]), int(data.contact.geom2[i])
                if geom in (g1, g2) and (g1 in obstacles or g2 in obstacles):
                    self._hover_at(start)
                    return False
        raise_on_warnings(data, "UavGrid quadrotor step")
        return True
