"""The 3-DOF arm reach task's rules (thesis experiment C), shared by every adapter.

The *Task* of dm_control's Physics / Task / Environment split for the arm: the step rule
(a joint increment, refused at the limits or on a contact), the reward (eq. 3.3, or
``progress``), the episode end and the observation vector; its settings are
:class:`~sim.arm.reach_config.ArmReachConfig`. :class:`sim.envs.arm_reach.ArmReachEnv`
(gymnasium; its class docstring is the spec) and :mod:`sim.suite` (dm_control) are thin
adapters over :class:`ArmReachTask`. Geometry is :class:`sim.arm.world.ArmWorld` (MuJoCo
kinematics and contacts); the joints move kinematically (``mode="kinematic"``) or through
the servos in MuJoCo dynamics (``mode="dynamic"``, :mod:`sim.arm.dynamics`).
"""

from __future__ import annotations

import math

import numpy as np

from sim.arm import sweep as arm_sweep
from sim.arm.lattice import lattice_for
from sim.arm.reach_config import (
    ARM_MOVES,
    BOX_EDGE,
    BOX_RADIUS,
    BOX_TOP,
    OFFSET_CLIP,
    ArmReachConfig,
    ArmStep,
)
from sim.arm.world import ArmConfig, ArmWorld
from sim.core.scene import Box


