"""Regenerate the golden replay trajectories in tests/golden/ -- on purpose only.

    python scripts/regen_goldens.py [--check]

Each golden .npz holds its own inputs (the scene JSON and the waypoints) and the
replayed trajectory (every ``STRIDE``-th step of t, qpos, qvel, ctrl), so
tests/test_replay.py (UAV), tests/test_replay_quadrotor.py (quadrotor) and
tests/test_arm_replay.py (arm) replay exactly what was recorded. Run this only after a
deliberate change to the controller, the replay or the UAV, quadrotor or arm model, and
say why in the commit. ``--check`` compares instead of writing (exit 1 on a difference).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from sim.arm.replay import replay_arm
from sim.arm.scene import ArmScene
from sim.core.scene import Box, Cylinder, Scene
from sim.flight.replay import ReplayConfig, replay

GOLDEN_DIR = Path(__file__).resolve().parents[1] / "tests" / "golden"
STRIDE = 10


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


def record(
    scene: Scene | ArmScene, path: np.ndarray, vehicle: str = "point"
) -> dict[str, np.ndarray]:
    """The golden arrays of one case."""
    report = (
        replay_arm(scene, path)
        if isinstance(scene, ArmScene)
        else replay(scene, path, ReplayConfig(), vehicle=vehicle)
    )
    extra = (
        {"quat": report.quat[::STRIDE], "vehicle": np.array(vehicle)} if vehicle != "point" else {}
    )
    return {
        "scene_json": np.array(json.dumps(scene.to_dict(), sort_keys=True)),
        "path": path,
        "stride": np.array(STRIDE),
        "t": report.t[::STRIDE],
        "qpos": report.qpos[::STRIDE],
        "qvel": report.qvel[::STRIDE],
        "ctrl": report.ctrl[::STRIDE],
        "n_steps": np.array(len(report.t)),
        **extra,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    status = 0
    for name, case in CASES.items():
        arrays = record(*case(), VEHICLES.get(name, "point"))
        target = GOLDEN_DIR / name
        if args.check:
            if not target.is_file():
                print(f"{target}: missing", file=sys.stderr)
                status = 1
                continue
            old = np.load(target)
            keys = [k for k in ("t", "qpos", "qvel", "ctrl", "quat") if k in arrays]
            same = all(k in old and old[k].shape == arrays[k].shape for k in keys) and all(
                np.allclose(old[k], arrays[k], rtol=0, atol=1e-9) for k in keys
            )
            print(f"{target}: {'same' if same else 'DIFFERENT'}")
            status |= 0 if same else 1
            continue
        GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=GOLDEN_DIR, prefix=f".{name}.", suffix=".npz")
        os.close(fd)
        try:
            np.savez_compressed(tmp, **arrays)
            os.chmod(tmp, 0o644)
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        print(f"wrote {target} ({int(arrays['n_steps'])} steps, every {STRIDE}th kept)")
    return status


if __name__ == "__main__":
    sys.exit(main())
