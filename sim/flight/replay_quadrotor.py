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

The flight is :func:`sim.flight.loop.fly` with the :class:`Quadrotor` vehicle. The
report (:class:`QuadrotorReplayReport`) has every key of
:class:`sim.flight.report.ReplayReport` plus what only a rotorcraft has: max tilt, the
fraction of control steps at thrust saturation, RMS / max position error against
the reference, peak speed and the integral of total thrust (N s, an energy proxy).
Clearance is the quadrotor's own (its collision sphere, ``QUADROTOR_RADIUS``), and
contacts are real contacts of that sphere with obstacles.

Deterministic: same scene, path and config, same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from sim.core.scene import Scene
from sim.core.world import World
from sim.flight.loop import OnWarning, fly
from sim.flight.report import FlightSettings, ReplayReport, flight_setup, uav_report_fields
from sim.flight.wind import check_wind, free_body_wind
from sim.quadrotor.min_snap import MinSnapConfig, MinSnapTrajectory, min_snap_through
from sim.quadrotor.model import QuadrotorModelConfig, QuadrotorParams, quadrotor_radius
from sim.quadrotor.physics import physics_for
from sim.quadrotor.se3 import Se3Controller, Se3Gains
from sim.sensing.wind import QUADROTOR_DRAG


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
        on_warning, wind, wind_seed: as :class:`sim.flight.replay.ReplayConfig` (every UAV flight's
            :class:`sim.flight.report.FlightSettings`).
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
    wind: float = 0.0
    wind_seed: int = 0

    def __post_init__(self) -> None:
        check_wind(self.wind)

    @classmethod
    def like(cls, cfg: FlightSettings) -> QuadrotorReplayConfig:
        """The quadrotor defaults with the replay settings of ``cfg`` (a point-mass
        :class:`sim.flight.replay.ReplayConfig`) that every UAV flight shares."""
        shared = ("goal_tolerance", "settle_speed", "extra_time", "start_tolerance", "wind",
                  "wind_seed")  # fmt: skip
        return cls(
            **{k: getattr(cfg, k) for k in shared},
            clearance_every=cfg.clearance_every,
            on_warning=cfg.on_warning,
        )


