"""``mjpath results arm|quadrotor|cubli``: RESULTS' three tables that are not one evaluation,
each run for real on a tiny budget; the verb parses, the library measures."""

from __future__ import annotations

import dataclasses
import json

from learning.dqn.presets import get_preset
from learning.dqn.train import train
from mjpath.cli import main as mjpath


def test_results_arm_writes_the_planner_table(tmp_path, capsys):
    out = tmp_path / "arm.json"
    assert mjpath(["results", "arm", "--scenes", "2", "--seed", "0", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    result = json.loads(out.read_text())
    assert result["scenes"] == 2 and set(result["rows"]) == {"lattice", "rrt_connect"}
    lattice = result["rows"]["lattice"]  # arm-boxes scenes are solvable; its moves certified
    assert lattice["found_path_rate"] == 1.0 and lattice["collision_rate"] == 0.0
    assert "| lattice | 100.0 % | 0.0 % |" in printed and "2 scenes, seed 0" in printed


def test_results_quadrotor_flies_the_rows_with_both_vehicles(tmp_path, capsys):
    out = tmp_path / "q"
    argv = [
        "results",
        "quadrotor",
        "--rows",
        "astar",
        "--only",
        "d4",
        "--trials",
        "2",
        "--out",
        str(out),
    ]
    assert mjpath(argv) == 0
    capsys.readouterr()
    for vehicle in ("point", "quadrotor"):
        row = json.loads((out / f"d4__astar__{vehicle}.json").read_text())
        assert row["vehicle"] == vehicle and row["trials"] == 2
        assert row["physics_found_path_rate"] == row["report"]["physics"]["physics_found_path_rate"]
    table = (out / "table.md").read_text()
    assert "| 2 D4 (delta 0.5) | astar | point |" in table
    assert "| 2 D4 (delta 0.5) | astar | quadrotor |" in table


def test_results_cubli_measures_the_scripted_yardstick(tmp_path, capsys):
    out = tmp_path / "margin.json"
    assert (
        mjpath(["results", "cubli", "--seeds", "2", "--sweep-seeds", "1", "--json", str(out)]) == 0
    )
    figures = json.loads(out.read_text())
    assert figures["seeds"] == 2 and figures["reach_rate"] == 1.0  # the env spec's 100 of 100
    assert (
        len(figures["open_loop_sweep"]) == 7 * 6 and '"reach_rate": 1.0' in capsys.readouterr().out
    )


def test_results_cubli_compares_a_checkpoint_and_refuses_another_envs(tmp_path, capsys):
    cfg = dataclasses.replace(get_preset("best-b").config, total_steps=400, learning_starts=100,
                              checkpoint_interval=400, hidden=(8,), buffer_size=1000, batch_size=8)  # fmt: skip
    train(cfg, tmp_path / "cubli")
    out = tmp_path / "speed.json"
    ckpt = str(tmp_path / "cubli" / "checkpoint.safetensors")
    argv = [
        "results",
        "cubli",
        "--checkpoint",
        ckpt,
        "--trials",
        "2",
        "--repeats",
        "1",
        "--json",
        str(out),
    ]
    assert mjpath(argv) == 0
    (row,) = json.loads(out.read_text())["checkpoints"]
    assert row["checkpoint"] == ckpt and row["policy"]["episodes"] == 2
    assert f"{ckpt}: reaches y_goal in" in capsys.readouterr().out
    other = dataclasses.replace(get_preset("best-d1").config, total_steps=300, learning_starts=100,
                                checkpoint_interval=300, hidden=(8,), buffer_size=1000, batch_size=8)  # fmt: skip
    train(other, tmp_path / "d1")
    argv[3] = str(tmp_path / "d1" / "checkpoint.safetensors")
    out.unlink()
    assert mjpath(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not mjpath/Cubli-v0" in err[0] and not out.exists()
