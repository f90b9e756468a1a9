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
from sim.core.scene import Scene
from sim.flight.replay import ReplayConfig, replay

ROOT = Path(__file__).resolve().parents[1]
GOLDEN_DIR = ROOT / "tests" / "golden"
STRIDE = 10

# the cases live in tests/ beside their goldens, and the tests build the same scenes
sys.path.insert(0, str(ROOT))
from tests.golden_cases import CASES, VEHICLES  # noqa: E402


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
