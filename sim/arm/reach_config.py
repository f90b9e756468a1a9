"""The arm reach task's settings and its step record (thesis experiment C).

:class:`ArmReachConfig` is every parameter of :class:`sim.arm.task.ArmReachTask` (and so
of ``mjpath/ArmReach-v0`` and its dm_control twin), validated on construction;
:class:`ArmStep` is what one action did, its reward terms summing to the reward. The
box-layout ranges here are shared with the arm's random scenes (:mod:`sim.arm.scene`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sim.arm.lattice import MOVES

ARM_MOVES = MOVES.astype(np.float64)  # (8, 3): action -> joint change in units of delta
BOX_EDGE = (0.05, 0.15)  # m, range of each box edge
BOX_RADIUS = (0.15, 0.5)  # m, horizontal distance of a box centre from the base axis
BOX_TOP = 0.6  # m, highest box centre
OFFSET_CLIP = 4.0  # observe_offset: steps of the largest end-effector move
REWARD_MODES = ("thesis", "progress")
STEP_MODES = ("kinematic", "dynamic")


@dataclass(frozen=True)
class ArmReachConfig:
    """Every parameter of the arm reach task (angles rad, lengths m).

    Attributes:
        delta: joint increment of one action (table 3.5 T3: 0.05; T1/T2: 0.01).
        sigma: success tolerance on the end-effector distance (thesis: none; 0.05).
        max_steps: actions per episode before truncation.
        n_boxes: random boxes among which the arm reaches (0: ArmReach-v0).
        observe_joints: append the joint angles to the observation.
        observe_offset: append the clipped goal offset in units of one step.
        reward_mode: ``thesis`` (eq. 3.3) or ``progress``.
        mode: ``kinematic`` (place the arm at the new configuration if it is free) or
            ``dynamic`` (the servos execute the increment in MuJoCo dynamics for
            ``step_time`` s, :class:`sim.arm.dynamics.ArmServoStepper`; any contact is
            a collision, the command then returns to the previous configuration).
        step_time: ``dynamic``: simulated seconds per increment.
        observe_blocked: append, per action, 1 when its move would be refused (out of
            the limits or into contact; the kinematic check at the commanded angles).
        layout_episodes: among boxes, episodes one box layout serves (new goals in
            between); a seeded reset always draws new boxes. 1: new boxes every episode.
        swept_clearance: None (default): a move is checked at its end configuration
            only. A number ``s`` (m, >= 0): a move is also refused unless its whole
            straight joint motion is certified to keep ``s`` from every box
            (:func:`sim.arm.sweep.motion_free`: MuJoCo clearances at the ends and at
            halving midpoints against the displacement bound), so an accepted move
            cannot graze a box between configurations, and ``s`` leaves room for the
            servos' tracking error in ``dynamic`` mode. The bump sensor uses the same rule.
            From a configuration already within ``s`` (a scene file's start; random
            layouts keep their boxes farther than ``s`` from home) a move is accepted
            when its motion is certified contact-free and it ends farther from the boxes.
        observe_last_move: append the previous action one-hot (8 entries; zeros at the
            start), whether its move was accepted or refused. A memoryless greedy policy
            can 2-cycle (a move, then its reverse); with the last move in view it can tell
            the two visits apart.
        refused_penalty: ``progress`` reward: what a refused move costs (>= 0; 1). With the
            geodesic potential of :mod:`learning.dqn.shaping` a step one lattice move farther
            from the goal pays -1 too, so at 1 a refusal is no worse than stepping away.
    """

    delta: float = 0.05
    sigma: float = 0.05
    max_steps: int = 300
    n_boxes: int = 0
    observe_joints: bool = False
    observe_offset: bool = False
    reward_mode: str = "thesis"
    mode: str = "kinematic"
    step_time: float = 0.3
    observe_blocked: bool = False
    layout_episodes: int = 1
    swept_clearance: float | None = None
    observe_last_move: bool = False
    refused_penalty: float = 1.0

    def __post_init__(self) -> None:
        if self.mode not in STEP_MODES:
            raise ValueError(f"mode: expected 'kinematic' or 'dynamic', got {self.mode!r}")
        if not self.step_time > 0:
            raise ValueError(f"step_time: must be > 0, got {self.step_time}")
        if not self.delta > 0 or not self.sigma > 0:
            raise ValueError(
                f"delta and sigma must be > 0, got delta={self.delta}, sigma={self.sigma}"
            )
        if self.layout_episodes < 1:
            raise ValueError(f"layout_episodes: must be >= 1, got {self.layout_episodes}")
        if self.swept_clearance is not None and not self.swept_clearance >= 0:
            raise ValueError(f"swept_clearance: must be >= 0 m or None, got {self.swept_clearance}")
        if not self.refused_penalty >= 0:
            raise ValueError(f"refused_penalty: must be >= 0, got {self.refused_penalty}")
        if self.max_steps < 1 or self.n_boxes < 0:
            raise ValueError(
                f"max_steps >= 1 and n_boxes >= 0, got {self.max_steps}, {self.n_boxes}"
            )
        if self.reward_mode not in REWARD_MODES:
            raise ValueError(
                f"reward_mode: expected 'thesis' or 'progress', got {self.reward_mode!r}"
            )
        object.__setattr__(self, "observe_joints", bool(self.observe_joints))
        object.__setattr__(self, "observe_offset", bool(self.observe_offset))
        object.__setattr__(self, "observe_blocked", bool(self.observe_blocked))
        object.__setattr__(self, "observe_last_move", bool(self.observe_last_move))


class ArmStep(NamedTuple):
    """What one action did: the outcome of :meth:`ArmReachTask.step`.

    ``reach``, ``progress``, ``refused`` and ``goal`` are the reward terms; they sum
    to ``reward``.
    """

    collision: bool
    out_of_limits: bool
    distance: float
    success: bool
    truncated: bool
    reach: float
    progress: float
    refused: float
    goal: float

    @property
    def reward(self) -> float:
        return self.reach + self.progress + self.refused + self.goal
