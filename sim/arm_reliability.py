"""Physics figures of a batch of arm joint paths: the arm's twin of :mod:`sim.reliability`.

:func:`evaluate_arm_paths` executes each ``(ArmScene, joint path)`` with
:func:`sim.arm_replay.replay_arm` on one reused :class:`sim.arm.ArmWorld` and returns
the same :class:`sim.reliability.PhysicsReliability` the UAV's batches give, so
``mjpath evaluate --mode dynamic`` reports ``physics_found_path_rate`` and
``physics_collision_rate`` with one meaning for both robots: found = reached the
target (within sigma, settled) without a contact or a MuJoCo warning.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from sim.arm import ArmConfig, ArmWorld
from sim.arm_replay import ArmReplayConfig, replay_arm
from sim.arm_scene import ArmScene
from sim.reliability import PhysicsReliability
from sim.replay import OnWarning

_DEFAULT = ArmReplayConfig()


def evaluate_arm_paths(
    trials: Iterable[tuple[ArmScene, np.ndarray | None]],
    cfg: ArmReplayConfig = _DEFAULT,
    *,
    arm: ArmWorld | None = None,
) -> PhysicsReliability:
    """Execute each ``(scene, path)``; ``path`` None or empty means no path was found.

    MuJoCo warnings are recorded per trial, never raised.
    """
    cfg = ArmReplayConfig(**{**cfg.__dict__, "on_warning": OnWarning.RECORD})
    summaries: list[dict[str, Any] | None] = []
    found = collided = reached = 0
    devs, clears = [], []
    for scene, path in trials:
        if path is None or len(path) == 0:
            summaries.append(None)
            continue
        if arm is None or arm.capacity < len(scene.boxes):
            arm = ArmWorld(scene.boxes, ArmConfig(obstacle_slots=max(8, len(scene.boxes))))
        report = replay_arm(scene, path, cfg, arm=arm)
        summaries.append(report.summary())
        reached += report.reached_goal
        collided += report.collided
        found += report.reached_goal and not report.collided and not report.warnings
        devs.append(report.rms_deviation)
        clears.append(report.min_clearance)
    n = len(summaries)
    if n == 0:
        raise ValueError("evaluate_arm_paths: no trials given")
    return PhysicsReliability(
        n_trials=n,
        physics_found_path_rate=found / n,
        physics_collision_rate=collided / n,
        reached_goal_rate=reached / n,
        mean_rms_deviation=float(np.mean(devs)) if devs else math.nan,
        mean_min_clearance=float(np.mean(clears)) if clears else math.nan,
        summaries=tuple(summaries),
    )
