"""Quadrotor flights of UAV paths: clean lattice flights, real contacts when flown too fast,
the report's figures, the vehicle switch, determinism, golden, CLI."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim.core.layouts import Layout, LayoutConfig, random_scene
from sim.core.scene import Cylinder, Scene, save_scene, scene_from_dict
from sim.core.world import World
from sim.flight.loop import ReplayError
from sim.flight.reliability import evaluate_paths
from sim.flight.replay import ReplayConfig, replay
from sim.flight.replay_quadrotor import (
    QuadrotorReplayConfig,
    QuadrotorReplayReport,
    for_quadrotor,
    replay_quadrotor,
)
from sim.quadrotor.min_snap import MinSnapConfig
from sim.quadrotor.model import quadrotor_radius
from sim.uav.planning import plan_uav
from tests.golden_cases import d4_quadrotor_case

REPO = Path(__file__).resolve().parents[1]
GOLDEN = REPO / "tests" / "golden" / "replay_quadrotor_d4.npz"
MASS_G = 0.027 * 9.81


D4_QUAD = d4_quadrotor_case

#: reference times squeezed to a quarter of the allocation: 16x the accelerations
#: the thrust and tilt limits allow (the rule of sim.quadrotor.min_snap skipped on purpose)
TOO_FAST = QuadrotorReplayConfig(trajectory=MinSnapConfig(time_scale=0.25))


def skim_case() -> tuple[Scene, np.ndarray]:
    """A 90 degree turn 0.6 m before a gap between two cylinders that leaves the
    quadrotor's sphere 3 cm each side."""
    off = 0.3 + quadrotor_radius() + 0.03
    scene = Scene(
        (3.0, 3.0, 3.0),
        0.1,
        (0.0, 0.5, 1.5),
        (3.0, 2.5, 1.5),
        (Cylinder((1.5 - off, 1.5, 1.5), 0.3, 3.0), Cylinder((1.5 + off, 1.5, 1.5), 0.3, 3.0)),
        quadrotor_radius(),
        name="quad-gap",
    )
    path = np.array([[0.0, 0.5, 1.5], [1.5, 0.5, 1.5], [1.5, 2.5, 1.5], [3.0, 2.5, 1.5]])
    return scene, path


@pytest.fixture(scope="module")
def skim():
    scene, path = skim_case()
    world = World(scene)
    assert all(world.segment_free(a, b) for a, b in itertools.pairwise(path))
    assert world.clearance((1.5, 1.5, 1.5)) == pytest.approx(0.03, abs=1e-9)
    return scene, path, world


@pytest.mark.parametrize("seed", [0, 3])
def test_d4_lattice_path_reaches_goal_without_contact(seed):
    cfg = LayoutConfig(delta=0.5, robot_radius=quadrotor_radius())
    scene = random_scene(Layout.D4, np.random.default_rng(seed), cfg)
    world = World(scene)
    plan = plan_uav(world, "astar")
    assert plan.success
    report = replay(scene, plan.path, world=world, vehicle="quadrotor")
    assert isinstance(report, QuadrotorReplayReport)
    assert report.reached_goal and report.contacts == ()
    assert report.min_clearance > 0
    assert report.saturation_fraction == 0
    assert report.max_position_error < 0.03
    assert report.warnings == {}


#: Stated bounds: flown as allocated, the gap is passed with max tracking error
#: < 1 cm and no contact; squeezed to 22-27 % of the time, the error exceeds 20 cm
#: and the vehicle hits a cylinder.
def test_skimming_path_is_clean_as_allocated(skim):
    scene, path, world = skim
    report = replay_quadrotor(scene, path, world=world)
    assert report.reached_goal and not report.collided
    assert report.max_position_error < 0.01
    assert 0 < report.min_clearance < 0.03


@pytest.mark.parametrize("scale", [0.27, 0.25, 0.22])
def test_skimming_path_flown_too_fast_collides_and_loses_tracking(skim, scale):
    scene, path, world = skim
    cfg = QuadrotorReplayConfig(trajectory=MinSnapConfig(time_scale=scale))
    report = replay_quadrotor(scene, path, cfg, world=world)
    assert report.collided
    assert report.min_clearance < 0
    assert report.max_position_error > 0.2
    assert report.saturation_fraction > 0.05


