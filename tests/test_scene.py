"""Scene validation and JSON round trips; the scene CLI's exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from sim.core.scene import Box, Cylinder, Scene, SceneError, load_scene, save_scene, scene_from_dict

GOOD = {
    "version": 1,
    "workspace": [3, 3, 3],
    "delta": 0.5,
    "robot_radius": 0.05,
    "start": [0, 1.5, 1.5],
    "goal": [3, 1.5, 1.5],
    "obstacles": [
        {"type": "box", "center": [1.5, 0.5, 1.5], "size": [0.5, 0.5, 3.0]},
        {"type": "cylinder", "center": [1.5, 2.5, 1.5], "radius": 0.3, "height": 3},
    ],
}


def _with(**changes):
    raw = json.loads(json.dumps(GOOD))
    raw.update(changes)
    return raw


def test_round_trip_keeps_every_field(tmp_path):
    scene = scene_from_dict(GOOD)
    save_scene(scene, tmp_path / "s.json")
    again = load_scene(tmp_path / "s.json")
    assert again == scene
    assert again.digest() == scene.digest()
    assert isinstance(again.obstacles[0], Box) and isinstance(again.obstacles[1], Cylinder)


@pytest.mark.parametrize(
    ("raw", "field"),
    [
        (
            _with(obstacles=[{"type": "box", "center": [2.9, 1, 1], "size": [0.5, 0.5, 0.5]}]),
            "obstacles[0]",
        ),
        (
            _with(obstacles=[{"type": "box", "center": [1, 1, 1], "size": [0.5, 0, 0.5]}]),
            "obstacles[0].size",
        ),
        (
            _with(obstacles=[{"type": "cylinder", "center": [1, 1, 1], "radius": -1, "height": 1}]),
            "obstacles[0].radius",
        ),
        (_with(obstacles=[{"type": "sphere", "center": [1, 1, 1]}]), "obstacles[0].type"),
        (
            _with(obstacles=[{"type": "box", "center": [1, 1], "size": [1, 1, 1]}]),
            "obstacles[0].center",
        ),
        (
            _with(obstacles=[{"type": "box", "center": [1, 1, 1], "size": [1, 1, 1], "colour": 3}]),
            "obstacles[0]",
        ),
        (_with(start=[-0.5, 1, 1]), "start"),
        (_with(goal=[3, 1, 4]), "goal"),
        (_with(delta=0.7), "delta"),
        (_with(delta=0), "delta"),
        (_with(workspace=[3, -1, 3]), "workspace"),
        (_with(robot_radius=0), "robot_radius"),
        (_with(version=2), "version"),
        (_with(start="here"), "start"),
        ({k: v for k, v in GOOD.items() if k != "goal"}, "goal"),
        ([1, 2, 3], "scene"),
    ],
)
def test_each_bad_field_is_named(raw, field):
    with pytest.raises(SceneError) as err:
        scene_from_dict(raw)
    assert str(err.value).startswith(field), str(err.value)


def test_malformed_json_names_the_file_and_line(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"workspace": [3, 3, 3],\n "delta": }')
    with pytest.raises(SceneError, match=r"broken.json: malformed JSON at line 2"):
        load_scene(path)


def test_dataclass_validates_on_construction():
    with pytest.raises(SceneError, match="obstacles\\[0\\]"):
        Scene((1, 1, 1), 0.5, (0, 0, 0), (1, 1, 1), (Box((0.9, 0.5, 0.5), (0.5, 0.5, 0.5)),))


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "mjpath", "scene", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_cli_random_validate_info(tmp_path):
    out = tmp_path / "d4.json"
    assert (
        _cli(
            "random", "--layout", "d4", "--seed", "3", "--delta", "0.5", "--out", str(out)
        ).returncode
        == 0
    )
    ok = _cli("validate", str(out))
    assert ok.returncode == 0 and "valid" in ok.stdout
    info = _cli("info", str(out))
    assert info.returncode == 0
    assert "solvable (start and goal connected): yes" in info.stdout
    assert "7x7x7 = 343 points" in info.stdout


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        (_with(start=[1.5, 2.5, 1.5]), "start: [1.5, 2.5, 1.5] is in collision"),
        (
            _with(obstacles=[{"type": "box", "center": [1.5, 1.5, 1.5], "size": [1, 3, 3]}]),
            "goal: not reachable",
        ),
        (_with(obstacles=[{"type": "cone"}]), "obstacles[0].type"),
    ],
)
def test_cli_validate_rejects_with_one_line_and_no_traceback(tmp_path, raw, message):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(raw))
    result = _cli("validate", str(path))
    assert result.returncode == 1
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_cli_missing_file_and_bad_layout(tmp_path):
    missing = _cli("validate", str(tmp_path / "nope.json"))
    assert missing.returncode == 1 and "cannot read" in missing.stderr
    assert (
        _cli(
            "random", "--layout", "maze", "--seed", "1", "--out", str(tmp_path / "x.json")
        ).returncode
        == 2
    )
    assert not (tmp_path / "x.json").exists()
