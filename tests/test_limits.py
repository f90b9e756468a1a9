"""Sizes a user can ask for are refused, field first, before anything is allocated."""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import time

import pytest

from planners import movingai
from sim.core.lattice import Lattice
from sim.core.scene import SceneError, load_scene, scene_from_dict
from sim.io import limits
from tests.conftest import load_script

SMALL = {
    "workspace": [3, 3, 3],
    "delta": 0.5,
    "start": [0, 1.5, 1.5],
    "goal": [3, 1.5, 1.5],
}


def _script_main(name: str):
    """``main`` of the ``mjpath <name>`` verb (or of scripts/demo.py)."""
    if name == "demo":
        return load_script("demo").main
    return importlib.import_module(f"mjpath.commands.{name}").main


def test_issue_repro_scene_validate_names_workspace_and_allocates_nothing(tmp_path):
    # a past bug: this died with a NumPy _ArrayMemoryError traceback asking for 6.94 EiB
    path = tmp_path / "huge.json"
    path.write_text(json.dumps({**SMALL, "workspace": [1e6, 1e6, 1e6], "start": [0, 1, 1]}))
    t0 = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-m", "mjpath", "scene", "validate", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "mjpath scene: error: workspace: a lattice of 2000001^3 points (delta 0.5 m) exceeds the limit of 10^7"
    ]
    assert time.perf_counter() - t0 < 60


def test_lattice_at_the_limit_is_accepted_and_one_more_refused():
    side = 215  # 216^3 = 10_077_696 > 10^7 > 215^3 = 9_938_375
    assert Lattice.over((side - 1.0,) * 3, 1.0).size == side**3
    with pytest.raises(ValueError, match=r"^workspace: a lattice of 216\^3 points exceeds"):
        Lattice.over((float(side),) * 3, 1.0)
    with pytest.raises(ValueError, match=r"^lattice: a lattice of 10000 x 10000 x 10 points"):
        Lattice(0.1, (10_000, 10_000, 10))


@pytest.mark.parametrize(
    ("workspace", "delta"),
    [([1e308, 1, 1], 1e-300), ([1e6, 1e6, 1e6], 1e-6), ([5, 5, 5], 1e-3)],
)
def test_overflowing_lattices_are_a_scene_error(workspace, delta):
    with pytest.raises(SceneError, match=r"^workspace: a lattice of .* exceeds the limit of 10\^7"):
        scene_from_dict({**SMALL, "workspace": workspace, "delta": delta, "goal": [1, 1, 1]})


def test_too_many_obstacles_are_refused_before_parsing_them():
    box = {"type": "box", "center": [1, 1, 1], "size": [0.1, 0.1, 0.1]}
    n = limits.MAX_OBSTACLES + 1
    with pytest.raises(SceneError, match=rf"^obstacles: a list of {n} obstacles exceeds"):
        # the bad entry is last: the count is refused before any obstacle is read
        scene_from_dict({**SMALL, "obstacles": [box] * (n - 1) + ["not an obstacle"]})
    scene_from_dict({**SMALL, "obstacles": [box] * limits.MAX_OBSTACLES})


def test_scene_file_over_the_byte_limit_is_refused(tmp_path, monkeypatch):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(SMALL) + " " * 100)
    assert load_scene(path).delta == 0.5
    monkeypatch.setattr("sim.core.scene.MAX_SCENE_BYTES", 50)
    with pytest.raises(SceneError, match=r"s\.json: a scene file this large exceeds the limit"):
        load_scene(path)


def test_movingai_map_header_over_the_cell_limit_is_refused():
    side = 8193
    text = f"type octile\nheight {side}\nwidth {side}\nmap\n.\n"
    with pytest.raises(movingai.MovingAIFormatError, match=r"a map of 8193x8193 cells exceeds"):
        movingai.parse_map(text, "big.map")