def test_hover_thrust_integral_is_m_g_t_and_transit_costs_more():
    scene = Scene((3.0, 3.0, 3.0), 0.1, (1.0, 1.0, 1.0), (2.0, 1.0, 1.0), (), 0.065)
    hover = replay_quadrotor(scene, np.array([scene.start]))
    assert hover.thrust_integral == pytest.approx(MASS_G * hover.sim_time, rel=1e-9)
    assert hover.max_tilt_deg < 1e-9 and hover.max_position_error < 1e-12
    assert hover.peak_speed < 1e-12
    # rest to rest, the vertical thrust integrates to m g T exactly (zero net momentum);
    # tilting to move sideways makes the total thrust larger
    move = replay_quadrotor(scene, np.array([scene.start, scene.goal]))
    assert move.reached_goal
    assert move.thrust_integral > MASS_G * move.sim_time * (1 + 1e-4)
    assert move.max_tilt_deg > 1 and move.peak_speed > 0.5


def test_takeoff_starts_on_the_floor_and_the_floor_is_no_obstacle():
    scene = Scene((3.0, 3.0, 3.0), 0.1, (1.0, 1.0, 1.5), (2.0, 1.0, 1.5), (), 0.065)
    path = np.array([scene.start, scene.goal])
    up = replay_quadrotor(scene, path, QuadrotorReplayConfig(takeoff=True))
    assert up.qpos[0] == pytest.approx([1.0, 1.0, quadrotor_radius()])
    assert up.reached_goal and not up.collided and up.max_position_error < 0.01
    hover = replay_quadrotor(scene, path)
    assert hover.qpos[0] == pytest.approx(scene.start) and up.sim_time > hover.sim_time + 1
    # without take-off the floor does not collide: a path along z = 0 flies as planned
    low = Scene((3.0, 3.0, 3.0), 0.1, (1.0, 1.0, 0.0), (2.0, 1.0, 0.0), (), 0.065)
    flat = replay_quadrotor(low, np.array([low.start, low.goal]))
    assert flat.reached_goal and np.abs(flat.qpos[:, 2]).max() < 0.01


def test_summary_has_every_point_mass_key_plus_the_rotorcraft_figures(skim):
    scene, path, world = skim
    point = replay(scene, path, world=world).summary()
    quad = replay(scene, path, ReplayConfig(), world=world, vehicle="quadrotor").summary()
    extra = {
        "max_tilt_deg",
        "saturation_fraction",
        "rms_position_error",
        "max_position_error",
        "peak_speed",
        "thrust_integral",
    }
    assert set(point) <= set(quad) and extra <= set(quad)
    json.dumps(quad)  # JSON-ready


def test_vehicle_switch_refuses_unknown_vehicles_and_bad_paths(skim):
    scene, path, world = skim
    with pytest.raises(ValueError, match="vehicle"):
        replay(scene, path, world=world, vehicle="helicopter")
    with pytest.raises(ReplayError, match="first waypoint"):
        replay(scene, path[1:], world=world, vehicle="quadrotor")
    with pytest.raises(ReplayError, match=r"\(N, 3\)"):
        replay(scene, path[:, :2], world=world, vehicle="quadrotor")


def test_evaluate_paths_flies_the_quadrotor(skim):
    scene, path, world = skim
    rel = evaluate_paths(
        [(scene, path), (scene, None), (scene, path)], TOO_FAST, world=world, vehicle="quadrotor"
    )
    assert rel.n_trials == 3 and rel.physics_collision_rate == pytest.approx(2 / 3)
    assert rel.summaries[0]["vehicle"] == "quadrotor"


