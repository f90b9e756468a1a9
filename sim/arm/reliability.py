"""Physics figures of a batch of arm joint paths: the arm's twin of :mod:`sim.flight.reliability`.

:func:`evaluate_arm_paths` executes each ``(ArmScene, joint path)`` with
:func:`sim.arm.replay.replay_arm` on one reused :class:`sim.arm.world.ArmWorld` and returns
the same :class:`sim.flight.reliability.PhysicsReliability` the UAV's batches give, so
``mjpath evaluate --mode dynamic`` reports ``physics_found_path_rate`` and
``physics_collision_rate`` with one meaning for both robots: found = reached the
target (within sigma, settled) without a contact or a MuJoCo warning.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np

from sim.arm.replay import ArmReplayConfig, replay_arm
from sim.arm.scene import ArmScene
from sim.arm.world import ArmConfig, ArmWorld
from sim.flight.loop import OnWarning
from sim.flight.reliability import PhysicsReliability, batch_figures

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

    def flights() -> Iterator[Any]:
        nonlocal arm
        for scene, path in trials:
            if path is None or len(path) == 0:
                yield None
                continue
            if arm is None or arm.capacity < len(scene.boxes):
                arm = ArmWorld(scene.boxes, ArmConfig(obstacle_slots=max(8, len(scene.boxes))))
            yield replay_arm(scene, path, cfg, arm=arm)

    return batch_figures(flights(), "evaluate_arm_paths")
