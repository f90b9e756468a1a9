"""The fly-by-sensing scorecard (learning.evaluation.clutter, clutter_table, mjpath sensing)
and DAgger's expert (learning.imitation.clutter): known answers, each with a sibling."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from learning.evaluation.clutter import (
    ClutterTrial,
    StraightToGoal,
    evaluate_clutter,
    optimal_length,
    surface_clearance,
)
from learning.evaluation.clutter_baselines import PrivilegedAStar
from learning.imitation.clutter.expert import ClutterExpert, ExpertPolicy
from sim.clutter.config import ClutterConfig
from sim.clutter.task import ClutterTask
from sim.core.scene import Cylinder, Scene

WORKSPACE = (6.0, 6.0, 2.0)


def _task(obstacles=(), start=(0.25, 3.0, 1.0), goal=(5.5, 3.0, 1.0)) -> ClutterTask:
    task = ClutterTask(ClutterConfig(density=0.1))
    task.reset_to(Scene(WORKSPACE, 0.25, start, goal, tuple(obstacles)), np.random.default_rng(0))
    return task


def _octile(offset, cell) -> float:
    a = sorted((abs(int(x)) for x in offset), reverse=True)
    return cell * (a[0] + (math.sqrt(2) - 1) * a[1] + (math.sqrt(3) - math.sqrt(2)) * a[2])


def test_the_optimum_of_an_empty_workspace_is_the_octile_distance():
    start, goal = (0.25, 1.0, 0.5), (5.5, 4.0, 1.5)
    task = _task(start=start, goal=goal)
    offset = np.asarray(task.goal_index) - np.asarray(task.setpoint_index)
    assert optimal_length(task) == pytest.approx(_octile(offset, task.cell), rel=1e-9)
    # sibling: a tree on the straight line of an x-only trip makes the optimum longer
    line = _task(start=(0.25, 3.0, 1.0), goal=(5.5, 3.0, 1.0))
    blocked = _task([Cylinder((3.0, 3.0, 1.0), 0.3, 2.0)], start=(0.25, 3.0, 1.0),
                    goal=(5.5, 3.0, 1.0))  # fmt: skip
    assert optimal_length(line) == pytest.approx(5.25)
    assert optimal_length(blocked) > optimal_length(line) + 0.1


def test_clearance_is_the_distance_from_the_vehicle_surface_to_the_tree():
    tree = Cylinder((1.5, 3.0, 1.0), 0.2, 2.0)
    task = _task([tree])
    expected = (1.5 - 0.2) - task.position[0] - task.vehicle.radius
    assert surface_clearance(task) == pytest.approx(expected, abs=1e-6)
    # sibling: the task World's own answer is short by the edge margin (its probe is larger)
    assert task.world.clearance(task.position) == pytest.approx(expected - 0.05, abs=1e-6)


def test_trial_records_add_up_and_the_blind_policy_needs_no_sensing_in_the_open():
    open_air = evaluate_clutter(StraightToGoal(), {"density": "none"}, trials=8, seed=7)
    assert open_air.success_rate == 1.0 and open_air.collision_rate == 0.0
    for t in open_air.trials:
        assert t.time_to_goal == pytest.approx(t.steps * 0.1)
        assert t.min_clearance == pytest.approx(10.05)  # nothing within World.clearance's cap
        assert 0.9 < t.path_ratio < 1.1  # straight flight against the octile optimum
    dense = evaluate_clutter(StraightToGoal(), {"density": "high"}, trials=8, seed=7)
    assert dense.collision_rate >= 0.25  # sibling: blind in clutter, it hits things
    for r in (open_air, dense):
        assert r.success_rate + r.collision_rate + r.timeout_rate == pytest.approx(1.0)


def test_a_failed_trial_has_no_time_or_ratio():
    t = ClutterTrial(1, False, True, 5, None, 1.0, 2.0, -0.01)
    assert t.path_ratio is None
    assert ClutterTrial(1, True, False, 5, 0.5, 3.0, 2.0, 0.1).path_ratio == 1.5


def test_the_expert_labels_the_moves_toward_the_goal_in_the_open():
    task = _task(start=(0.25, 1.0, 0.5), goal=(5.5, 4.0, 1.5))
    expert = ClutterExpert()
    expert.start(task)
    # goal is +x, +y, +z of the start: exactly the moves 0 (z+), 2 (y+), 4 (x+) are optimal
    assert expert.optimal(task).tolist() == [True, False, True, False, True, False]
    assert expert.action(task) == 0 == PrivilegedAStar().action(task)
    # sibling: a field searched on the six-column table read as three (the columns
    # +z, +y, +x of sim.core.lattice_graph) gives other labels
    from sim.core import lattice_graph

    treed = _task([Cylinder((3.0, 3.0, 1.0), 0.3, 2.0)])
    expert.start(treed)
    wrong = lattice_graph.distance_field(treed.edge_free(), tuple(treed.goal_index))
    assert not np.array_equal(wrong, expert.field)


def test_the_margin_expert_keeps_away_from_a_tree_the_plain_one_grazes():
    tree = Cylinder((3.0, 3.0, 1.0), 0.2, 2.0)
    clearances, probe = {}, None
    for margin in (0.0, 0.2):
        task, expert = _task([tree]), ClutterExpert(margin)
        expert.start(task)
        least = np.inf
        for _ in range(60):
            cell = task.lattice.position(task.setpoint_index)
            least = min(least, float(np.hypot(cell[0] - 3.0, cell[1] - 3.0)) - 0.2)
            if tuple(task.setpoint_index) == tuple(task.goal_index):
                break
            task.move_setpoint(expert.action(task))
        clearances[margin] = least
        probe = task.vehicle.radius + task.cfg.edge_margin
    # the route's cells keep the probe of the safe table off the tree's surface ...
    assert clearances[0.2] >= probe + 0.2 - 1e-9
    # ... which the plain expert's route does not (it passes within the margin)
    assert probe - 1e-9 <= clearances[0.0] < probe + 0.2


def test_expert_policy_without_margin_is_privileged_astar():
    a = evaluate_clutter(ExpertPolicy(0.0), {"density": "medium"}, trials=6, seed=3)
    b = evaluate_clutter(PrivilegedAStar(), {"density": "medium"}, trials=6, seed=3)
    assert [t.steps for t in a.trials] == [t.steps for t in b.trials]


def test_mjpath_sensing_writes_the_table_and_refuses_a_foreign_checkpoint(tmp_path, capsys):
    from mjpath.cli import main as mjpath

    out = tmp_path / "t"
    argv = ["sensing", "--vehicles", "point", "--densities", "low", "--winds", "0", "2",
            "--policies", "straight", "privileged", "--trials", "3", "--out", str(out)]  # fmt: skip
    assert mjpath(argv) == 0
    rows = json.loads((out / "table.json").read_text())["rows"]
    assert [(r["wind"], r["policy"]) for r in rows] == [
        (0.0, "straight"),
        (0.0, "privileged"),
        (2.0, "straight"),
        (2.0, "privileged"),
    ]
    assert (out / "success_vs_wind.png").stat().st_size > 5_000
    assert (out / "table.md").read_text().count("\n") == 2 + len(rows)
    capsys.readouterr()
    assert mjpath(["sensing", "--checkpoint", "nonsense", "--trials", "1"]) == 1
    err = capsys.readouterr().err
    assert "NAME=FILE" in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_rows_from_an_earlier_table_join_this_one_and_a_foreign_table_is_refused(tmp_path, capsys):
    from mjpath.cli import main as mjpath

    base = ["sensing", "--vehicles", "point", "--densities", "low", "--winds", "0", "2",
            "--trials", "3"]  # fmt: skip
    a, b = tmp_path / "a", tmp_path / "b"
    assert mjpath([*base, "--policies", "straight", "privileged", "--out", str(a)]) == 0
    earlier = json.loads((a / "table.json").read_text())["rows"]
    # privileged is run again here: its fresh row replaces the earlier one, straight joins
    argv = [*base, "--policies", "privileged", "--rows-from", str(a / "table.json")]
    assert mjpath([*argv, "--out", str(b)]) == 0
    rows = json.loads((b / "table.json").read_text())["rows"]
    assert [(r["wind"], r["policy"]) for r in rows] == [
        (0.0, "straight"), (0.0, "privileged"), (2.0, "straight"), (2.0, "privileged"),
    ]  # fmt: skip
    assert rows[0] == earlier[0] and rows[2] == earlier[2]
    assert rows[1]["seconds"] != earlier[1]["seconds"]  # measured again, not copied
    assert (b / "table.md").read_text().count("\n") == 2 + len(rows)
    broken = tmp_path / "broken.json"
    table = json.loads((a / "table.json").read_text())
    cases = {
        "seed is 2024, this run's is 5": ({**table}, ["--seed", "5"]),
        "trials is 3": ({**table}, ["--trials", "4"]),
        "rows[1] lacks": ({**table, "rows": [table["rows"][0], {"policy": "x"}]}, []),
        "wrong type": ({**table, "rows": [{**table["rows"][0], "success_rate": "all"}]}, []),
        "cannot read": (None, []),
    }
    for message, (content, extra) in cases.items():
        broken.write_text("{not json" if content is None else json.dumps(content))
        capsys.readouterr()
        code = mjpath([*argv, "--rows-from", str(broken), *extra, "--out", str(tmp_path / "c")])
        err = capsys.readouterr().err
        assert code == 1 and message in err and str(broken) in err, (message, err)
        assert "Traceback" not in err and len(err.splitlines()) == 1
    assert not (tmp_path / "c").exists()  # refused before any episode or file


def test_ray_lines_end_at_the_returns_and_misses_run_to_the_range():
    from types import SimpleNamespace

    from sim.render.rays import ray_geoms

    dirs = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])
    scan = SimpleNamespace(origin=np.array([1.0, 2.0, 1.0]), directions=dirs,
                           distances=np.array([0.5, 2.0, 0.3]), hit=np.array([True, False, True]))  # fmt: skip
    batch = ray_geoms(scan, max_range=2.0)
    lines = batch.types == int(mujoco.mjtGeom.mjGEOM_LINE)
    assert lines.sum() == 3 and (~lines).sum() == 2  # a dot on each of the two returns
    # a line starts at the sensor and its size[2] is its length: the return's distance,
    # or the range for the ray with no return
    assert np.allclose(batch.pos[lines], scan.origin)
    assert sorted(batch.size[lines, 2]) == pytest.approx([0.3, 0.5, 2.0])
    dots = batch.pos[~lines]
    assert np.allclose(sorted(map(tuple, dots)), [(1.0, 2.0, 0.7), (1.5, 2.0, 1.0)])


def test_the_film_shows_the_flight_to_its_end(tmp_path):
    from learning.evaluation.clutter_video import film_clutter_episode
    from sim.render.gl import gl_available

    ok, why = gl_available()
    if not ok:
        pytest.skip(f"no off-screen GL: {why}")
    out = film_clutter_episode(StraightToGoal(), {"density": "none"}, 3, tmp_path / "f.mp4",
                               tmp_path / "f.png", width=320, height=240)  # fmt: skip
    assert out["outcome"] == "goal" and out["steps"] > 10
    assert (tmp_path / "f.mp4").stat().st_size > 5_000 and (tmp_path / "f.png").exists()
