"""Fly a waypoint path in MuJoCo dynamics and report what really happened.

:func:`replay` puts the UAV at rest on the first waypoint, lets the
:class:`~sim.uav.control.UavController` track the time-parametrised path with
``mj_step`` on :attr:`World.model <sim.core.world.World>` (the physics model holding
the same obstacle geoms every planner was checked against), and returns a
:class:`~sim.flight.report.ReplayReport`: the trajectory, whether and when the goal
was reached, the deviation from the planned polyline, the minimum clearance
(:meth:`World.clearance`, i.e. ``mj_geomDistance``) and every contact of the UAV
with an obstacle. Contacts here are real: the UAV bounces off, it is not refused.

The loop itself is :func:`sim.flight.loop.fly`; the point mass is its
:class:`PointMass` vehicle. ``replay(..., vehicle="quadrotor")`` flies the rotor-level
quadrotor instead (:mod:`sim.flight.replay_quadrotor`); its report holds every key of
this one and more. A batch of flights and its physics-validated reliability figures
are :mod:`sim.flight.reliability`'s; the path file is :mod:`sim.core.pathfile`'s.

Everything is deterministic: same scene, path and config, same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from sim.core.scene import Scene
from sim.core.world import World
from sim.flight.loop import OnWarning, ReplayError, fly
from sim.flight.report import ReplayReport, flight_setup, uav_report_fields
from sim.flight.wind import FlightWind, check_wind
from sim.sensing.wind import POINT_DRAG
from sim.uav.control import Trajectory, UavControlConfig, UavController


class Vehicle(StrEnum):
    """What flies the path: the point mass (fast default) or the rotor-level quadrotor."""

    POINT = "point"  # models/uav: ideal force control, trapezoid reference
    QUADROTOR = "quadrotor"  # models/quadrotor: rotor thrusts, SE(3) control, min snap


def as_vehicle(vehicle: str | Vehicle) -> Vehicle:
    """``vehicle`` as a :class:`Vehicle`; ValueError naming the field otherwise."""
    try:
        return Vehicle(vehicle)
    except ValueError:
        choices = ", ".join(repr(v.value) for v in Vehicle)
        raise ValueError(f"vehicle: expected one of {choices}, got {vehicle!r}") from None


@dataclass(frozen=True)
class ReplayConfig:
    """Settings of one replay.

    Attributes:
        control: controller gains and speed/acceleration/force limits.
        goal_tolerance: the goal is reached when the UAV centre is within this (m).
        settle_speed: the flight ends early once the reference has arrived and the
            UAV is within ``goal_tolerance`` and slower than this (m/s).
        extra_time: time (s) allowed after the reference arrives before giving up.
        start_tolerance: the path's first waypoint must be this close to the
            scene's start (m).
        clearance_every: compute the clearance every this many physics steps
            (and at the last one); 1 = every 2 ms step.
        on_warning: raise on a MuJoCo warning, or record it.
        wind: gust intensity (m/s) of the sensing task's wind (:mod:`sim.flight.wind`:
            steady sigma / 2 plus Ornstein-Uhlenbeck gusts, through linear drag); 0 = still air.
        wind_seed: the wind's random stream.
    """

    control: UavControlConfig = field(default_factory=UavControlConfig)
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


class PointMass:
    """The point-mass UAV (``models/uav``) as a :class:`sim.flight.loop.FlightVehicle`.

    Flies the trapezoid :class:`~sim.uav.control.Trajectory` through ``waypoints``
    ``(N, 3)`` (m) to ``goal`` (m) with the :class:`~sim.uav.control.UavController` on ``world``'s
    physics; its records are the report's ``qpos``, ``qvel`` (m, m/s) and ``ctrl`` (N).
    """

    name = "replay"

    def __init__(
        self,
        world: World,
        waypoints: np.ndarray,
        goal: np.ndarray,
        control: UavControlConfig,
        goal_tolerance: float,
    ) -> None:
        model = world.model
        self.world, self.model, self.data = world, model, world.data
        self.waypoints = waypoints
        self.trajectory = Trajectory.through(waypoints, control.max_speed, control.max_accel)
        self.duration = self.trajectory.duration
        self.controller = UavController(model, self.trajectory, control)
        self.actuators = self.controller.actuator_ids
        self.goal = np.asarray(goal, dtype=np.float64)
        self.goal_tolerance = goal_tolerance
        self.uav_geom = model.geom("uav_collision").id
        self.obstacle_ids = {int(g) for g in world.obstacle_geoms}
        self.measures_clearance = bool(self.obstacle_ids)
        qpos_adr = [int(model.jnt_qposadr[model.joint(n).id]) for n in ("x", "y", "z")]
        qvel_adr = [int(model.jnt_dofadr[model.joint(n).id]) for n in ("x", "y", "z")]
        if qpos_adr != list(range(qpos_adr[0], qpos_adr[0] + 3)) or qvel_adr != list(
            range(qvel_adr[0], qvel_adr[0] + 3)
        ):
            raise ReplayError("the UAV's x, y, z joints must be consecutive in qpos/qvel")
        self.qpos_of = slice(qpos_adr[0], qpos_adr[0] + 3)  # slices: cheaper than fancy indexing
        self.qvel_of = slice(qvel_adr[0], qvel_adr[0] + 3)

    def reset(self, steps: int) -> None:
        self.world.reset_physics(self.waypoints[0])
        dt = float(self.model.opt.timestep)
        # the reference depends on time only: sample it for every step at once
        self.ref_p, self.ref_v, self.ref_a = self.trajectory.sample_many(np.arange(steps) * dt)
        self.qpos, self.qvel, self.ctrl = (np.empty((steps, 3)) for _ in range(3))

    def observe(self, step: int) -> tuple[np.ndarray, float]:
        pos = self.data.qpos[self.qpos_of].copy()
        vel = self.data.qvel[self.qvel_of].copy()
        force = self.controller.force_from_reference(
            self.ref_p[step], self.ref_v[step], self.ref_a[step], pos, vel
        )
        self.qpos[step], self.qvel[step], self.ctrl[step] = pos, vel, force
        to_goal = pos - self.goal
        return force, float(to_goal @ to_goal)

    def speed2(self, step: int) -> float:
        vel = self.qvel[step]
        return float(vel @ vel)

    def clearance(self, step: int) -> float:
        return self.world.clearance(self.qpos[step])

    def counts(self, g1: int, g2: int) -> bool:  # the UAV against an obstacle
        return self.uav_geom in (g1, g2) and bool({g1, g2} & self.obstacle_ids)

    def after_step(self) -> None:
        pass


def replay(
    scene: Scene,
    path: np.ndarray,
    cfg: ReplayConfig = ReplayConfig(),
    *,
    world: World | None = None,
    vehicle: str | Vehicle = Vehicle.POINT,
) -> ReplayReport:
    """Fly ``path`` ``(N, 3)`` (m) in ``scene`` with MuJoCo dynamics.

    Args:
        scene: obstacles, start and goal.
        path: waypoints, first one at ``scene.start``.
        cfg: a :class:`ReplayConfig`. For the quadrotor, a
            :class:`sim.flight.replay_quadrotor.QuadrotorReplayConfig`, or a ReplayConfig
            whose shared settings (tolerances, extra time, warnings) it takes.
        world: a World to reuse (it is moved to ``scene``); saves a compile per call.
        vehicle: ``"point"`` or ``"quadrotor"``
            (:func:`sim.flight.replay_quadrotor.replay_quadrotor`, whose report adds tilt,
            saturation, tracking error, peak speed and thrust integral).

    Raises:
        ReplayError: malformed path, or its first waypoint is not the start.
        MujocoWarning: a MuJoCo warning fired and ``cfg.on_warning`` is RAISE.
    """
    if as_vehicle(vehicle) is Vehicle.QUADROTOR:
        # imported here: the minimum-snap reference pulls in SciPy, which point-mass
        # flights (and every command that imports this module) need not pay for
        from sim.flight.replay_quadrotor import QuadrotorReplayConfig, replay_quadrotor

        if not isinstance(cfg, QuadrotorReplayConfig):
            cfg = QuadrotorReplayConfig.like(cfg)
        return replay_quadrotor(scene, path, cfg, world=world)
    waypoints, world = flight_setup(scene, path, cfg.start_tolerance, world)
    uav = PointMass(world, waypoints, scene.goal, cfg.control, cfg.goal_tolerance)
    wind = None
    if cfg.wind > 0:
        dofs = np.arange(uav.qvel_of.start, uav.qvel_of.stop)
        wind = FlightWind(cfg.wind, cfg.wind_seed, POINT_DRAG, uav.model.body("uav").id, dofs)
    log = fly(
        uav,
        settle_speed=cfg.settle_speed,
        extra_time=cfg.extra_time,
        clearance_every=cfg.clearance_every,
        on_warning=cfg.on_warning,
        wind=wind,
    )
    n = log.steps
    return ReplayReport(
        **uav_report_fields(
            log,
            qpos=uav.qpos[:n].copy(),
            qvel=uav.qvel[:n].copy(),
            ctrl=uav.ctrl[:n].copy(),
            reference=uav.ref_p[:n].copy(),
            planned=waypoints,
            goal=uav.goal,
            goal_tolerance=cfg.goal_tolerance,
            duration=uav.duration,
        )
    )