@dataclass(frozen=True)
class QuadrotorReplayReport(ReplayReport):
    """:class:`sim.flight.report.ReplayReport` of a quadrotor flight, plus its own figures.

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


class Quadrotor:
    """The rotor-level quadrotor as a :class:`sim.flight.loop.FlightVehicle`.

    Flies ``waypoints`` ``(N, 3)`` (m; with a point on the floor below the first for a
    take-off: :attr:`flown`) on the minimum-snap :attr:`reference` with the SE(3)
    controller and four rotor thrusts in ``world``'s cached quadrotor model
    (:func:`sim.quadrotor.physics.physics_for`). Clearance and free-space answers come
    from ``world`` (planned for ``scene.robot_radius``, shifted to the quadrotor's own
    sphere). Its records are the full ``qpos`` ``(T, 7)``, ``qvel`` ``(T, 6)``, thrust
    commands ``(T, 4)`` (N) and the mixer's saturation flags; it integrates the applied
    thrust (N s).
    """

    name = "quadrotor replay"
    actuators = slice(None)

    def __init__(
        self,
        scene: Scene,
        world: World,
        waypoints: np.ndarray,
        cfg: QuadrotorReplayConfig,
    ) -> None:
        phys = physics_for(world, cfg.model)
        self.world, self.phys = world, phys
        self.model, self.data, self.params = phys.model, phys.data, phys.params
        self.dt = float(self.model.opt.timestep)
        self.obstacle_ids = {int(g) for g in phys.place(scene)}
        self.measures_clearance = bool(self.obstacle_ids)
        radius = self.params.radius
        self.radius_shift = scene.robot_radius - radius  # world.clearance is for robot_radius
        self.model.geom_conaffinity[self.model.geom("floor").id] = 1 if cfg.takeoff else 0
        self.on_ground = bool(cfg.takeoff and waypoints[0][2] > radius)
        self.flown = waypoints
        if self.on_ground:  # climb from the floor below the start first
            ground = np.array([waypoints[0][0], waypoints[0][1], radius])
            self.flown = np.vstack([ground, waypoints])
        self.reference = quadrotor_reference(scene, self.flown, cfg, world, self.params)
        self.duration = self.reference.duration
        self.controller = Se3Controller(self.params, cfg.gains)
        self.goal = np.asarray(scene.goal, dtype=np.float64)
        self.goal_tolerance = cfg.goal_tolerance
        self.feedforward = cfg.feedforward
        self.thrust_integral = 0.0

    def reset(self, steps: int) -> None:
        model, data = self.model, self.data
        dt = float(model.opt.timestep)
        ref = self.reference.derivatives(np.arange(steps) * dt, 3)
        self.ref_p, self.ref_v, self.ref_a, self.ref_j = ref
        if not self.feedforward:
            self.ref_j = np.zeros_like(self.ref_j)
        self.q, self.v = np.empty((steps, 7)), np.empty((steps, 6))
        self.u, self.sat = np.empty((steps, 4)), np.zeros(steps, dtype=bool)
        self.thrust_integral = 0.0
        mujoco.mj_resetDataKeyframe(model, data, model.key("hover").id)
        data.qpos[:3] = self.flown[0]
        if self.on_ground:
            data.ctrl[:] = 0.0  # on the ground, rotors idle
            if data.act.size:
                data.act[:] = 0.0
        mujoco.mj_forward(model, data)
        self._qpos, self._qvel, self._step = data.qpos, data.qvel, self.controller.step

    def observe(self, step: int) -> tuple[np.ndarray, float]:
        qpos, qvel = self._qpos, self._qvel
        thrusts, sat = self._step(
            self.ref_p[step], self.ref_v[step], self.ref_a[step], qpos, qvel, self.ref_j[step]
        )
        self.q[step], self.v[step], self.u[step], self.sat[step] = qpos, qvel, thrusts, sat
        goal = self.goal
        dx, dy, dz = qpos[0] - goal[0], qpos[1] - goal[1], qpos[2] - goal[2]
        return thrusts, dx * dx + dy * dy + dz * dz

    def speed2(self, step: int) -> float:
        v = self.v[step]
        return v[0] ** 2 + v[1] ** 2 + v[2] ** 2

    def clearance(self, step: int) -> float:
        return self.world.clearance(self.q[step, :3]) + self.radius_shift

    def counts(self, g1: int, g2: int) -> bool:  # the quadrotor against an obstacle
        return self.phys.geom in (g1, g2) and bool({g1, g2} & self.obstacle_ids)

    def after_step(self) -> None:
        self.thrust_integral += float(self.data.actuator_force.sum()) * self.dt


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
    quad = Quadrotor(scene, world, waypoints, cfg)
    log = fly(
        quad,
        settle_speed=cfg.settle_speed,
        extra_time=cfg.extra_time,
        clearance_every=cfg.clearance_every,
        on_warning=cfg.on_warning,
        wind=free_body_wind(cfg.wind, cfg.wind_seed, QUADROTOR_DRAG, quad.model),
    )
    n = log.steps
    pos, quat, vel = quad.q[:n, :3].copy(), quad.q[:n, 3:7].copy(), quad.v[:n, :3].copy()
    ref = quad.ref_p[:n].copy()
    err = np.linalg.norm(pos - ref, axis=1)
    cos_tilt = 1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2) / np.sum(quat**2, axis=1)
    return QuadrotorReplayReport(
        **uav_report_fields(
            log,
            qpos=pos,
            qvel=vel,
            ctrl=quad.u[:n].copy(),
            reference=ref,
            planned=quad.flown,
            goal=quad.goal,
            goal_tolerance=cfg.goal_tolerance,
            duration=quad.duration,
        ),
        quat=quat,
        omega=quad.v[:n, 3:6].copy(),
        saturated=quad.sat[:n].copy(),
        max_tilt_deg=float(np.degrees(np.arccos(np.clip(cos_tilt, -1, 1))).max()),
        saturation_fraction=float(quad.sat[:n].mean()),
        rms_position_error=float(np.sqrt(np.mean(err**2))),
        max_position_error=float(err.max()),
        peak_speed=float(np.linalg.norm(vel, axis=1).max()),
        thrust_integral=quad.thrust_integral,
        reference_factor=quad.reference.time_factor,
    )


def for_quadrotor(scene: Scene) -> Scene:
    """``scene`` with ``robot_radius`` = the quadrotor's collision radius, for planning."""
    return replace(scene, robot_radius=quadrotor_radius())


__all__ = [
    "Quadrotor",
    "QuadrotorReplayConfig",
    "QuadrotorReplayReport",
    "for_quadrotor",
    "quadrotor_reference",
    "replay_quadrotor",
]
