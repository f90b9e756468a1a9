"""Fly a waypoint path in MuJoCo dynamics and report what really happened.

:func:`replay` puts the UAV at rest on the first waypoint, lets the
:class:`~sim.uav.control.UavController` track the time-parametrised path with
``mj_step`` on :attr:`World.model <sim.core.world.World>` (the physics model holding
the same obstacle geoms every planner was checked against), and returns a
:class:`ReplayReport`: the trajectory, whether and when the goal was reached, the
deviation from the planned polyline, the minimum clearance
(:meth:`World.clearance`, i.e. ``mj_geomDistance``) and every contact of the UAV
with an obstacle. Contacts here are real: the UAV bounces off, it is not refused.

A batch of flights and its physics-validated reliability figures are
:mod:`sim.flight.reliability`'s; the path file is :mod:`sim.core.pathfile`'s.

``replay(..., vehicle="quadrotor")`` flies the rotor-level quadrotor instead
(:mod:`sim.flight.replay_quadrotor`); its report holds every key of this one and more.

Everything is deterministic: same scene, path and config, same bytes.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import mujoco
import numpy as np

from sim.core.mjutil import MujocoWarning, raise_on_warnings, warnings_of
from sim.core.pathfile import PathFileError, as_waypoints
from sim.core.scene import Scene
from sim.core.world import CONTACT_TOLERANCE, World
from sim.uav.control import Trajectory, UavControlConfig, UavController


class ReplayError(ValueError):
    """A path cannot be flown as given (malformed, or not starting at the start)."""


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


class OnWarning(StrEnum):
    """What a MuJoCo warning counter does to a replay."""

    RAISE = "raise"  # stop with sim.core.mjutil.MujocoWarning
    RECORD = "record"  # finish (or stop at the first NaN) and list it in the report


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
    """

    control: UavControlConfig = field(default_factory=UavControlConfig)
    goal_tolerance: float = 0.05
    settle_speed: float = 0.05
    extra_time: float = 3.0
    start_tolerance: float = 1e-6
    clearance_every: int = 5
    on_warning: OnWarning = OnWarning.RAISE


@dataclass(frozen=True)
class Contact:
    """One contact of the UAV with an obstacle at one physics step.

    Attributes:
        t: simulation time (s).
        geom1, geom2: MuJoCo geom names (the UAV's and the obstacle's).
        depth: penetration depth (m, > 0).
        pos: contact point (m).
    """

    t: float
    geom1: str
    geom2: str
    depth: float
    pos: tuple[float, float, float]

    def to_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "geom1": self.geom1,
            "geom2": self.geom2,
            "depth": self.depth,
            "pos": list(self.pos),
        }


def append_contacts(
    data: mujoco.MjData,
    model: mujoco.MjModel,
    counts: Callable[[int, int], bool],
    out: list[Contact],
) -> None:
    """Append this step's penetrating contacts (deeper than ``CONTACT_TOLERANCE``) between
    geoms ``g1, g2`` for which ``counts(g1, g2)`` holds; one loop for every replay."""
    for i in range(data.ncon):  # usually 0: free motion has no contacts
        c = data.contact[i]
        if c.dist >= -CONTACT_TOLERANCE:
            continue
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        if not counts(g1, g2):
            continue
        out.append(
            Contact(
                float(data.time),
                model.geom(g1).name,
                model.geom(g2).name,
                float(-c.dist),
                (float(c.pos[0]), float(c.pos[1]), float(c.pos[2])),
            )
        )


