"""Execute an arm joint path in MuJoCo dynamics and report what really happened.

:func:`replay_arm` puts the arm at rest on the first joint waypoint, time-parametrises
the joint path (:class:`sim.uav.control.Trajectory`: rest-to-rest trapezoid per straight
joint segment, ``|dq/dt| <= max_joint_speed`` and ``|d2q/dt2| <= max_joint_accel``
as Euclidean norms over the joints, so every single joint obeys them too) and tracks
it with the model's own position servos (``models/arm3``: kp 100, critical damping at
qpos0, gravity feed-forward through ``actuatorgravcomp``, joint actuation capped by
``actuatorfrcrange``), gravity on, ``mj_step``. The command to each servo is
``q_ref + (kv / kp) dq_ref``: a position servo ``kp (u - q) - kv dq`` then applies
``kp (q_ref - q) + kv (dq_ref - dq)``, a PD law on the reference instead of one that
lags the moving reference by ``kv dq_ref / kp``. Contacts are real: a box pushes back,
nothing is refused.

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
import time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from sim.arm.scene import ArmScene, check_joints
from sim.arm.world import ARM_JOINTS, EE_SITE, ArmWorld
from sim.core.mjutil import MujocoWarning, raise_on_warnings, warnings_of
from sim.core.scene import SceneError
from sim.flight.loop import Contact, OnWarning, ReplayError, append_contacts, polyline_distance
from sim.uav.control import Trajectory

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
class ArmReplayReport:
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

    @property
    def collided(self) -> bool:
        return len(self.contacts) > 0

    @property
    def sim_time(self) -> float:
        return float(self.t[-1])

    @property
    def realtime_factor(self) -> float:
        return self.sim_time / self.wall_s if self.wall_s > 0 else math.inf

    def summary(self) -> dict[str, Any]:
        """The scalar figures, JSON-ready; the UAV report's keys plus the arm's."""
        ttg = self.time_to_goal
        return {
            "robot": "arm3",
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
    model = arm.model
    data = mujoco.MjData(model)
    trajectory = Trajectory.through(q_path, cfg.max_joint_speed, cfg.max_joint_accel)
    act = np.array([model.actuator(n).id for n in ARM_JOINTS])
    qadr = np.array([model.joint(n).qposadr[0] for n in ARM_JOINTS])
    dadr = np.array([model.joint(n).dofadr[0] for n in ARM_JOINTS])
    kp = model.actuator_gainprm[act, 0]
    kv = -model.actuator_biasprm[act, 2]
    lead = kv / kp if cfg.velocity_feedforward else np.zeros(3)
    low, high = model.actuator_ctrlrange[act, 0], model.actuator_ctrlrange[act, 1]
    frc_limit = np.where(
        model.jnt_actfrclimited[[model.joint(n).id for n in ARM_JOINTS]] == 1,
        model.jnt_actfrcrange[[model.joint(n).id for n in ARM_JOINTS], 1],
        np.inf,
    )
    site = model.site(EE_SITE).id
    is_arm = np.zeros(model.ngeom, dtype=bool)
    is_arm[arm.arm_geoms] = True
    target = np.asarray(scene.target, dtype=float)
    sigma2 = scene.sigma**2
    settle2 = cfg.settle_speed**2

    dt = float(model.opt.timestep)
    max_steps = math.ceil((trajectory.duration + cfg.extra_time) / dt)
    ref_p, ref_v, _ = trajectory.sample_many(np.arange(max_steps + 1) * dt)
    commands = np.clip(ref_p + lead * ref_v, low, high)
    t_rec = np.empty(max_steps + 1)
    q_rec = np.empty((max_steps + 1, 3))
    v_rec = np.empty((max_steps + 1, 3))
    f_rec = np.empty((max_steps + 1, 3))
    ee_rec = np.empty((max_steps + 1, 3))
    contacts: list[Contact] = []
    min_clearance = math.inf
    time_to_goal = math.nan

    data.qpos[qadr] = q_path[0]
    data.ctrl[act] = commands[0]
    mujoco.mj_forward(model, data)
    wall0 = time.perf_counter()
    n = 0
    for step in range(max_steps + 1):
        q = data.qpos[qadr]
        v = data.qvel[dadr]
        ee = data.site_xpos[site]
        t_rec[n], q_rec[n], v_rec[n], ee_rec[n] = data.time, q, v, ee
        f_rec[n] = data.qfrc_actuator[dadr]
        n += 1
        to_goal = ee - target
        d2 = float(to_goal @ to_goal)
        if d2 <= sigma2 and math.isnan(time_to_goal):
            time_to_goal = float(data.time)
        if step % cfg.clearance_every == 0:
            min_clearance = min(min_clearance, arm.clearance_arm(q_rec[n - 1]))
        if data.time >= trajectory.duration and d2 <= sigma2 and float(v @ v) <= settle2:
            break
        if step == max_steps:
            break
        data.ctrl[act] = commands[step]
        mujoco.mj_step(model, data)
        append_contacts(data, model, lambda g1, g2: bool(is_arm[g1] or is_arm[g2]), contacts)
        if step % 50 == 0 and data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            if cfg.on_warning is OnWarning.RAISE:
                raise_on_warnings(data, "arm replay")
            break
    wall = time.perf_counter() - wall0
    found = warnings_of(data)
    if found and cfg.on_warning is OnWarning.RAISE:
        raise MujocoWarning(f"MuJoCo warnings (arm replay): {found} at t={data.time:.4f} s")
    min_clearance = min(min_clearance, arm.clearance_arm(q_rec[n - 1]))
    if contacts:
        min_clearance = min(min_clearance, -max(c.depth for c in contacts))
    qpos, ee = q_rec[:n].copy(), ee_rec[:n].copy()
    err = np.linalg.norm(qpos - ref_p[:n], axis=1)
    planned_ee = ee_polyline(arm, trajectory.waypoints)
    dev = polyline_distance(ee, planned_ee)
    final = ee[-1] - target
    qfrc = f_rec[:n].copy()
    at_limit = np.any(np.abs(qfrc) >= frc_limit - 1e-9, axis=1)
    return ArmReplayReport(
        t=t_rec[:n].copy(),
        qpos=qpos,
        qvel=v_rec[:n].copy(),
        ctrl=commands[:n].copy(),
        qfrc=qfrc,
        reference=ref_p[:n].copy(),
        ee=ee,
        planned=q_path,
        planned_ee=planned_ee,
        reached_goal=bool(
            float(final @ final) <= sigma2 and float(v_rec[n - 1] @ v_rec[n - 1]) <= settle2
        ),
        time_to_goal=time_to_goal,
        tracking_rms=float(np.sqrt(np.mean(err**2))),
        tracking_max=float(err.max()),
        rms_deviation=float(np.sqrt(np.mean(dev**2))),
        max_deviation=float(dev.max()),
        min_clearance=float(min_clearance),
        contacts=tuple(contacts),
        force_limited_fraction=float(at_limit.mean()),
        warnings=found,
        duration=trajectory.duration,
        wall_s=wall,
    )
