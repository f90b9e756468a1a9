"""Arm scenes: the JSON schema, field-first errors, the arm-boxes layout, the CLI round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mjpath.cli import main as mjpath
from sim.arm.lattice import ArmLattice
from sim.arm.scene import (
    arm_scene_from_dict,
    check_arm_scene,
    load_any_scene,
    random_arm_scene,
    save_arm_scene,
)
from sim.core.pathfile import load_path_file
from sim.core.scene import Scene, SceneError, load_scene, scene_from_dict
from tests.golden_cases import arm_hand_case

ARM_CASE = arm_hand_case


def test_round_trip_and_dispatch(tmp_path):
    scene, _ = ARM_CASE()
    save_arm_scene(scene, tmp_path / "a.json")
    back = load_any_scene(tmp_path / "a.json")
    assert back == scene and back.digest() == scene.digest()
    assert json.loads((tmp_path / "a.json").read_text())["robot"] == "arm3"
    with pytest.raises(SceneError, match=r"^robot: 'arm3'"):
        load_scene(tmp_path / "a.json")  # the UAV reader says why it refuses


def test_version_one_uav_files_still_read():
    raw = {"workspace": [1, 1, 1], "delta": 0.5, "start": [0, 0, 0], "goal": [1, 1, 1]}
    assert isinstance(scene_from_dict(raw), Scene)
    assert isinstance(scene_from_dict({**raw, "robot": "uav"}), Scene)
    with pytest.raises(SceneError, match=r"^robot:"):
        scene_from_dict({**raw, "robot": "tank"})


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"start_q": [0.0, 2.0, 0.0]}, r"^start_q\[1\]: 2 rad is outside the shoulder limit"),
        ({"start_q": [0.0, 0.6]}, "^start_q: expected 3 numbers"),
        ({"target": [2.0, 0.0, 0.5]}, "^target: .* out of reach"),
        ({"target": [0.0, 0.0, -0.3]}, "^target: .* out of reach"),
        ({"start_q": [0.75, 0.6, 1.2]}, "^start_q: the arm is in contact"),
        ({"sigma": 0.0}, "^sigma: must be > 0"),
        (
            {"obstacles": [{"type": "cylinder", "center": [0, 0, 1], "radius": 1, "height": 1}]},
            r"^obstacles\[0\]\.type",
        ),
        ({"speed": 3}, "^scene: unknown field"),
    ],
)
def test_errors_name_the_field(change, field):
    scene, _ = ARM_CASE()
    raw = {**scene.to_dict(), **change}
    with pytest.raises(SceneError, match=field):
        check_arm_scene(arm_scene_from_dict(raw))


def test_random_arm_boxes_is_seeded_and_solvable():
    a = random_arm_scene(np.random.default_rng(5), 1)
    b = random_arm_scene(np.random.default_rng(5), 1)
    assert a == b and len(a.boxes) == 1
    arm = check_arm_scene(a)
    lattice = ArmLattice(arm, a.delta, origin=np.array(a.start_q))
    assert lattice.steps_to_goal(np.array(a.start_q), np.array(a.target), a.sigma) >= 0


def test_cli_plan_and_replay_an_arm_scene(tmp_path, capsys):
    scene, _ = ARM_CASE()
    save_arm_scene(scene, tmp_path / "a.json")
    for planner in ("lattice", "rrt_connect"):
        out = tmp_path / f"{planner}.json"
        assert mjpath(["plan", "--scene", str(tmp_path / "a.json"), "--planner", planner,
                       "--out", str(out)]) == 0  # fmt: skip
        record = load_path_file(out, load_any_scene(tmp_path / "a.json"))
        assert record.robot == "arm3" and record.ee_path.shape[1] == 3
        report = tmp_path / f"{planner}_report.json"
        code = mjpath(["replay", "--scene", str(tmp_path / "a.json"), "--path", str(out),
                       "--json", str(report)])  # fmt: skip
        summary = json.loads(report.read_text())
        assert code == 0 and summary["reached_goal"] and summary["n_contacts"] == 0
        assert {"tracking_rms", "force_limited_fraction", "min_clearance"} <= set(summary)