def test_movingai_files_over_the_byte_limits_are_refused(tmp_path, monkeypatch):
    m = tmp_path / "a.map"
    m.write_text("type octile\nheight 1\nwidth 2\nmap\n..\n")
    s = tmp_path / "a.map.scen"
    s.write_text("version 1\n0\ta.map\t2\t1\t0\t0\t1\t0\t1\n")
    assert movingai.read_map(m).width == 2 and len(movingai.read_scenario(s)) == 1
    monkeypatch.setattr(movingai, "MAX_MAP_BYTES", 10)
    monkeypatch.setattr(movingai, "MAX_SCEN_BYTES", 10)
    with pytest.raises(movingai.MovingAIFormatError, match=r"a\.map: file exceeds the limit"):
        movingai.read_map(m)
    with pytest.raises(movingai.MovingAIFormatError, match=r"a\.map\.scen: file exceeds"):
        movingai.read_scenario(s)


def test_bounded_int_accepts_the_range_and_names_the_limit():
    parse = limits.bounded_int(1000, minimum=0)
    assert parse("0") == 0 and parse("1000") == 1000
    with pytest.raises(argparse.ArgumentTypeError, match=r"^1001 exceeds the limit of 10\^3$"):
        parse("1001")
    with pytest.raises(argparse.ArgumentTypeError, match="must be >= 0"):
        parse("-1")
    with pytest.raises(argparse.ArgumentTypeError, match="expected an integer"):
        parse("1e3")
    assert limits.power_of_ten(8192) == "8,192"


@pytest.mark.parametrize(
    ("script", "argv", "flag"),
    [
        ("evaluate", ["--planner", "astar", "--trials", "10000001"], "--trials"),
        ("evaluate", ["--planner", "astar", "--repeats", "101"], "--repeats"),
        (
            "render",
            ["--scene", "s.json", "--path", "p.json", "--out", "v.mp4", "--width", "100000"],
            "--width",
        ),
        (
            "render",
            ["--scene", "s.json", "--path", "p.json", "--out", "v.mp4", "--height", "8193"],
            "--height",
        ),
        (
            "render",
            ["--scene", "s.json", "--path", "p.json", "--out", "v.mp4", "--fps", "1001"],
            "--fps",
        ),
        (
            "render",
            ["--checkpoint", "c", "--out", "v.mp4", "--episodes", "100000000"],
            "--episodes",
        ),
        ("train", ["--episodes", "100000000"], "--episodes"),
        ("train", ["--eval-trials", "2000000"], "--eval-trials"),
        ("reproduce", ["--trials", "2000000"], "--trials"),
        ("demo", ["--trials", "2000000"], "--trials"),
        (
            "train",
            ["--env", "mjpath/UavSensor-v0", "--algo", "dagger", "--eval-trials", "2000000"],
            "--eval-trials",
        ),
    ],
)
def test_cli_integers_that_size_memory_are_bounded(script, argv, flag, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        _script_main(script)(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {flag}: " in err and "exceeds the limit of" in err
    assert "Traceback" not in err
    assert not (tmp_path / "v.mp4").exists()


@pytest.mark.parametrize(
    ("field", "value"),
    [("num_envs", limits.MAX_NUM_ENVS + 1), ("buffer_size", limits.MAX_BUFFER_SIZE + 1)],
)
def test_dqn_sizes_are_refused_before_the_envs_and_buffer_are_built(
    field, value, monkeypatch, tmp_path
):
    import dataclasses

    from learning.dqn import collector
    from learning.dqn import train as dqn
    from learning.dqn.presets import get_preset

    built = []
    make_env = collector.make_env  # the one the DQN's Collector builds its envs with
    monkeypatch.setattr(collector, "make_env", lambda *a, **k: built.append(1) or make_env(*a, **k))
    cfg = dataclasses.replace(get_preset("thesis-d1").config, **{field: value})
    with pytest.raises(ValueError, match=rf"^{field}: {value} exceeds the limit of"):
        dqn.train(cfg, tmp_path / "run", progress=False)
    assert len(built) == 1
