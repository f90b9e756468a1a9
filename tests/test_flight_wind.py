"""Wind on replayed flights (sim.flight.wind; mjpath replay --wind): the force is the
drag of the gusts, the model is left as found, gusts deflect a flight, seeds repeat."""

from __future__ import annotations

import numpy as np
import pytest

from sim.core.world import World
from sim.flight.replay import ReplayConfig, replay
from sim.flight.wind import FlightWind
from sim.sensing.wind import POINT_DRAG, QUADROTOR_DRAG
from tests.test_replay import narrow_gap_case

OPEN_PATH = np.array([[0.0, 0.5, 1.5], [1.5, 0.5, 1.5], [1.5, 2.5, 1.5], [3.0, 2.5, 1.5]])


@pytest.fixture(scope="module")
def open_case():
    scene, _ = narrow_gap_case()
    scene = scene.__class__(scene.workspace, scene.delta, scene.start, scene.goal, (),
                            scene.robot_radius, name="open")  # fmt: skip
    return scene, World(scene)


def test_the_applied_force_is_the_drag_of_the_gusts_and_the_model_is_restored(
    open_case, monkeypatch
):
    scene, world = open_case
    damping = world.model.dof_damping.copy()
    seen = []
    original = FlightWind.before_step

    def record(self, step, data):
        original(self, step, data)
        seen.append((data.xfrc_applied[self.body, :3].copy(), self.process.velocity.copy(),
                     world.model.dof_damping[self.dofs].copy()))  # fmt: skip

    monkeypatch.setattr(FlightWind, "before_step", record)
    replay(scene, OPEN_PATH, ReplayConfig(wind=3.0, wind_seed=1), world=world)
    forces = np.array([f for f, _, _ in seen])
    assert np.allclose(forces, [POINT_DRAG * w for _, w, _ in seen])
    assert np.all(np.array([d for _, _, d in seen]) == POINT_DRAG)
    # held over 0.1 s (50 steps of 2 ms), then the gust moves on
    assert np.allclose(forces[1:50], forces[0]) and not np.allclose(forces[50], forces[0])
    assert np.array_equal(world.model.dof_damping, damping)  # put back for the next flight
    assert not world.data.xfrc_applied.any()


def test_gusts_deflect_a_flight_and_a_seed_repeats(open_case):
    scene, world = open_case
    still = replay(scene, OPEN_PATH, ReplayConfig(), world=world)
    zero = replay(scene, OPEN_PATH, ReplayConfig(wind=0.0, wind_seed=5), world=world)
    assert np.array_equal(still.qpos, zero.qpos)  # wind 0 is still air, bit for bit
    a = replay(scene, OPEN_PATH, ReplayConfig(wind=4.0, wind_seed=1), world=world)
    b = replay(scene, OPEN_PATH, ReplayConfig(wind=4.0, wind_seed=1), world=world)
    c = replay(scene, OPEN_PATH, ReplayConfig(wind=4.0, wind_seed=2), world=world)
    assert np.array_equal(a.qpos, b.qpos) and not np.array_equal(a.qpos, c.qpos)
    assert a.max_deviation > still.max_deviation + 0.01


def test_the_quadrotor_feels_its_own_drag(open_case, monkeypatch):
    scene, world = open_case
    coefficients = []
    original = FlightWind.start

    def record(self, model, data):
        coefficients.append(self.coefficient)
        original(self, model, data)

    monkeypatch.setattr(FlightWind, "start", record)
    still = replay(scene, OPEN_PATH, ReplayConfig(), world=world, vehicle="quadrotor")
    gusty = replay(scene, OPEN_PATH, ReplayConfig(wind=4.0), world=world, vehicle="quadrotor")
    assert coefficients == [QUADROTOR_DRAG]
    assert not np.array_equal(still.qpos, gusty.qpos)


def test_a_negative_wind_is_refused_naming_the_field(capsys):
    from mjpath.cli import main as mjpath
    from sim.flight.reliability import evaluate_paths

    with pytest.raises(ValueError, match="wind"):
        ReplayConfig(wind=-1.0)
    with pytest.raises(ValueError, match="wind"):
        evaluate_paths([], wind=float("nan"))
    argv = ["evaluate", "--planner", "astar", "--env", "mjpath/UavGrid-D4-v0", "--trials", "2",
            "--repeats", "1", "--mode", "dynamic", "--wind", "-2"]  # fmt: skip
    assert mjpath(argv) == 1
    err = capsys.readouterr().err
    assert "wind" in err and "Traceback" not in err and len(err.splitlines()) == 1
    assert mjpath(argv[:-4] + ["--wind", "2"]) == 1  # wind without --mode dynamic


def test_the_reliability_harness_flies_in_the_wind(tmp_path):
    import json

    from mjpath.cli import main as mjpath

    argv = ["evaluate", "--planner", "astar", "--env", "mjpath/UavGrid-D4-v0", "--trials", "4",
            "--repeats", "1", "--mode", "dynamic"]  # fmt: skip
    for wind in ("0", "4"):
        assert mjpath([*argv, "--wind", wind, "--json", str(tmp_path / f"w{wind}.json")]) == 0
    still, gusty = (json.loads((tmp_path / f"w{w}.json").read_text())["physics"] for w in "04")
    assert (still["wind"], gusty["wind"]) == (0.0, 4.0)
    del still["wind"], gusty["wind"]
    assert still != gusty  # the same paths, flown otherwise