def test_quadrotor_replay_is_deterministic():
    scene, path = D4_QUAD()
    world = World(scene)
    a = replay_quadrotor(scene, path, world=world)
    b = replay_quadrotor(scene, path)  # a fresh World and quadrotor model: same bytes
    for key in ("t", "qpos", "qvel", "ctrl", "quat", "omega", "reference"):
        assert getattr(a, key).tobytes() == getattr(b, key).tobytes(), key
    assert a.thrust_integral == b.thrust_integral


def test_quadrotor_replay_matches_golden_trajectory():
    """Regenerate on purpose only: ``python scripts/regen_goldens.py``."""
    golden = np.load(GOLDEN)
    assert str(golden["vehicle"]) == "quadrotor"
    scene = scene_from_dict(json.loads(str(golden["scene_json"])))
    report = replay(scene, golden["path"], vehicle="quadrotor")
    stride = int(golden["stride"])
    assert len(report.t) == int(golden["n_steps"])
    for key in ("t", "qpos", "qvel", "ctrl", "quat"):
        np.testing.assert_allclose(getattr(report, key)[::stride], golden[key], rtol=0, atol=1e-9)


def test_golden_check_would_catch_a_changed_gain():
    golden = np.load(GOLDEN)
    scene = scene_from_dict(json.loads(str(golden["scene_json"])))
    from sim.quadrotor.se3 import Se3Gains

    cfg = QuadrotorReplayConfig(gains=Se3Gains(kx=48.0))
    report = replay_quadrotor(scene, golden["path"], cfg)
    n = min(len(golden["qpos"]), len(report.qpos[::10]))
    assert np.abs(report.qpos[::10][:n] - golden["qpos"][:n]).max() > 1e-6


def test_for_quadrotor_plans_with_the_true_radius():
    scene, _ = skim_case()
    assert for_quadrotor(replace(scene, robot_radius=0.05)).robot_radius == 0.065
    assert quadrotor_radius() == 0.065


def test_replay_cli_flies_the_quadrotor(tmp_path, skim, capsys):
    scene, path, _ = skim
    from mjpath.commands.replay import main

    scene_file = tmp_path / "s.json"
    save_scene(scene, scene_file)
    path_file = tmp_path / "p.json"
    path_file.write_text(
        json.dumps({"waypoints": path.tolist(), "planner": "hand", "scene_sha256": scene.digest()})
    )
    out = tmp_path / "r.json"
    argv = ["--scene", str(scene_file), "--path", str(path_file), "--json", str(out)]
    assert main([*argv, "--vehicle", "quadrotor"]) == 0
    report = json.loads(out.read_text())
    assert report["vehicle"] == "quadrotor" and report["n_contacts"] == 0
    assert report["max_tilt_deg"] > 0
    assert "max_tilt=" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--vehicle", "blimp"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--takeoff"])  # the point mass has no floor to start from
    assert exc.value.code == 2
    assert main([*argv, "--vehicle", "quadrotor", "--takeoff", "--trajectory"]) == 0
    flown = json.loads(out.read_text())["trajectory"]["qpos"]
    assert flown[0][2] == pytest.approx(quadrotor_radius())


def test_evaluate_dynamic_reports_the_quadrotor_figures():
    from learning.evaluation.harness import evaluate
    from learning.evaluation.planner_policies import LatticePlannerPolicy

    kwargs = {"robot_radius": quadrotor_radius()}
    report = evaluate(
        "mjpath/UavGrid-D4-v0", LatticePlannerPolicy("optimal"), trials=3, repeats=1,
        env_kwargs=kwargs, mode="dynamic", vehicle="quadrotor",
    )  # fmt: skip
    p = report.physics
    assert p["vehicle"] == "quadrotor" and p["n_trials"] == 3
    assert p["physics_found_path_rate"] == 1.0 and p["physics_collision_rate"] == 0.0
    assert p["mean_time_to_goal"] > 0 and 0 < p["max_max_tilt_deg"] < 60
    assert p["mean_saturation_fraction"] >= 0 and p["max_position_error"] < 0.05
    with pytest.raises(ValueError, match="vehicle"):
        evaluate(
            "mjpath/UavGrid-D4-v0", LatticePlannerPolicy("optimal"), trials=1, vehicle="quadrotor"
        )
