"""``mjpath evaluate --planner`` on every env it applies to: the arm's lattice and OMPL
planners on ArmReach* (``--mode dynamic`` executes their joint paths with the servos),
the UAV's planners on UavGrid, A* on GridNav; elsewhere one line naming the choices."""

from __future__ import annotations

import json

import numpy as np
import pytest

from learning.env_ids import make_env
from learning.evaluation.arm_sampling import SAMPLING, ArmSamplingPlanner
from mjpath.cli import main as mjpath
from mjpath.commands.evaluate import PLANNERS, planner_policy

ENVS = (
    "mjpath/UavGrid-D1-v0",
    "mjpath/ArmReach-v0",
    "mjpath/ArmReachObstacles-v0",
    "mjpath/GridNav-v0",
)


@pytest.mark.parametrize("env_id", ENVS)
@pytest.mark.parametrize("name", PLANNERS)
def test_every_planner_is_a_policy_or_one_line_naming_the_choices(name, env_id):
    arm, uav = env_id.startswith("mjpath/ArmReach"), env_id.startswith("mjpath/UavGrid")
    applies = (
        (arm and (name in ("lattice", "optimal") or name.removesuffix("_smoothed") in SAMPLING))
        or (uav and name in ("astar", "optimal", "rrt_connect", "rrt_connect_smoothed", "rrt", "prm"))
        or (env_id.endswith("GridNav-v0") and name == "astar")
    )  # fmt: skip
    if applies:
        assert planner_policy(name, env_id) is not None
    else:
        with pytest.raises(ValueError, match=f"--planner {name}: "):
            planner_policy(name, env_id)


def test_the_lattice_among_boxes_in_dynamics(tmp_path, capsys):
    out = tmp_path / "lattice.json"
    argv = ["evaluate", "--planner", "lattice", "--env", "mjpath/ArmReachObstacles-v0", "--mode",
            "dynamic", "--trials", "2", "--repeats", "1", "--json", str(out)]  # fmt: skip
    assert mjpath(argv) == 0, capsys.readouterr().err
    report = json.loads(out.read_text())
    assert report["policy"] == "lattice" and report["found_path_rate"] == 1.0
    assert report["mean_path_ratio"] == 1.0  # the lattice optimum is its own yardstick
    assert report["physics"]["vehicle"] == "arm servos" and report["physics"]["n_trials"] == 2


def test_rrt_connect_among_boxes_plans_joint_paths_the_servos_execute(tmp_path, capsys):
    out = tmp_path / "rrt.json"
    argv = ["evaluate", "--planner", "rrt_connect", "--env", "mjpath/ArmReachObstacles-v0", "--mode",
            "dynamic", "--trials", "3", "--repeats", "1", "--json", str(out)]  # fmt: skip
    assert mjpath(argv) == 0, capsys.readouterr().err
    report = json.loads(out.read_text())
    assert report["policy"] == "rrt_connect" and report["found_path_rate"] > 0
    assert report["physics"]["n_trials"] == 3
    # one trial by hand: a joint path from home whose end is within sigma of the goal
    env = make_env("mjpath/ArmReachObstacles-v0")
    trial = ArmSamplingPlanner("rrt_connect").trial(env, 7)
    task = env.unwrapped.task
    path = np.asarray(trial.waypoints)
    assert trial.found and path.shape[1] == 3 and np.allclose(path[0], task.home)
    end = task.arm.ee_position(path[-1])
    assert np.linalg.norm(end - task.goal) < task.config.sigma
    env.close()
