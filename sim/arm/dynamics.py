"""One joint increment at a time through the arm's servos: the arm envs' ``mode="dynamic"``.

:class:`ArmServoStepper` keeps a MuJoCo state of the arm (its own ``MjData`` on the
task's model, gravity on) and executes each commanded joint increment as
:func:`sim.arm.replay.replay_arm` executes a path, through the same
:class:`sim.arm.servo.ArmTracker`: a rest-to-rest trapezoid from the previous command
to the new one within the joint speed/acceleration limits, tracked by the position
servos with the velocity lead, ``mj_step`` for a fixed ``step_time``
per increment (long enough for the reference to arrive). Any contact of an arm geom
deeper than ``CONTACT_TOLERANCE`` during the increment is a collision; the arm is not
teleported back, it stays where the physics left it.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sim.arm.servo import ArmTracker
from sim.arm.world import ARM_JOINTS, EE_SITE, ArmWorld
from sim.core.mjutil import raise_on_warnings
from sim.core.probes import CONTACT_TOLERANCE


class ArmServoStepper:
    """The arm's physical state, advanced one commanded increment at a time.

    Args:
        arm: the geometry (its model holds the boxes; :meth:`ArmWorld.set_boxes` edits
            it in place, so the stepper sees new boxes without a rebuild).
        step_time: simulated seconds per increment (s).
        max_joint_speed, max_joint_accel: limits of each increment's reference
            (rad/s, rad/s^2, Euclidean over the joints).
    """

    def __init__(
        self,
        arm: ArmWorld,
        step_time: float = 0.3,
        max_joint_speed: float = 1.0,
        max_joint_accel: float = 4.0,
    ) -> None:
        if not step_time > 0:
            raise ValueError(f"step_time: must be > 0, got {step_time}")
        self.arm, self.step_time = arm, float(step_time)
        m = arm.model
        self.model, self.data = m, mujoco.MjData(m)
        self.tracker = ArmTracker(m, float(max_joint_speed), float(max_joint_accel))
        self._act = self.tracker.actuator_ids
        self._qadr = np.array([m.joint(n).qposadr[0] for n in ARM_JOINTS])
        self._site = m.site(EE_SITE).id
        self._is_arm = np.zeros(m.ngeom, dtype=bool)
        self._is_arm[arm.arm_geoms] = True
        self.command = np.zeros(3)

    def reset(self, q: np.ndarray) -> None:
        """The arm at rest at ``q`` (rad), the servos holding it there."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self._qadr] = q
        d.ctrl[self._act] = q
        self.command = np.asarray(q, dtype=float).copy()
        mujoco.mj_forward(self.model, d)

    @property
    def q(self) -> np.ndarray:
        """``(3,)`` joint angles (rad) now."""
        return self.data.qpos[self._qadr].copy()

    @property
    def ee(self) -> np.ndarray:
        """``(3,)`` end-effector position (m) now."""
        return self.data.site_xpos[self._site].copy()

    def move(self, q_target: np.ndarray) -> bool:
        """Execute the increment from the last command to ``q_target`` (rad); True on contact."""
        m, d = self.model, self.data
        traj = self.tracker.trajectory(np.array([self.command, q_target]))
        dt = float(m.opt.timestep)
        n = math.ceil(self.step_time / dt)
        t = d.time + 0.0
        _, commands = self.tracker.commands(traj, np.arange(n) * dt)
        contact = False
        for k in range(n):
            d.ctrl[self._act] = commands[k]
            mujoco.mj_step(m, d)
            for i in range(d.ncon):
                c = d.contact[i]
                if c.dist < -CONTACT_TOLERANCE and (
                    self._is_arm[c.geom[0]] or self._is_arm[c.geom[1]]
                ):
                    contact = True
                    break
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise_on_warnings(d, f"arm step at t={t:.3f} s")
        self.command = np.asarray(q_target, dtype=float).copy()
        return contact