@dataclass(frozen=True)
class ReplayReport:
    """What happened when a path was flown.

    Attributes:
        t: ``(T,)`` time (s) of each recorded step (0 first, every physics step).
        qpos, qvel: ``(T, 3)`` UAV position (m) and velocity (m/s).
        ctrl: ``(T, 3)`` actuator forces (N) applied from that time on.
        reference: ``(T, 3)`` reference position (m) of the controller.
        planned: ``(K, 3)`` the planned waypoints flown (as given).
        reached_goal: ended within ``goal_tolerance`` of the scene's goal.
        time_to_goal: first time (s) within ``goal_tolerance`` of the goal
            (``nan`` if never).
        rms_deviation, max_deviation: distance (m) of the flown positions from the
            planned polyline.
        min_clearance: smallest signed surface distance (m) to any obstacle seen
            along the flight (negative: penetration; 10 m cap when no obstacles).
        contacts: every UAV-obstacle contact deeper than ``CONTACT_TOLERANCE``.
        warnings: MuJoCo warning counters that fired (empty when clean).
        duration: planned duration (s) of the reference trajectory.
        wall_s: wall-clock time (s) of the simulation loop.
    """

    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    reference: np.ndarray
    planned: np.ndarray
    reached_goal: bool
    time_to_goal: float
    rms_deviation: float
    max_deviation: float
    min_clearance: float
    contacts: tuple[Contact, ...]
    warnings: dict[str, int]
    duration: float
    wall_s: float

    @property
    def collided(self) -> bool:
        """True when the flight touched an obstacle."""
        return len(self.contacts) > 0

    @property
    def sim_time(self) -> float:
        """Simulated time (s)."""
        return float(self.t[-1])

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_s if self.wall_s > 0 else math.inf

    def summary(self) -> dict[str, Any]:
        """The scalar figures, JSON-ready (no trajectory arrays)."""
        ttg = self.time_to_goal
        return {
            "reached_goal": self.reached_goal,
            "collided": self.collided,
            "time_to_goal": None if math.isnan(ttg) else ttg,
            "rms_deviation": self.rms_deviation,
            "max_deviation": self.max_deviation,
            "min_clearance": self.min_clearance,
            "n_contacts": len(self.contacts),
            "max_contact_depth": max((c.depth for c in self.contacts), default=0.0),
            "warnings": dict(self.warnings),
            "planned_duration": self.duration,
            "sim_time": self.sim_time,
            "wall_s": self.wall_s,
            "realtime_factor": self.realtime_factor,
        }

    def to_dict(self) -> dict[str, Any]:
        """Summary plus every contact, the planned path and the trajectory."""
        return {
            **self.summary(),
            "contacts": [c.to_dict() for c in self.contacts],
            "planned": self.planned.tolist(),
            "trajectory": {
                "t": self.t.tolist(),
                "qpos": self.qpos.tolist(),
                "qvel": self.qvel.tolist(),
                "ctrl": self.ctrl.tolist(),
            },
        }


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance (m) of each of ``points`` (T, 3) to the polyline ``(K, 3)`` -> ``(T,)``."""
    points = np.asarray(points, dtype=np.float64)
    polyline = np.asarray(polyline, dtype=np.float64)
    if len(polyline) == 1:
        return np.linalg.norm(points - polyline[0], axis=1)
    best = np.full(len(points), np.inf)
    for a, b in itertools.pairwise(polyline):
        ab = b - a
        denom = float(ab @ ab)
        s = np.zeros(len(points)) if denom == 0 else np.clip((points - a) @ ab / denom, 0, 1)
        best = np.minimum(best, np.linalg.norm(points - (a + s[:, None] * ab), axis=1))
    return best


def _as_path(path: Any) -> np.ndarray:
    try:
        return as_waypoints(path, "path")
    except PathFileError as exc:  # the same rule as the path file's; a replay's own error
        raise ReplayError(str(exc)) from None


def flight_setup(
    scene: Scene, path: Any, start_tolerance: float, world: World | None
) -> tuple[np.ndarray, World]:
    """The checked ``(N, 3)`` waypoints and a World on ``scene`` (reused when given).

    Raises ReplayError for a malformed path or one that does not begin at the start.
    """
    waypoints = _as_path(path)
    gap = float(np.linalg.norm(waypoints[0] - np.asarray(scene.start)))
    if gap > start_tolerance:
        raise ReplayError(
            f"path: first waypoint {waypoints[0].tolist()} is {gap:.3g} m from the "
            f"scene's start {list(scene.start)}"
        )
    if world is None:
        world = World(scene)
    elif world.scene is not scene:
        world.set_obstacles(scene)
    return waypoints, world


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
        cfg: controller and replay settings. For the quadrotor, a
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
        from sim.flight.replay_quadrotor import QuadrotorReplayConfig, replay_quadrotor

        if not isinstance(cfg, QuadrotorReplayConfig):
            cfg = QuadrotorReplayConfig.like(cfg)
        return replay_quadrotor(scene, path, cfg, world=world)
    waypoints, world = flight_setup(scene, path, cfg.start_tolerance, world)
    model, data = world.model, world.data
    ctl = cfg.control
    trajectory = Trajectory.through(waypoints, ctl.max_speed, ctl.max_accel)
    controller = UavController(model, trajectory, ctl)
    act = controller.actuator_ids
    uav_geom = model.geom("uav_collision").id
    obstacle_ids = {int(g) for g in world.obstacle_geoms}

    def counts(g1: int, g2: int) -> bool:  # the UAV against an obstacle
        return uav_geom in (g1, g2) and bool({g1, g2} & obstacle_ids)

    goal = np.asarray(scene.goal, dtype=np.float64)
    qpos_adr = [int(model.jnt_qposadr[model.joint(n).id]) for n in ("x", "y", "z")]
    qvel_adr = [int(model.jnt_dofadr[model.joint(n).id]) for n in ("x", "y", "z")]
    if qpos_adr != list(range(qpos_adr[0], qpos_adr[0] + 3)) or qvel_adr != list(
        range(qvel_adr[0], qvel_adr[0] + 3)
    ):
        raise ReplayError("the UAV's x, y, z joints must be consecutive in qpos/qvel")
    qpos_of = slice(qpos_adr[0], qpos_adr[0] + 3)  # slices: cheaper than fancy indexing
    qvel_of = slice(qvel_adr[0], qvel_adr[0] + 3)

    dt = float(model.opt.timestep)
    max_steps = math.ceil((trajectory.duration + cfg.extra_time) / dt)
    t_rec = np.empty(max_steps + 1)
    q_rec = np.empty((max_steps + 1, 3))
    v_rec = np.empty((max_steps + 1, 3))
    u_rec = np.empty((max_steps + 1, 3))
    contacts: list[Contact] = []
    min_clearance = math.inf
    tol2 = cfg.goal_tolerance**2
    settle2 = cfg.settle_speed**2
    time_to_goal = math.nan

    world.reset_physics(waypoints[0])
    wall0 = time.perf_counter()
    n = 0
    # the reference depends on time only: sample it for every step at once
    ref_p, ref_v, ref_a = trajectory.sample_many(np.arange(max_steps + 1) * dt)
    for step in range(max_steps + 1):
        pos = data.qpos[qpos_of].copy()
        vel = data.qvel[qvel_of].copy()
        t = data.time
        force = controller.force_from_reference(ref_p[step], ref_v[step], ref_a[step], pos, vel)
        t_rec[n], q_rec[n], v_rec[n], u_rec[n] = t, pos, vel, force
        n += 1
        to_goal = pos - goal
        d2 = float(to_goal @ to_goal)
        if d2 <= tol2 and math.isnan(time_to_goal):
            time_to_goal = float(t)
        if step % cfg.clearance_every == 0 and obstacle_ids:
            min_clearance = min(min_clearance, world.clearance(pos))
        if t >= trajectory.duration and d2 <= tol2 and float(vel @ vel) <= settle2:
            break
        if step == max_steps:
            break
        data.ctrl[act] = force
        mujoco.mj_step(model, data)
        append_contacts(data, model, counts, contacts)
        if step % 50 == 0 and data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            if cfg.on_warning is OnWarning.RAISE:
                raise_on_warnings(data, "replay")
            break  # NaN accelerations: MuJoCo reset the state; nothing after is real
    wall = time.perf_counter() - wall0
    found = warnings_of(data)
    if found and cfg.on_warning is OnWarning.RAISE:
        raise MujocoWarning(f"MuJoCo warnings (replay): {found} at t={data.time:.4f} s")
    if obstacle_ids:
        min_clearance = min(min_clearance, world.clearance(q_rec[n - 1]))
    else:
        min_clearance = 10.0
    if contacts:
        # the clearance is sampled; a contact is a measured penetration, so use it
        min_clearance = min(min_clearance, -max(c.depth for c in contacts))
    qpos = q_rec[:n].copy()
    dev = polyline_distance(qpos, waypoints)
    final = qpos[-1] - goal
    return ReplayReport(
        t=t_rec[:n].copy(),
        qpos=qpos,
        qvel=v_rec[:n].copy(),
        ctrl=u_rec[:n].copy(),
        reference=ref_p[:n].copy(),
        planned=waypoints,
        reached_goal=bool(float(final @ final) <= tol2),
        time_to_goal=time_to_goal,
        rms_deviation=float(np.sqrt(np.mean(dev**2))),
        max_deviation=float(dev.max()),
        min_clearance=float(min_clearance),
        contacts=tuple(contacts),
        warnings=found,
        duration=trajectory.duration,
        wall_s=wall,
    )
