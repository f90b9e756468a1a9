"""Execute an arm joint path in MuJoCo dynamics and report what really happened.

:func:`replay_arm` puts the arm at rest on the first joint waypoint and flies the
:class:`ArmServos` vehicle through the one flight loop (:func:`sim.flight.loop.fly`):
the joint path is time-parametrised and commanded to the model's own position servos
by :class:`sim.arm.servo.ArmTracker` (``models/arm3``: kp 100, critical damping at
qpos0, gravity feed-forward through ``actuatorgravcomp``, joint actuation capped by
``actuatorfrcrange``; the command leads the reference by ``(kv / kp) dq_ref``), gravity
on, ``mj_step``. Contacts are real: a box pushes back, nothing is refused.

The report (:class:`ArmReplayReport`) has the UAV report's fields where they mean
the same (reached_goal, time_to_goal, rms/max_deviation of the end-effector from the
planned end-effector polyline, min_clearance from ``mj_geomDistance``, contacts,
warnings, duration, wall_s) and the arm's own: joint tracking RMS and max (rad), the
fraction of physics steps at which any joint's actuation sits at its force limit.
Everything is deterministic: same scene, path and config, same bytes.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from sim.arm.scene import ArmScene, check_joints
from sim.arm.servo import ArmTracker
from sim.arm.world import ARM_JOINTS, EE_SITE, ArmWorld
from sim.core.scene import SceneError
from sim.flight.loop import (
    Contact,
    FlightFigures,
    OnWarning,
    ReplayError,
    flight_summary,
    fly,
    polyline_distance,
)

EE_POLYLINE_STEP = 0.01  #: rad, joint spacing at which a planned joint segment is drawn in ee space


@dataclass(frozen=True)
class ArmReplayConfig:
    """Settings of one arm execution.

    Attributes:
        max_joint_speed: bound on the reference's joint speed (rad/s, Euclidean).
        max_joint_accel: bound on its joint acceleration (rad/s^2, Euclidean).
        velocity_feedforward: command ``q_ref + (kv/kp) dq_ref`` (True) or ``q_ref``.
        settle_speed: the run ends once the reference has arrived, the end-effector
            is within sigma and every joint is slower than this (rad/s).
        extra_time: time (s) allowed after the reference arrives.
        start_tolerance: the first waypoint must be this close to ``start_q`` (rad).
        clearance_every: compute the clearance every this many physics steps.
        on_warning: raise on a MuJoCo warning, or record it.
    """

    max_joint_speed: float = 1.0
    max_joint_accel: float = 4.0
    velocity_feedforward: bool = True
    settle_speed: float = 0.05
    extra_time: float = 2.0
    start_tolerance: float = 1e-6
    clearance_every: int = 5
    on_warning: OnWarning = OnWarning.RAISE

    def __post_init__(self) -> None:
        for name in ("max_joint_speed", "max_joint_accel", "settle_speed"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ArmReplayConfig.{name}: must be > 0, got {getattr(self, name)}")
        if self.extra_time < 0 or self.clearance_every < 1:
            raise ValueError("ArmReplayConfig: extra_time >= 0 and clearance_every >= 1")


@dataclass(frozen=True)
class ArmReplayReport(FlightFigures):
    """What happened when a joint path was executed.

    Attributes:
        t: ``(T,)`` time (s) of each physics step (0 first).
        qpos, qvel: ``(T, 3)`` joint angles (rad) and speeds (rad/s).
        ctrl: ``(T, 3)`` servo commands (rad) applied from that time on.
        qfrc: ``(T, 3)`` joint actuation (N m, servo + gravity feed-forward).
        reference: ``(T, 3)`` reference joint angles (rad).
        ee: ``(T, 3)`` end-effector positions (m).
        planned: ``(K, 3)`` the planned joint waypoints (rad).
        planned_ee: ``(M, 3)`` the planned end-effector polyline (m).
        reached_goal: ended with the end-effector within sigma of the target, settled.
        time_to_goal: first time (s) within sigma (nan if never).
        tracking_rms, tracking_max: ``|q - q_ref|`` (rad) over the run.
        rms_deviation, max_deviation: end-effector distance (m) from ``planned_ee``.
        min_clearance: smallest signed distance (m) of the arm to anything it can hit.
        contacts: every contact of an arm geom deeper than ``CONTACT_TOLERANCE``.
        force_limited_fraction: fraction of steps with a joint at its actuation limit.
        warnings: MuJoCo warning counters that fired.
        duration: planned duration (s) of the reference.
        wall_s: wall-clock time (s) of the simulation loop.
    """

    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    qfrc: np.ndarray
    reference: np.ndarray
    ee: np.ndarray
    planned: np.ndarray
    planned_ee: np.ndarray
    reached_goal: bool
    time_to_goal: float
    tracking_rms: float
    tracking_max: float
    rms_deviation: float
    max_deviation: float
    min_clearance: float
    contacts: tuple[Contact, ...]
    force_limited_fraction: float
    warnings: dict[str, int]
    duration: float
    wall_s: float

    def summary(self) -> dict[str, Any]:
        """The scalar figures, JSON-ready; the UAV report's keys plus the arm's."""
        return {
            "robot": "arm3",
            **flight_summary(self),
            "tracking_rms": self.tracking_rms,
            "tracking_max": self.tracking_max,
            "force_limited_fraction": self.force_limited_fraction,
        }

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.summary(),
            "contacts": [c.to_dict() for c in self.contacts],
            "planned": self.planned.tolist(),
            "planned_ee": self.planned_ee.tolist(),
            "trajectory": {
                "t": self.t.tolist(),
                "qpos": self.qpos.tolist(),
                "qvel": self.qvel.tolist(),
                "ctrl": self.ctrl.tolist(),
                "ee": self.ee.tolist(),
            },
        }


def ee_polyline(arm: ArmWorld, q_path: np.ndarray, step: float = EE_POLYLINE_STEP) -> np.ndarray:
    """The end-effector curve ``(M, 3)`` (m) of the straight joint segments of ``q_path`` (rad).

    A straight joint segment is a curve in space; each is drawn every ``step`` rad.
    """
    q_path = np.asarray(q_path, dtype=float)
    points = [arm.ee_position(q_path[0])]
    for a, b in itertools.pairwise(q_path):
        n = max(1, math.ceil(float(np.abs(b - a).max()) / step))
        for s in np.arange(1, n + 1) / n:
            points.append(arm.ee_position(a + s * (b - a)))
    return np.array(points)


def as_joint_path(path: Any, arm: ArmWorld, where: str = "path") -> np.ndarray:
    """``path`` as a finite ``(N, 3)`` joint array (rad) inside the limits, or ReplayError."""
    q = np.asarray(path, dtype=float) if not isinstance(path, np.ndarray) else path.astype(float)
    if q.ndim != 2 or q.shape[1] != 3 or len(q) == 0 or not np.isfinite(q).all():
        raise ReplayError(
            f"{where}: expected a finite (N, 3) joint path (rad), got shape {q.shape}"
        )
    for i, row in enumerate(q):
        try:
            check_joints(arm, row, f"{where}[{i}]")
        except SceneError as exc:
            raise ReplayError(str(exc)) from None
    return q


class ArmServos:
    """The arm's position servos as a :class:`sim.flight.loop.FlightVehicle`.

    Executes the joint path ``q_path`` ``(N, 3)`` (rad) of ``scene`` on ``arm``'s model
    (a fresh ``MjData``) with :class:`sim.arm.servo.ArmTracker`'s commands. The goal
    point is the end-effector, the goal tolerance the scene's sigma (m), the settle
    speed a joint speed (rad/s); the clearance is the whole arm's to anything it can
    hit (boxes, floor, its own base), so there is always one to measure. Its records are
    joint angles and speeds, joint actuation (N m) and end-effector positions (m).
    """

    name = "arm replay"
    measures_clearance = True

    def __init__(
        self, scene: ArmScene, arm: ArmWorld, q_path: np.ndarray, cfg: ArmReplayConfig
    ) -> None:
        model = arm.model
        self.arm, self.model, self.data, self.q_path = arm, model, mujoco.MjData(model), q_path
        self.tracker = ArmTracker(
            model,
            cfg.max_joint_speed,
            cfg.max_joint_accel,
            velocity_feedforward=cfg.velocity_feedforward,
        )
        self.trajectory = self.tracker.trajectory(q_path)
        self.duration = self.trajectory.duration
        self.actuators = self.tracker.actuator_ids
        self.qadr = np.array([model.joint(n).qposadr[0] for n in ARM_JOINTS])
        self.dadr = np.array([model.joint(n).dofadr[0] for n in ARM_JOINTS])
        joints = [model.joint(n).id for n in ARM_JOINTS]
        self.frc_limit = np.where(
            model.jnt_actfrclimited[joints] == 1, model.jnt_actfrcrange[joints, 1], np.inf
        )
        self.site = model.site(EE_SITE).id
        self.is_arm = np.zeros(model.ngeom, dtype=bool)
        self.is_arm[arm.arm_geoms] = True
        self.target = np.asarray(scene.target, dtype=float)
        self.goal_tolerance = scene.sigma

    def reset(self, steps: int) -> None:
        model, data = self.model, self.data
        dt = float(model.opt.timestep)
        self.reference, self.ctrl = self.tracker.commands(self.trajectory, np.arange(steps) * dt)
        self.q, self.v, self.qfrc, self.ee = (np.empty((steps, 3)) for _ in range(4))
        data.qpos[self.qadr] = self.q_path[0]
        data.ctrl[self.actuators] = self.ctrl[0]
        mujoco.mj_forward(model, data)

    def observe(self, step: int) -> tuple[np.ndarray, float]:
        data = self.data
        self.q[step] = data.qpos[self.qadr]
        self.v[step] = data.qvel[self.dadr]
        self.ee[step] = data.site_xpos[self.site]
        self.qfrc[step] = data.qfrc_actuator[self.dadr]
        to_goal = self.ee[step] - self.target
        return self.ctrl[step], float(to_goal @ to_goal)

    def speed2(self, step: int) -> float:
        v = self.v[step]
        return float(v @ v)

    def clearance(self, step: int) -> float:
        return self.arm.clearance_arm(self.q[step])

    def counts(self, g1: int, g2: int) -> bool:  # any arm geom against anything
        return bool(self.is_arm[g1] or self.is_arm[g2])

    def after_step(self) -> None:
        pass


def replay_arm(
    scene: ArmScene,
    path: np.ndarray,
    cfg: ArmReplayConfig = ArmReplayConfig(),
    *,
    arm: ArmWorld | None = None,
) -> ArmReplayReport:
    """Execute the joint path ``(N, 3)`` (rad) in ``scene`` with MuJoCo dynamics.

    Raises:
        ReplayError: malformed path, a joint outside its limit, or the first waypoint
            not at ``scene.start_q``.
        MujocoWarning: a MuJoCo warning fired and ``cfg.on_warning`` is RAISE.
    """
    if arm is None:
        arm = scene.world()
    elif arm.boxes != scene.boxes:
        arm.set_boxes(scene.boxes)
    q_path = as_joint_path(path, arm)
    gap = float(np.linalg.norm(q_path[0] - np.asarray(scene.start_q)))
    if gap > cfg.start_tolerance:
        raise ReplayError(
            f"path: first waypoint {q_path[0].tolist()} is {gap:.3g} rad from the scene's "
            f"start_q {list(scene.start_q)}"
        )
    servos = ArmServos(scene, arm, q_path, cfg)
    log = fly(
        servos,
        settle_speed=cfg.settle_speed,
        extra_time=cfg.extra_time,
        clearance_every=cfg.clearance_every,
        on_warning=cfg.on_warning,
    )
    n = log.steps
    qpos, qvel, ee = servos.q[:n].copy(), servos.v[:n].copy(), servos.ee[:n].copy()
    err = np.linalg.norm(qpos - servos.reference[:n], axis=1)
    planned_ee = ee_polyline(arm, servos.trajectory.waypoints)
    dev = polyline_distance(ee, planned_ee)
    final = ee[-1] - servos.target
    qfrc = servos.qfrc[:n].copy()
    at_limit = np.any(np.abs(qfrc) >= servos.frc_limit - 1e-9, axis=1)
    settled = float(qvel[-1] @ qvel[-1]) <= cfg.settle_speed**2
    return ArmReplayReport(
        t=log.t,
        qpos=qpos,
        qvel=qvel,
        ctrl=servos.ctrl[:n].copy(),
        qfrc=qfrc,
        reference=servos.reference[:n].copy(),
        ee=ee,
        planned=q_path,
        planned_ee=planned_ee,
        reached_goal=bool(float(final @ final) <= scene.sigma**2 and settled),
        time_to_goal=log.time_to_goal,
        tracking_rms=float(np.sqrt(np.mean(err**2))),
        tracking_max=float(err.max()),
        rms_deviation=float(np.sqrt(np.mean(dev**2))),
        max_deviation=float(dev.max()),
        min_clearance=log.min_clearance,
        contacts=log.contacts,
        force_limited_fraction=float(at_limit.mean()),
        warnings=log.warnings,
        duration=servos.duration,
        wall_s=log.wall_s,
    )
