"""The arm's one servo command law: what its position servos are told along a joint path.

``models/arm3``'s actuators are position servos, ``kp (u - q) - kv dq``, with gravity
feed-forward (``actuatorgravcomp``). :class:`ArmTracker` time-parametrises joint
waypoints (:class:`sim.uav.control.Trajectory`: a rest-to-rest trapezoid per straight
joint segment, ``|dq/dt| <= max_joint_speed`` and ``|d2q/dt2| <= max_joint_accel`` as
Euclidean norms over the joints, so every single joint obeys them too) and commands
``u = q_ref + (kv / kp) dq_ref``, clipped to the ctrlrange. The servo then applies
``kp (q_ref - q) + kv (dq_ref - dq)``: a PD law on the reference, instead of one that
lags the moving reference by ``kv dq_ref / kp``. Path execution
(:func:`sim.arm.replay.replay_arm`) and the envs' increments
(:class:`sim.arm.dynamics.ArmServoStepper`) both command the arm through it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.arm.world import ARM_JOINTS
from sim.uav.control import Trajectory


class ArmTracker:
    """Joint-space reference and servo commands for the position-servo arm.

    Args:
        model: a model holding the arm's position actuators.
        max_joint_speed: bound on the reference's joint speed (rad/s, Euclidean).
        max_joint_accel: bound on its joint acceleration (rad/s^2, Euclidean).
        velocity_feedforward: command ``q_ref + (kv/kp) dq_ref`` (True) or ``q_ref``.
        actuators: actuator names, in joint-waypoint order; default the arm3 servos.

    Raises:
        ValueError: a limit is not > 0.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        max_joint_speed: float = 1.0,
        max_joint_accel: float = 4.0,
        *,
        velocity_feedforward: bool = True,
        actuators: tuple[str, ...] = ARM_JOINTS,
    ) -> None:
        limits = {"max_joint_speed": max_joint_speed, "max_joint_accel": max_joint_accel}
        for name, value in limits.items():
            if not value > 0:
                raise ValueError(f"ArmTracker.{name}: must be > 0, got {value}")
        self.max_joint_speed, self.max_joint_accel = max_joint_speed, max_joint_accel
        act = np.array([model.actuator(n).id for n in actuators])
        self.actuator_ids = act
        kp = model.actuator_gainprm[act, 0]
        kv = -model.actuator_biasprm[act, 2]
        self.lead = kv / kp if velocity_feedforward else np.zeros(len(act))
        self.low, self.high = model.actuator_ctrlrange[act, 0], model.actuator_ctrlrange[act, 1]

    def trajectory(self, q_waypoints: np.ndarray) -> Trajectory:
        """The reference through joint waypoints ``(N, 3)`` (rad) within the limits."""
        return Trajectory.through(q_waypoints, self.max_joint_speed, self.max_joint_accel)

    def commands(self, trajectory: Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference joint angles and the servo commands at each of ``t`` ``(T,)`` (s):
        two ``(T, 3)`` arrays (rad)."""
        q_ref, dq_ref, _ = trajectory.sample_many(t)
        return q_ref, np.clip(q_ref + self.lead * dq_ref, self.low, self.high)
