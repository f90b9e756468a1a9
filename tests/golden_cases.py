"""The golden replay cases: a scene and a hand-made path each, keyed by golden file.

``scripts/regen_goldens.py`` (the only writer of tests/golden/) records them; the replay,
render, scene and bad-input tests build the same scenes from here. Change a case only
together with its golden, on purpose.
"""

from __future__ import annotations

import numpy as np

from sim.arm.scene import ArmScene
from sim.core.scene import Box, Cylinder, Scene


def d4_hand_case() -> tuple[Scene, np.ndarray]:
    """A D4 scene (two 3 m cylinders, lambda = 3) and a hand-made path around them."""
    scene = Scene(
        (3.0, 3.0, 3.0),
        0.1,
        (0.0, 1.5, 1.5),
        (3.0, 1.5, 1.5),
        (Cylinder((1.0, 1.3, 1.5), 0.3, 3.0), Cylinder((2.0, 1.8, 1.5), 0.3, 3.0)),
        0.05,
        name="d4-hand",
    )
    path = np.array(
        [
            [0.0, 1.5, 1.5],
            [0.5, 1.5, 1.5],
            [0.6, 2.1, 1.7],
            [1.4, 2.1, 1.7],
            [1.6, 1.1, 1.4],
            [2.4, 1.1, 1.4],
            [2.6, 1.5, 1.5],
            [3.0, 1.5, 1.5],
        ]
    )
    return scene, path


def arm_hand_case() -> tuple[ArmScene, np.ndarray]:
    """The arm with one box in the way of a yaw sweep, and a hand-made joint path
    (rad) over it: lift, turn, lower. Also tests/test_arm_replay.py's scene."""
    q0 = np.array([0.0, 0.6, 1.2])
    q1 = np.array([1.5, 0.6, 1.2])
    r = 0.3 * np.sin(q0[1]) + 0.25 * np.sin(q0[1] + q0[2])  # ee radius, models/arm3 FK
    z = 0.2 + 0.3 * np.cos(q0[1]) + 0.25 * np.cos(q0[1] + q0[2])
    box = Box((r * np.cos(0.75), r * np.sin(0.75), z), (0.08, 0.08, 0.08))
    target = (r * np.cos(1.5), r * np.sin(1.5), z)
    scene = ArmScene((box,), tuple(float(v) for v in target), tuple(q0), name="arm-hand")
    path = np.array([q0, [0.0, 0.1, 0.5], [1.5, 0.1, 0.5], q1])
    return scene, path


def d4_quadrotor_case() -> tuple[Scene, np.ndarray]:
    """The D4 hand case for the quadrotor: the same path, the quadrotor's radius."""
    from sim.flight.replay_quadrotor import for_quadrotor

    scene, path = d4_hand_case()
    return for_quadrotor(scene), path


CASES = {
    "replay_d4.npz": d4_hand_case,
    "replay_quadrotor_d4.npz": d4_quadrotor_case,
    "replay_arm.npz": arm_hand_case,
}
#: the vehicle of each UAV case (default: the point mass)
VEHICLES = {"replay_quadrotor_d4.npz": "quadrotor"}
