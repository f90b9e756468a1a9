"""Planning on a MuJoCo world: lattice searches, OMPL with exact re-checks, the arm."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from planners.smoothing import densify
from sim.core import lattice_graph
from sim.core.lattice import THESIS_MOVES
from sim.core.layouts import Layout, LayoutConfig, random_scene
from sim.core.scene import Box, Cylinder, Scene, save_scene
from sim.core.world import World
from sim.uav.planning import (
    PlanningError,
    UavPlanner,
    forward_edges,
    plan_arm,
    plan_lattice,
    plan_uav,
)

SAMPLING = [p for p in UavPlanner if p not in (UavPlanner.ASTAR, UavPlanner.ASTAR26)]


@pytest.fixture(scope="module")
def d4():
    scene = random_scene(Layout.D4, np.random.default_rng(4), LayoutConfig(delta=0.1))
    return scene, World(scene)


def _dense_free(world, path, step=1e-3):
    """Re-check a polyline with the robot sphere every ``step`` metres."""
    return not world.collides_many(densify(np.asarray(path), step)).any()


def test_thesis_lattice_path_is_legal_and_optimal(d4):
    scene, world = d4
    result = plan_lattice(world, 6)
    assert result.success
    steps = np.rint(np.diff(result.path, axis=0) / scene.delta).astype(int)
    assert all(any((s == m).all() for m in THESIS_MOVES) for s in steps)  # one thesis move each
    assert world.segments_free(result.path[:-1], result.path[1:]).all()
    lat = world.lattice
    expected = lattice_graph.steps(
        forward_edges(world), lat.index(scene.start), lat.index(scene.goal)
    )
    assert len(result.path) - 1 == expected
    assert result.cost == pytest.approx(expected * scene.delta)


def test_distance_field_matches_early_exit_search(d4):
    scene, world = d4
    forward = forward_edges(world)
    goal = tuple(world.lattice.index(scene.goal))
    field = lattice_graph.distance_field(forward, goal)
    rng = np.random.default_rng(0)
    for index in rng.integers(0, 31, size=(20, 3)):
        assert field[tuple(index)] == lattice_graph.steps(forward, tuple(index), goal)


def test_a_pole_between_waypoints_blocks_the_lattice_move():
    # a 1 cm pole midway between x = 0.4 and x = 0.5: both waypoints free, the move is not
    pole = Cylinder((0.45, 0.5, 0.5), 0.01, 1.0)
    scene = Scene((1, 1, 1), 0.1, (0.0, 0.5, 0.5), (1.0, 0.5, 0.5), (pole,), robot_radius=0.02)
    world = World(scene)
    assert not world.occupancy().any()
    for connectivity in (6, 26):
        result = plan_lattice(world, connectivity)
        assert result.success
        assert world.segments_free(result.path[:-1], result.path[1:]).all()
        assert result.cost > 1.0 + 1e-9  # the straight line (1.0 m) is not legal


def test_unreachable_goal_fails_cleanly():
    wall = Box((0.5, 0.5, 0.5), (0.2, 1.0, 1.0))
    scene = Scene((1, 1, 1), 0.1, (0.0, 0.5, 0.5), (1.0, 0.5, 0.5), (wall,))
    world = World(scene)
    for planner in ("astar", "astar26"):
        result = plan_uav(world, planner)
        assert not result.success and result.path.shape == (0, 3)
    result = plan_uav(world, "rrt_connect", max_iterations=500)
    assert not result.success


@pytest.mark.parametrize("planner", SAMPLING)
def test_sampling_paths_are_free_when_rechecked_at_1mm(d4, planner):
    scene, world = d4
    # the wall-clock safety net would cut a loaded machine's run short and break the
    # determinism asserted below: the iteration budget is what this test fixes
    kwargs = {"max_iterations": 3000, "time_limit_s": 600.0}
    if UavPlanner(planner) in (
        UavPlanner.RRT_STAR,
        UavPlanner.INFORMED_RRT_STAR,
        UavPlanner.BIT_STAR,
    ):
        kwargs["cost_threshold"] = float("inf")  # stop at the first solution
    result = plan_uav(world, planner, seed=3, **kwargs)
    assert result.success, result.settings
    np.testing.assert_allclose(result.path[0], scene.start)
    np.testing.assert_allclose(result.path[-1], scene.goal, atol=1e-6)
    assert result.settings["verified"]
    assert _dense_free(world, result.path)
    again = plan_uav(world, planner, seed=3, **kwargs)
    np.testing.assert_array_equal(again.path, result.path)


def test_smoothing_shortens_and_stays_free(d4):
    _, world = d4
    raw = plan_uav(world, "astar")
    smooth = plan_uav(world, "astar", smoothed=True)
    assert smooth.cost <= raw.cost and len(smooth.path) <= len(raw.path)
    assert world.segments_free(smooth.path[:-1], smooth.path[1:]).all()
    assert _dense_free(world, smooth.path)


def test_unknown_planner_is_one_clear_error(d4):
    with pytest.raises(PlanningError, match="unknown planner 'dijkstra'"):
        plan_uav(d4[1], "dijkstra")


def test_arm_path_is_free_and_reaches_the_target():
    from sim.arm.world import ArmWorld

    arm = ArmWorld([Box((0.35, 0.2, 0.15), (0.1, 0.1, 0.3))])
    rng = np.random.default_rng(0)
    for _ in range(200):  # a target whose straight joint-space line hits the box
        target = arm.sample_reachable_goal(rng)
        q_goal, ok = arm.solve_ik(target, rng=np.random.default_rng(1))
        line = densify(np.stack([arm.home, q_goal]), 1e-2)
        if ok and not all(arm.is_valid(q) for q in line):
            break
    else:
        pytest.fail("no target behind the box")
    result = plan_arm(arm, arm.home, target, seed=1, max_iterations=5000)
    assert result.success
    dense = densify(result.path, 1e-3)  # 1 mrad between joint checks
    assert all(arm.is_valid(q) for q in dense)
    assert np.linalg.norm(arm.ee_position(result.path[-1]) - target) <= 1e-3


def _plan_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "mjpath", "plan", *args],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def test_plan_cli_writes_a_path_file_replay_accepts(tmp_path, d4):
    from sim.core.pathfile import load_path_file

    scene, _ = d4
    save_scene(scene, tmp_path / "s.json")
    out = tmp_path / "p.json"
    done = _plan_cli(
        "--scene", str(tmp_path / "s.json"), "--planner", "astar", "--smooth", "--out", str(out)
    )
    assert done.returncode == 0, done.stderr
    raw = json.loads(out.read_text())
    assert raw["scene_sha256"] == scene.digest() and raw["success"] is True
    assert raw["settings"]["smoothed"] is True
    assert load_path_file(out, scene).waypoints.shape[1] == 3


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--planner", "nope"], "unknown planner"),
        (["--planner", "astar", "--scene-override-unreachable"], "found no path"),
        (["--planner", "astar", "--scene-override-bad"], "obstacles[0]"),
    ],
)
def test_plan_cli_errors_exit_1_and_write_nothing(tmp_path, args, message):
    scene_path = tmp_path / "s.json"
    if "--scene-override-unreachable" in args:
        wall = Box((0.5, 0.5, 0.5), (0.2, 1.0, 1.0))
        save_scene(Scene((1, 1, 1), 0.1, (0.0, 0.5, 0.5), (1.0, 0.5, 0.5), (wall,)), scene_path)
    elif "--scene-override-bad" in args:
        scene_path.write_text(json.dumps({
            "workspace": [1, 1, 1], "delta": 0.1, "start": [0, 0, 0], "goal": [1, 1, 1],
            "obstacles": [{"type": "box", "center": [0.5, 0.5, 0.5], "size": [0, 1, 1]}],
        }))  # fmt: skip
    else:
        save_scene(Scene((1, 1, 1), 0.1, (0.0, 0.5, 0.5), (1.0, 0.5, 0.5)), scene_path)
    out = tmp_path / "p.json"
    argv = [a for a in args if not a.startswith("--scene-override")]
    done = _plan_cli("--scene", str(scene_path), *argv, "--out", str(out))
    assert done.returncode == 1
    assert message in done.stderr and "Traceback" not in done.stderr
    assert not out.exists()
