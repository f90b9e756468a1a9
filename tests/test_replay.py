"""Flying paths in MuJoCo dynamics: clean flights, real contacts, determinism, goldens, CLI."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from sim.core.mjutil import MujocoWarning
from sim.core.scene import Cylinder, Scene, save_scene, scene_from_dict
from sim.core.world import World
from sim.flight.loop import OnWarning, ReplayError, polyline_distance
from sim.flight.reliability import evaluate_paths
from sim.flight.replay import ReplayConfig, replay
from sim.uav.control import UavControlConfig
from tests.golden_cases import d4_hand_case

REPO = Path(__file__).resolve().parents[1]
GOLDEN = REPO / "tests" / "golden" / "replay_d4.npz"


D4 = d4_hand_case

#: aggressive enough that the motors saturate (m * 40 m/s^2 = 20 N > 10 N) and the
#: UAV overshoots corners: the reference is infeasible on purpose
AGGRESSIVE = ReplayConfig(
    control=UavControlConfig(kp=8.0, kd=1.5, max_speed=5.0, max_accel=40.0, speed_limit=8.0)
)


def narrow_gap_case() -> tuple[Scene, np.ndarray]:
    """Two 3 m cylinders 0.16 m apart (3 cm to spare each side of the 0.1 m UAV) and a
    path that turns 90 degrees just before the gap."""
    scene = Scene(
        (3.0, 3.0, 3.0),
        0.1,
        (0.0, 0.5, 1.5),
        (3.0, 2.5, 1.5),
        (Cylinder((1.12, 1.5, 1.5), 0.3, 3.0), Cylinder((1.88, 1.5, 1.5), 0.3, 3.0)),
        0.05,
        name="narrow-gap",
    )
    path = np.array([[0.0, 0.5, 1.5], [1.5, 0.5, 1.5], [1.5, 2.5, 1.5], [3.0, 2.5, 1.5]])
    return scene, path


@pytest.fixture(scope="module")
def d4():
    scene, path = D4()
    world = World(scene)
    for a, b in itertools.pairwise(path):
        assert world.segment_free(a, b), "the hand-made path must be free"
    return scene, path, world


def test_smooth_d4_path_reaches_goal_without_contact(d4):
    scene, path, world = d4
    report = replay(scene, path, world=world)
    assert report.reached_goal
    assert report.contacts == ()
    assert 0 < report.time_to_goal <= report.sim_time
    assert report.max_deviation < 0.01  # 1 cm of the planned polyline
    assert report.rms_deviation < report.max_deviation
    assert report.min_clearance > 0.1  # the path keeps >= ~0.18 m from the cylinders
    assert report.warnings == {}
    assert report.qpos.shape == report.qvel.shape == report.ctrl.shape == (len(report.t), 3)
    np.testing.assert_allclose(report.qpos[0], scene.start)
    np.testing.assert_array_less(np.abs(report.ctrl), 10.0 + 1e-9)


def test_narrow_gap_is_clean_at_default_speed_and_collides_when_flown_aggressively():
    scene, path = narrow_gap_case()
    world = World(scene)
    assert all(world.segment_free(a, b) for a, b in itertools.pairwise(path))
    clean = replay(scene, path, world=world)
    assert clean.reached_goal and not clean.collided
    assert 0 < clean.min_clearance < 0.035
    fast = replay(scene, path, AGGRESSIVE, world=world)
    assert fast.collided
    assert fast.min_clearance < 0
    assert {c.geom1 for c in fast.contacts} | {c.geom2 for c in fast.contacts} >= {"uav_collision"}
    assert all(c.depth > 0 for c in fast.contacts)
    assert fast.max_deviation > clean.max_deviation * 10


def test_replay_is_deterministic(d4):
    scene, path, world = d4
    a = replay(scene, path, world=world)
    b = replay(scene, path)  # a fresh World gives the same bytes
    for key in ("t", "qpos", "qvel", "ctrl"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_replay_matches_golden_trajectory():
    """Regenerate on purpose only: ``python scripts/regen_goldens.py``."""
    golden = np.load(GOLDEN)
    scene = scene_from_dict(json.loads(str(golden["scene_json"])))
    report = replay(scene, golden["path"])
    stride = int(golden["stride"])
    assert len(report.t) == int(golden["n_steps"])
    for key in ("t", "qpos", "qvel", "ctrl"):
        np.testing.assert_allclose(getattr(report, key)[::stride], golden[key], rtol=0, atol=1e-9)


def test_polyline_distance_known_values():
    poly = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    pts = np.array([[0.5, 0.2, 0], [2.0, 0.5, 0], [-1.0, 0, 0], [1.0, 0.5, 0.3]])
    np.testing.assert_allclose(polyline_distance(pts, poly), [0.2, 1.0, 1.0, 0.3])


def test_evaluate_paths_counts_found_and_collided():
    scene, path = narrow_gap_case()
    world = World(scene)
    clean = evaluate_paths([(scene, path), (scene, None)], world=world)
    assert clean.n_trials == 2
    assert clean.physics_found_path_rate == 0.5
    assert clean.physics_collision_rate == 0.0
    assert clean.summaries[1] is None
    fast = evaluate_paths([(scene, path)], AGGRESSIVE, world=world)
    assert fast.physics_found_path_rate == 0.0 and fast.physics_collision_rate == 1.0
    json.dumps(fast.to_dict())  # JSON-ready


def test_bad_paths_are_refused(d4):
    scene, path, world = d4
    with pytest.raises(ReplayError, match="first waypoint"):
        replay(scene, path[1:], world=world)
    with pytest.raises(ReplayError, match=r"\(N, 3\)"):
        replay(scene, path[:, :2], world=world)
    with pytest.raises(ReplayError, match="finite"):
        replay(scene, np.array([scene.start, [np.nan, 0, 0]]), world=world)


def test_warnings_are_recorded_not_raised_when_asked():
    # motors geared 1e12: the controller's first command accelerates the 0.5 kg UAV past
    # MuJoCo's 1e10 bound, so mjWARN_BADQACC fires and MuJoCo resets the state
    scene, path = D4()
    world = World(scene)
    world.model.actuator_gear[:, 0] = 1e12
    with pytest.raises(MujocoWarning, match="mjWARN_BADQACC"):
        replay(scene, path, world=world)  # RAISE, the default
    report = replay(scene, path, ReplayConfig(on_warning=OnWarning.RECORD), world=world)
    assert report.warnings.get("mjWARN_BADQACC", 0) >= 1
    assert not report.reached_goal  # stopped at the first NaN step, as documented
    assert len(report.t) <= 52 and np.isfinite(report.qpos).all()
    clean = replay(scene, path, ReplayConfig(on_warning=OnWarning.RECORD), world=World(scene))
    assert clean.warnings == {} and clean.reached_goal  # the same path flies clean at gear 1


def _path_json(tmp_path: Path, scene: Scene, path: np.ndarray, **extra) -> Path:
    payload = {
        "waypoints": path.tolist(),
        "planner": "hand",
        "success": True,
        "cost": 1.0,
        "time_s": 0.0,
        "settings": {},
        "scene_sha256": scene.digest(),
        **extra,
    }
    out = tmp_path / "p.json"
    out.write_text(json.dumps(payload))
    return out


def test_replay_cli_writes_report_and_refuses_bad_input(tmp_path, d4, capsys):
    scene, path, _ = d4
    from mjpath.commands.replay import main

    scene_file = tmp_path / "s.json"
    save_scene(scene, scene_file)
    path_file = _path_json(tmp_path, scene, path)
    out = tmp_path / "r.json"
    assert main(["--scene", str(scene_file), "--path", str(path_file), "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["reached_goal"] is True and report["n_contacts"] == 0
    assert "reached_goal=True" in capsys.readouterr().out

    bad_out = tmp_path / "never.json"
    path_file.write_text(json.dumps({"waypoints": [[0, 0]]}))
    assert main(["--scene", str(scene_file), "--path", str(path_file), "--json", str(bad_out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("mjpath replay: error:") and err.count("\n") == 1
    assert not bad_out.exists()
    assert not list(tmp_path.glob(".*tmp"))
