"""Fly a waypoint path with the rotor-level quadrotor and report what a real vehicle does.

The quadrotor twin of :func:`sim.flight.replay.replay`. The path is turned into a
minimum-snap reference (:func:`sim.quadrotor.min_snap.min_snap_through`, timed so the
reference stays inside the vehicle's thrust and tilt limits, and split where the
curve would leave the planned tube or free space), and the Lee SE(3) controller
(:class:`sim.quadrotor.se3.Se3Controller`) flies it with four rotor thrusts in
``mj_step`` on a model that holds the quadrotor of ``models/quadrotor`` and the
scene's obstacles, in the same slots :class:`sim.core.world.World` gives the point mass.
The flight starts hovering at rest at the path's first waypoint (the thesis flew
after take-off).

The report (:class:`QuadrotorReplayReport`) has every key of
:class:`sim.flight.replay.ReplayReport` plus what only a rotorcraft has: max tilt, the
fraction of control steps at thrust saturation, RMS / max position error against
the reference, peak speed and the integral of total thrust (N s, an energy proxy).
Clearance is the quadrotor's own (its collision sphere, ``QUADROTOR_RADIUS``), and
contacts are real contacts of that sphere with obstacles.

Deterministic: same scene, path and config, same bytes.
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from sim.core.mjutil import MujocoWarning, raise_on_warnings, warnings_of
from sim.core.obstacles import Slots, place_obstacles
from sim.core.scene import Scene
from sim.core.world import World
from sim.flight.replay import (
    Contact,
    OnWarning,
    ReplayConfig,
    ReplayReport,
    append_contacts,
    flight_setup,
    polyline_distance,
)
from sim.quadrotor.min_snap import MinSnapConfig, MinSnapTrajectory, min_snap_through
from sim.quadrotor.model import (
    COLLISION_GEOM,
    QuadrotorModelConfig,
    QuadrotorParams,
    compile_quadrotor,
)
from sim.quadrotor.se3 import Se3Controller, Se3Gains


@dataclass(frozen=True)
class QuadrotorReplayConfig:
    """Settings of one quadrotor flight.

    Attributes:
        gains: SE(3) controller gains and limits.
        trajectory: minimum-snap limits and refinement.
        model: motor lag.
        refine_free: split reference segments whose curve leaves free space for the
            quadrotor's sphere (World queries), not only the deviation tube.
        feedforward: feed the reference's jerk to the controller (its desired
            angular velocity); False flies Lee's law with zero desired rate.
        takeoff: start at rest on the floor below the start (the floor collides
            for this flight) and climb to the start first; the default starts
            hovering at the start, as the thesis' flights did after take-off.
        goal_tolerance, settle_speed, extra_time, start_tolerance, clearance_every,
        on_warning: as :class:`sim.flight.replay.ReplayConfig`.
    """

    gains: Se3Gains = field(default_factory=Se3Gains)
    trajectory: MinSnapConfig = field(default_factory=MinSnapConfig)
    model: QuadrotorModelConfig = field(default_factory=QuadrotorModelConfig)
    refine_free: bool = True
    feedforward: bool = True
    takeoff: bool = False
    goal_tolerance: float = 0.05
    settle_speed: float = 0.05
    extra_time: float = 3.0
    start_tolerance: float = 1e-6
    clearance_every: int = 5
    on_warning: OnWarning = OnWarning.RAISE

    @classmethod
    def like(cls, cfg: ReplayConfig) -> QuadrotorReplayConfig:
        """The quadrotor defaults with the replay settings shared with a point-mass config."""
        shared = ("goal_tolerance", "settle_speed", "extra_time", "start_tolerance")
        return cls(
            **{k: getattr(cfg, k) for k in shared},
            clearance_every=cfg.clearance_every,
            on_warning=cfg.on_warning,
        )


@dataclass(frozen=True)
class QuadrotorReplayReport(ReplayReport):
    """:class:`sim.flight.replay.ReplayReport` of a quadrotor flight, plus its own figures.

    ``qpos``/``qvel`` are the body position (m) and world velocity (m/s), ``(T, 3)``;
    ``ctrl`` is ``(T, 4)`` rotor thrust commands (N); ``reference`` the min-snap
    reference position.

    Attributes:
        quat: ``(T, 4)`` attitude ``(w, x, y, z)``.
        omega: ``(T, 3)`` body angular velocity (rad/s).
        saturated: ``(T,)`` the mixer gave something up at that step.
        max_tilt_deg: largest angle of the body z axis from vertical (deg).
        saturation_fraction: fraction of steps with ``saturated``.
        rms_position_error, max_position_error: ``|p - p_ref|`` (m).
        peak_speed: largest ``|v|`` (m/s).
        thrust_integral: integral of the total rotor thrust applied (N s).
        reference_factor: the min-snap time stretch chosen (see :mod:`sim.quadrotor.min_snap`).
    """

    quat: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    omega: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    saturated: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    max_tilt_deg: float = 0.0
    saturation_fraction: float = 0.0
    rms_position_error: float = 0.0
    max_position_error: float = 0.0
    peak_speed: float = 0.0
    thrust_integral: float = 0.0
    reference_factor: float = 1.0

    def summary(self) -> dict[str, Any]:
        return {
            **super().summary(),
            "vehicle": "quadrotor",
            "max_tilt_deg": self.max_tilt_deg,
            "saturation_fraction": self.saturation_fraction,
            "rms_position_error": self.rms_position_error,
            "max_position_error": self.max_position_error,
            "peak_speed": self.peak_speed,
            "thrust_integral": self.thrust_integral,
        }

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out["trajectory"]["quat"] = self.quat.tolist()
        out["trajectory"]["omega"] = self.omega.tolist()
        return out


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


def quadrotor_reference(
    scene: Scene,
    waypoints: np.ndarray,
    cfg: QuadrotorReplayConfig,
    world: World,
    params: QuadrotorParams,
) -> MinSnapTrajectory:
    """The min-snap reference the replay flies (refined against ``world`` when asked)."""
    is_free = None
    if cfg.refine_free and scene.obstacles:
        margin = params.radius - scene.robot_radius
        checker = world.inflated(margin) if margin > 0 else world

        def is_free(points: np.ndarray) -> np.ndarray:
            return ~checker.collides_many(points)

    return min_snap_through(
        waypoints,
        cfg.trajectory,
        gravity=params.gravity,
        max_specific_thrust=4 * params.thrust_max / params.mass,
        is_free=is_free,
    )


def replay_quadrotor(
    scene: Scene,
    path: np.ndarray,
    cfg: QuadrotorReplayConfig = QuadrotorReplayConfig(),
    *,
    world: World | None = None,
) -> QuadrotorReplayReport:
    """Fly ``path`` ``(N, 3)`` (m) in ``scene`` with the quadrotor.

    Args:
        scene: obstacles, start and goal. Its ``robot_radius`` is the radius the
            path was planned for; the flight uses the quadrotor's own sphere.
        path: waypoints, first one at ``scene.start``.
        cfg: controller, reference and replay settings.
        world: a World to reuse (moved to ``scene``); it answers the clearance and
            free-space queries, and keys the cached quadrotor model.

    Raises:
        ReplayError: malformed path, or its first waypoint is not the start.
        MujocoWarning: a MuJoCo warning fired and ``cfg.on_warning`` is RAISE.
    """
    waypoints, world = flight_setup(scene, path, cfg.start_tolerance, world)
    phys = physics_for(world, cfg.model)
    obstacle_ids = {int(g) for g in phys.place(scene)}
    model, data, params = phys.model, phys.data, phys.params
    quad_geom = phys.geom

    def counts(g1: int, g2: int) -> bool:  # the quadrotor against an obstacle
        return quad_geom in (g1, g2) and bool({g1, g2} & obstacle_ids)

    radius_shift = scene.robot_radius - params.radius  # world.clearance is for robot_radius
    flown = waypoints
    floor = model.geom("floor").id
    model.geom_conaffinity[floor] = 1 if cfg.takeoff else 0
    if cfg.takeoff and waypoints[0][2] > params.radius:
        ground = np.array([waypoints[0][0], waypoints[0][1], params.radius])
        flown = np.vstack([ground, waypoints])
    reference = quadrotor_reference(scene, flown, cfg, world, params)
    controller = Se3Controller(params, cfg.gains)
    goal = np.asarray(scene.goal, dtype=np.float64)

    dt = float(model.opt.timestep)
    max_steps = math.ceil((reference.duration + cfg.extra_time) / dt)
    ref_p, ref_v, ref_a, ref_j = reference.derivatives(np.arange(max_steps + 1) * dt, 3)
    if not cfg.feedforward:
        ref_j = np.zeros_like(ref_j)
    t_rec = np.empty(max_steps + 1)
    q_rec = np.empty((max_steps + 1, 7))
    v_rec = np.empty((max_steps + 1, 6))
    u_rec = np.empty((max_steps + 1, 4))
    sat_rec = np.zeros(max_steps + 1, dtype=bool)
    contacts: list[Contact] = []
    min_clearance = math.inf
    tol2, settle2 = cfg.goal_tolerance**2, cfg.settle_speed**2
    time_to_goal = math.nan
    thrust_integral = 0.0

    mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
    data.qpos[:3] = flown[0]
    if flown is not waypoints:
        data.ctrl[:] = 0.0  # on the ground, rotors idle
        if data.act.size:
            data.act[:] = 0.0
    mujoco.mj_forward(model, data)
    qpos, qvel = data.qpos, data.qvel
    step_control = controller.step
    wall0 = time.perf_counter()
    n = 0
    for step in range(max_steps + 1):
        thrusts, sat = step_control(ref_p[step], ref_v[step], ref_a[step], qpos, qvel, ref_j[step])
        t = data.time
        t_rec[n], q_rec[n], v_rec[n], u_rec[n], sat_rec[n] = t, qpos, qvel, thrusts, sat
        n += 1
        dx, dy, dz = qpos[0] - goal[0], qpos[1] - goal[1], qpos[2] - goal[2]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 <= tol2 and math.isnan(time_to_goal):
            time_to_goal = float(t)
        if step % cfg.clearance_every == 0 and obstacle_ids:
            min_clearance = min(min_clearance, world.clearance(qpos[:3]) + radius_shift)
        if t >= reference.duration and d2 <= tol2:
            if qvel[0] ** 2 + qvel[1] ** 2 + qvel[2] ** 2 <= settle2:
                break
        if step == max_steps:
            break
        data.ctrl[:] = thrusts
        mujoco.mj_step(model, data)
        thrust_integral += float(data.actuator_force.sum()) * dt
        append_contacts(data, model, counts, contacts)
        if step % 50 == 0 and data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            if cfg.on_warning is OnWarning.RAISE:
                raise_on_warnings(data, "quadrotor replay")
            break  # NaN accelerations: MuJoCo reset the state; nothing after is real
    wall = time.perf_counter() - wall0
    found = warnings_of(data)
    if found and cfg.on_warning is OnWarning.RAISE:
        raise MujocoWarning(f"MuJoCo warnings (quadrotor replay): {found} at t={data.time:.4f} s")
    pos = q_rec[:n, :3].copy()
    if obstacle_ids:
        min_clearance = min(min_clearance, world.clearance(pos[-1]) + radius_shift)
    else:
        min_clearance = 10.0
    if contacts:
        min_clearance = min(min_clearance, -max(c.depth for c in contacts))
    quat = q_rec[:n, 3:7].copy()
    vel = v_rec[:n, :3].copy()
    ref = ref_p[:n].copy()
    dev = polyline_distance(pos, flown)
    err = np.linalg.norm(pos - ref, axis=1)
    cos_tilt = 1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2) / np.sum(quat**2, axis=1)
    final = pos[-1] - goal
    return QuadrotorReplayReport(
        t=t_rec[:n].copy(),
        qpos=pos,
        qvel=vel,
        ctrl=u_rec[:n].copy(),
        reference=ref,
        planned=flown,
        reached_goal=bool(float(final @ final) <= tol2),
        time_to_goal=time_to_goal,
        rms_deviation=float(np.sqrt(np.mean(dev**2))),
        max_deviation=float(dev.max()),
        min_clearance=float(min_clearance),
        contacts=tuple(contacts),
        warnings=found,
        duration=reference.duration,
        wall_s=wall,
        quat=quat,
        omega=v_rec[:n, 3:6].copy(),
        saturated=sat_rec[:n].copy(),
        max_tilt_deg=float(np.degrees(np.arccos(np.clip(cos_tilt, -1, 1))).max()),
        saturation_fraction=float(sat_rec[:n].mean()),
        rms_position_error=float(np.sqrt(np.mean(err**2))),
        max_position_error=float(err.max()),
        peak_speed=float(np.linalg.norm(vel, axis=1).max()),
        thrust_integral=thrust_integral,
        reference_factor=reference.time_factor,
    )


def for_quadrotor(scene: Scene) -> Scene:
    """``scene`` with ``robot_radius`` = the quadrotor's collision radius, for planning."""
    from sim.quadrotor.model import quadrotor_radius

    return replace(scene, robot_radius=quadrotor_radius())


__all__ = [
    "QuadrotorPhysics",
    "QuadrotorReplayConfig",
    "QuadrotorReplayReport",
    "for_quadrotor",
    "physics_for",
    "quadrotor_reference",
    "replay_quadrotor",
]
