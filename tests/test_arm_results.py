"""The arm table's script: planner rows, a learned row from a checkpoint, and its checks."""

from __future__ import annotations

import numpy as np
import pytest

from learning.evaluation.arm_baselines import ArmSceneAgent
from learning.experiments.arm_results import run, segments_collide
from mjpath.cli import main as mjpath
from sim.arm.scene import check_arm_scene, random_arm_scene
from sim.core.scene import Box


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> str:
    """A 300-step arm policy among 3 boxes (the scenes' count): the plumbing, not the skill."""
    run_dir = tmp_path_factory.mktemp("armrun")
    assert mjpath(["train", "--preset", "thesis-c-t3", "--env", "mjpath/ArmReachObstacles-v0",
                   "--steps", "300", "--set", "learning_starts=100", "--eval-trials", "0",
                   "--no-progress", "--out", str(run_dir)]) == 0  # fmt: skip
    return str(run_dir / "checkpoint.safetensors")


def test_a_learned_row_is_scored_by_the_planners_checks(checkpoint):
    result = run(2, 0, {"learned": checkpoint}, planners=("lattice",))
    rows = result["rows"]
    assert list(rows) == ["lattice", "learned"]
    assert rows["lattice"]["found_path_rate"] == 1.0 and rows["lattice"]["collision_rate"] == 0.0
    assert rows["learned"].keys() == rows["lattice"].keys()
    # the learned row's figures are those of the agent's own paths, checked independently
    agent = ArmSceneAgent(checkpoint)
    found = collided = 0
    for k in range(2):
        scene = random_arm_scene(np.random.default_rng(k))
        arm = check_arm_scene(scene)
        path = agent.path(scene)
        found += np.linalg.norm(arm.ee_position(path[-1]) - scene.target) < scene.sigma
        collided += segments_collide(arm, path)
    assert rows["learned"]["found_path_rate"] == found / 2
    assert rows["learned"]["collision_rate"] == collided / 2


def test_the_fine_segment_check_sees_a_path_through_a_box():
    scene = random_arm_scene(np.random.default_rng(0))
    arm = check_arm_scene(scene)
    home = np.asarray(scene.start_q)
    far = home + np.array([0.6, -0.3, 0.3])
    assert not segments_collide(arm, np.array([home, home]))
    # the first box moved onto the end-effector halfway along home -> far
    halfway = arm.ee_position(0.5 * (home + far))
    arm.set_boxes((Box(tuple(halfway), (0.05, 0.05, 0.05)), *scene.boxes[1:]))
    assert not arm.collides_arm(home) and not arm.collides_arm(far)  # only the motion hits it
    assert segments_collide(arm, np.array([home, far]))