class ArmReachTask:
    """The arm task state: boxes, goal, joint angles ``q``; the step rule and reward.

    Args:
        config: the task parameters.

    Attributes:
        arm: the MuJoCo geometry (its ``model`` is the one the adapters show).
        q, ee, goal, goal_q, distance: joint angles (rad), end-effector and goal
            positions (m), the goal's joint angles, and ``|ee - goal|`` (m) now.
    """

    def __init__(self, config: ArmReachConfig) -> None:
        self.config = config
        self.arm = ArmWorld((), ArmConfig(obstacle_slots=config.n_boxes))
        m = self.arm.model
        self.limits = self.arm.joint_limits
        self.home = self.arm.home
        # the shoulder sits on the yaw axis; at q = 0 the arm points straight up
        s_z = float(m.body("upper_arm").pos[2])
        self.reach = float(self.arm.ee_position(np.zeros(3))[2]) - s_z
        self.shoulder_z = s_z
        self.progress_scale = config.delta * self.reach  # the ee moves at most about this
        self.q = self.home.copy()
        self.ee = self.arm.ee_position(self.q)
        self.goal = self.ee.copy()
        self.goal_q = self.q.copy()
        self.distance = 0.0
        self.steps = self.collisions = 0
        self.last_action = -1  # the previous action (-1: none yet this episode)
        self._box_obs: list[float] = []
        self._optimal: int | None = None
        self._lattice = None  # the layout's box-aware lattice, built on demand
        self.layout_uses = 0  # episodes the current boxes have served (0: none drawn yet)
        self.stepper = None  # dynamic mode: the servos execute every increment
        if config.mode == "dynamic":
            from sim.arm.dynamics import ArmServoStepper

            self.stepper = ArmServoStepper(self.arm, config.step_time)
        # the contact half of the step rule, per action, for the configuration in _refusals_q
        # (the bump sensor and the step that follows it ask the same question)
        self._refusals: dict[int, bool] = {}
        self._refusals_q = b""
        self._reach = arm_sweep.joint_reach(self.arm)
        self._max_bound = max(
            arm_sweep.displacement(self._reach, config.delta * m) for m in ARM_MOVES
        )
        self._clearance: float | None = None  # box clearance at _refusals_q (capped)
        self._pairs: list[tuple[int, int]] = []

    # -- observation --------------------------------------------------------------
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` float32 bounds of :meth:`observation`."""
        cfg, reach, s_z = self.config, self.reach, self.shoulder_z
        lo = [-reach, -reach, s_z - reach] * 2 + [0.0]
        hi = [reach, reach, s_z + reach] * 2 + [2 * reach]
        r_max, half = BOX_RADIUS[1], (BOX_EDGE[0] / 2, BOX_EDGE[1] / 2)
        for _ in range(cfg.n_boxes):
            lo += [-r_max, -r_max, half[0], half[0], half[0], half[0]]
            hi += [r_max, r_max, BOX_TOP, half[1], half[1], half[1]]
        if cfg.observe_joints:
            lo += self.limits[:, 0].tolist()
            hi += self.limits[:, 1].tolist()
        if cfg.observe_offset:
            lo += [-OFFSET_CLIP] * 3
            hi += [OFFSET_CLIP] * 3
        for flag in (cfg.observe_blocked, cfg.observe_last_move):
            lo += [0.0] * len(ARM_MOVES) * flag
            hi += [1.0] * len(ARM_MOVES) * flag
        return np.array(lo, dtype=np.float32), np.array(hi, dtype=np.float32)

    @property
    def sections(self) -> tuple[tuple[str, int], ...]:
        """``(name, size)`` of each consecutive part of :meth:`observation`."""
        out = [("goal", 3), ("end_effector", 3), ("distance", 1)]
        if self.config.n_boxes:
            out.append(("boxes", 6 * self.config.n_boxes))
        if self.config.observe_joints:
            out.append(("joints", 3))
        if self.config.observe_offset:
            out.append(("offset", 3))
        if self.config.observe_blocked:
            out.append(("blocked", len(ARM_MOVES)))
        if self.config.observe_last_move:
            out.append(("last_move", len(ARM_MOVES)))
        return tuple(out)

    def observation(self) -> np.ndarray:
        """The observation now, float32 (the table of ``ArmReachEnv``)."""
        joints = self.q if self.config.observe_joints else ()
        offset = ()
        if self.config.observe_offset:
            offset = np.clip((self.goal - self.ee) / self.progress_scale, -OFFSET_CLIP, OFFSET_CLIP)
        blocked = self.blocked() if self.config.observe_blocked else ()
        last = ()
        if self.config.observe_last_move:
            last = np.zeros(len(ARM_MOVES))
            if self.last_action >= 0:
                last[self.last_action] = 1.0
        return np.array(
            [*self.goal, *self.ee, self.distance, *self._box_obs, *joints, *offset, *blocked,
             *last],
            dtype=np.float32,
        )  # fmt: skip

    def blocked(self) -> np.ndarray:
        """``(8,)`` 1.0 for each action whose move the kinematic step rule would refuse now
        (out of the limits, into contact at ``q + delta * move`` or, with
        ``swept_clearance``, a motion not certified to keep it), else 0.0."""
        out = np.zeros(len(ARM_MOVES))
        for a, move in enumerate(ARM_MOVES):
            q = self.q + self.config.delta * move
            out[a] = not self.arm.within_limits(q) or self._refused_for_contact(a)
        return out

    def _refused_for_contact(self, action: int) -> bool:
        """The contact half of the kinematic step rule for ``action`` from ``q`` now: its end
        configuration in contact (``ArmWorld.collides_arm``) or, with
        ``config.swept_clearance`` set, its straight motion not certified to keep that
        clearance from the boxes (:func:`sim.arm.sweep.motion_free`). Cached per ``q``."""
        key = self.q.tobytes()
        if key != self._refusals_q:
            self._refusals, self._refusals_q, self._clearance = {}, key, None
        refused = self._refusals.get(action)
        if refused is None:
            q1 = self.q + self.config.delta * ARM_MOVES[action]
            refused = self.arm.collides_arm(q1)
            slack = self.config.swept_clearance
            if not refused and slack is not None and self._pairs:
                bound = arm_sweep.displacement(self._reach, q1 - self.q)
                if self._clearance is None:  # at q, once for every move from it
                    cap = self._max_bound + 2.0 * slack
                    self._clearance = self.arm.clearance_boxes(self.q, cap, self._pairs)
                # a clearance beyond this cap cannot change the answer
                c1 = self.arm.clearance_boxes(q1, bound + 2.0 * slack, self._pairs)
                c0 = self._clearance
                inside = c0 <= slack  # a scene's start may be: let it out, never deeper
                refused = (inside and not c1 > c0) or not arm_sweep.motion_free(
                    self.arm, self.q, q1, c0, c1, bound, pairs=self._pairs,
                    slack=0.0 if inside else slack,
                )  # fmt: skip
            self._refusals[action] = refused
        return refused

    # -- episode ------------------------------------------------------------------
    def _draw_boxes(self, rng: np.random.Generator) -> None:
        n, boxes = self.config.n_boxes, []
        for _ in range(100 * max(1, n)):
            if len(boxes) == n:
                break
            edge = rng.uniform(*BOX_EDGE, size=3)
            radius, angle = rng.uniform(*BOX_RADIUS), rng.uniform(-math.pi, math.pi)
            z = rng.uniform(edge[2] / 2, BOX_TOP)
            box = Box((radius * math.cos(angle), radius * math.sin(angle), z), tuple(edge))
            self.arm.set_boxes((*boxes, box))
            if self.arm.collides_arm(self.home):
                continue
            slack = self.config.swept_clearance
            if slack is not None and self.arm.clearance_boxes(self.home, slack + 0.01) <= slack:
                continue  # the swept rule would refuse every move from a start this close
            boxes.append(box)
        if len(boxes) < n:
            raise RuntimeError(f"could not place {n} boxes clear of the home pose")
        self.arm.set_boxes(boxes)
        self._box_obs = [v for b in boxes for v in (*b.center, *b.half_extents)]
        self._boxes_changed()

    def _boxes_changed(self) -> None:
        self._pairs = self.arm.box_pairs()
        self._refusals_q = b""

    def reset(self, rng: np.random.Generator, *, new_layout: bool = False) -> None:
        """New goal from ``rng`` and, among boxes, new boxes when the layout has served
        ``config.layout_episodes`` episodes (always when ``new_layout``); the arm back at
        ``home``."""
        cfg = self.config
        if cfg.n_boxes and (new_layout or not 0 < self.layout_uses < cfg.layout_episodes):
            self._draw_boxes(rng)
            self.layout_uses = 0
            self._lattice = None  # the box-aware lattice depends on the boxes only
        self.layout_uses += 1
        self.goal_q = self.arm.sample_configuration(rng)
        self.goal = self.arm.ee_position(self.goal_q)
        self.q = self.home.copy()
        self.ee = self.arm.ee_position(self.q)
        if self.stepper is not None:
            self.stepper.reset(self.q)
        self.distance = float(np.linalg.norm(self.ee - self.goal))
        self.steps, self.collisions, self.last_action = 0, 0, -1
        self._optimal = None

    def set_scene(self, boxes: tuple[Box, ...], target: np.ndarray) -> None:
        """Start an episode of a scene file (an arm-boxes scene) instead of a random one: these
        boxes (``config.n_boxes`` of them) and end-effector target, the arm at home."""
        if len(boxes) != self.config.n_boxes:
            raise ValueError(
                f"obstacles: the policy was trained with {self.config.n_boxes} boxes, "
                f"the scene has {len(boxes)}"
            )
        self.arm.set_boxes(boxes)
        self._box_obs = [v for b in boxes for v in (*b.center, *b.half_extents)]
        self._boxes_changed()
        self.layout_uses = 0  # the next random episode draws its own boxes
        self.goal = np.asarray(target, dtype=float).copy()
        self.goal_q = np.full(3, np.nan)  # not drawn: a scene names the target only
        self.q = self.home.copy()
        self.ee = self.arm.ee_position(self.q)
        if self.stepper is not None:
            self.stepper.reset(self.q)
        self.distance = float(np.linalg.norm(self.ee - self.goal))
        self.steps, self.collisions, self.last_action = 0, 0, -1
        self._optimal = None
        self._lattice = None

    def step(self, action: int) -> ArmStep:
        """Apply one joint increment (0..7) and score it: the whole rule of one env step."""
        if not 0 <= action < 8:
            raise ValueError(f"action: expected 0..7, got {action!r}")
        cfg = self.config
        q = self.q + cfg.delta * ARM_MOVES[action]
        out_of_limits = not self.arm.within_limits(q)
        if self.stepper is not None:  # dynamic: q is the command, ee where the physics is
            # with swept_clearance the kinematic rule vets the command first (nothing moves)
            vetted = (
                cfg.swept_clearance is not None
                and not out_of_limits
                and self._refused_for_contact(action)
            )
            collision = not out_of_limits and (vetted or self.stepper.move(q))
            if collision:
                if not vetted:
                    self.stepper.move(self.q)  # the increment is refused: command back
            elif not out_of_limits:
                self.q = q
            self.ee = self.stepper.ee
        else:
            collision = not out_of_limits and self._refused_for_contact(action)
        if self.stepper is None and not (out_of_limits or collision):
            self.q = q
            self.ee = self.arm.ee_position(q)
        self.collisions += collision
        self.steps += 1
        self.last_action = action
        previous, d = self.distance, float(np.linalg.norm(self.ee - self.goal))
        self.distance = d
        success = d < cfg.sigma
        reach = progress = refused = goal = 0.0
        if cfg.reward_mode == "thesis":
            reach = 1.0 if success else (-1.0 if d >= previous else 0.0)
        else:
            progress = (previous - d) / self.progress_scale - 0.01
            refused = -cfg.refused_penalty if (out_of_limits or collision) else 0.0
            goal = 10.0 if success else 0.0
        truncated = not success and self.steps >= cfg.max_steps
        return ArmStep(
            collision, out_of_limits, d, success, truncated, reach, progress, refused, goal
        )

    def lattice(self):
        """The episode's joint lattice (:class:`sim.arm.lattice.ArmLattice`, origin home):
        the shared obstacle-free one, or among boxes a box-aware one (swept moves certified
        free; built on first use per box layout, 4.5-7.6 s at delta 0.05 here with 3 boxes)."""
        if not self.config.n_boxes:
            return lattice_for(self.arm, self.config.delta)
        if self._lattice is None:
            from sim.arm.lattice import ArmLattice

            self._lattice = ArmLattice(self.arm, self.config.delta)
        return self._lattice

    def optimal_steps(self) -> int | None:
        """Fewest moves from home to within sigma of the goal on the joint lattice
        (:meth:`lattice`; -1 if none). Computed on demand, once per episode (~10 ms
        without boxes; among boxes the box-aware lattice is built first)."""
        if self._optimal is None:
            self._optimal = self.lattice().steps_to_goal(self.home, self.goal, self.config.sigma)
        return self._optimal
