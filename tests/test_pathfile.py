"""The path file: what the writer writes the reader reads, and every bad field is named."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from planners.base import PlanResult
from sim.core.pathfile import (
    FIELDS,
    SCHEMA_VERSION,
    PathFileError,
    load_path_file,
    path_file,
    path_from_dict,
)
from sim.core.scene import Scene

SCENE = Scene((1.0, 1.0, 1.0), 0.25, (0.0, 0.5, 0.5), (1.0, 0.5, 0.5), ())
PATH = np.array([[0.0, 0.5, 0.5], [0.5, 0.5, 0.5], [1.0, 0.5, 0.5]])


def _plan(path=PATH, success=True, cost=1.0) -> PlanResult:
    return PlanResult(path, success, cost, 7, 0.25, "astar", {"connectivity": 6})


def _write(tmp_path: Path, payload) -> Path:
    out = tmp_path / "p.json"
    out.write_text(json.dumps(payload))
    return out


def test_what_the_writer_writes_the_reader_reads_back(tmp_path):
    payload = path_file(SCENE, _plan())
    assert list(payload) == [f.name for f in FIELDS]  # one schema, every field written
    assert payload["version"] == SCHEMA_VERSION
    back = load_path_file(_write(tmp_path, payload), SCENE)
    np.testing.assert_array_equal(back.waypoints, PATH)
    assert (back.planner, back.success, back.cost, back.time_s, back.expanded) == (
        "astar", True, 1.0, 0.25, 7,
    )  # fmt: skip
    assert back.settings == {"connectivity": 6} and back.scene_sha256 == SCENE.digest()
    assert back.to_dict() == payload


def test_a_failed_plan_is_written_but_not_flown(tmp_path):
    payload = path_file(SCENE, _plan(np.empty((0, 3)), success=False, cost=float("inf")))
    assert payload["waypoints"] == [] and payload["cost"] is None
    assert path_from_dict(payload).waypoints.shape == (0, 3)  # a valid file ...
    with pytest.raises(PathFileError, match=r"p\.json: success: false.*no path to fly"):
        load_path_file(_write(tmp_path, payload), SCENE)  # ... with nothing to fly


def test_the_writer_refuses_what_the_reader_would_refuse():
    with pytest.raises(PathFileError, match="waypoints: waypoints must be finite"):
        path_file(SCENE, _plan(PATH * np.nan))


def test_a_file_without_the_newer_fields_is_version_1(tmp_path):
    back = load_path_file(_write(tmp_path, {"waypoints": PATH.tolist()}), SCENE)
    assert back.planner == "" and back.success and back.scene_sha256 is None


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"waypoints": [[0, 0]]}, r"waypoints: expected an \(N, 3\) array"),
        ({"waypoints": "nope"}, r"waypoints: expected an \(N, 3\) array"),
        ({"waypoints": [[0, 0.5, None]]}, "waypoints: waypoints must be finite"),
        ({"waypoints": [[0.5, 0.5, 0.5]]}, "waypoints: first waypoint .* is not the scene's start"),
        ({"cost": "short"}, "cost: expected a finite number or null"),
        ({"expanded": -1}, "expanded: expected a count >= 0"),
        ({"success": "yes"}, "success: expected true or false"),
        ({"settings": [1]}, "settings: expected an object"),
        ({"planner": 3}, "planner: expected a string"),
        ({"version": 2}, "version: unsupported path file version 2"),
        ({"waypionts": []}, "'waypionts': unknown field"),
        ({"scene_sha256": "0" * 64}, "scene_sha256: 000000000000... does not match the scene"),
    ],
)
def test_every_bad_field_is_named_first(tmp_path, change, message):
    payload = {**path_file(SCENE, _plan()), **change}
    with pytest.raises(PathFileError, match=rf"^{re.escape(str(tmp_path / 'p.json'))}: {message}"):
        load_path_file(_write(tmp_path, payload), SCENE)


def test_missing_waypoints_and_unreadable_files_are_named(tmp_path):
    with pytest.raises(PathFileError, match=r"p\.json: waypoints: missing"):
        load_path_file(_write(tmp_path, {"planner": "astar"}))
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(PathFileError, match=r"bad\.json: malformed JSON at line 1"):
        load_path_file(bad)
    with pytest.raises(PathFileError, match=r"none\.json: cannot read"):
        load_path_file(tmp_path / "none.json")
    bad.write_bytes(b"\xff\xfe")
    with pytest.raises(PathFileError, match="not UTF-8"):
        load_path_file(bad)
