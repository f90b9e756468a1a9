"""ArmReach in mode="dynamic": the servos execute each increment; contacts are collisions."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sim.envs  # noqa: F401  (registers the ids)
from learning.evaluation.arm_baselines import ArmLatticePolicy
from learning.evaluation.harness import evaluate
from sim.core.scene import Box


def _env(mode: str, **kw):
    return gym.make("mjpath/ArmReach-v0", mode=mode, **kw).unwrapped


def test_dynamic_episode_follows_the_kinematic_one():
    """The lattice optimum reaches the goal in both modes; the physical end-effector ends
    within a few mm of the kinematic one (the servos settle inside step_time)."""
    ends = {}
    for mode in ("kinematic", "dynamic"):
        env = _env(mode)
        env.reset(seed=3)
        policy = ArmLatticePolicy()
        policy.reset(0, env, None, {})
        info = {}
        for _ in range(300):
            _, _, term, trunc, info = env.step(int(policy.act(None, np.array([0]))[0]))
            if term or trunc:
                break
        assert info["is_success"] and info["collisions"] == 0
        ends[mode] = env.task.ee.copy()
    assert np.linalg.norm(ends["dynamic"] - ends["kinematic"]) < 0.01


def _push_into_box(mode: str, away: bool) -> int:
    """Drive the yaw towards (or away from) a box placed beside the end-effector."""
    env = gym.make("mjpath/ArmReachObstacles-v0", mode=mode).unwrapped
    env.reset(seed=0)
    task = env.task
    ee = task.ee
    r, z = float(np.hypot(ee[0], ee[1])), float(ee[2])
    angle = -0.25 if away else 0.25
    box = Box((r * np.cos(angle), r * np.sin(angle), z), (0.06, 0.06, 0.06))
    task.arm.set_boxes((box,))  # the stepper shares the model: the box is live at once
    action = 0  # +yaw: into the box at +0.25 rad, away from the one at -0.25 rad
    collisions = 0
    for _ in range(10):
        _, _, _, _, info = env.step(action)
        collisions = info["collisions"]
    return collisions


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_a_box_in_the_way_is_a_collision(mode):
    assert _push_into_box(mode, away=False) > 0


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_moving_away_from_the_box_is_not(mode):
    assert _push_into_box(mode, away=True) == 0


def test_dynamic_mode_is_deterministic():
    traces = []
    for _ in range(2):
        env = _env("dynamic")
        env.reset(seed=1)
        out = [env.step(a)[0] for a in (0, 2, 4, 6, 1, 3)]
        traces.append(np.array(out).tobytes())
    assert traces[0] == traces[1]


def test_bad_mode_is_refused():
    with pytest.raises(ValueError, match="mode"):
        _env("teleport")


def test_evaluate_dynamic_reports_physics_keys_for_the_arm():
    report = evaluate("mjpath/ArmReach-v0", ArmLatticePolicy(), trials=4, repeats=1, mode="dynamic")
    assert report.found_path_rate == 1.0 and report.mean_path_ratio == pytest.approx(1.0)
    physics = report.physics
    assert physics["n_trials"] == 4
    assert physics["physics_found_path_rate"] == 1.0 and physics["physics_collision_rate"] == 0.0


def test_optimal_steps_among_boxes_is_the_lattice_policy_length():
    """The path-ratio yardstick works among boxes: the box-aware lattice's fewest moves,
    which the lattice policy plays without a refused move."""
    env = gym.make("mjpath/ArmReachObstacles-v0", delta=0.1).unwrapped
    env.reset(seed=2)
    optimal = env.optimal_steps()
    assert optimal > 0
    policy = ArmLatticePolicy()
    policy.reset(0, env, None, {})
    steps, info = 0, {}
    while True:
        _, _, term, trunc, info = env.step(int(policy.act(None, np.array([0]))[0]))
        steps += 1
        if term or trunc:
            break
    assert info["is_success"] and info["collisions"] == 0 and steps == optimal


def test_evaluate_mode_dynamic_on_the_arm_prints_its_physics_line(capsys):
    """The CLI end to end (its physics line once read a UAV-only key and crashed)."""
    from mjpath.cli import main as mjpath

    code = mjpath(["evaluate", "--env", "mjpath/ArmReach-v0", "--planner", "optimal",
                   "--trials", "2", "--repeats", "1", "--mode", "dynamic"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "physics (arm servos): found 100.0%, collisions 0.0%, time to goal" in out
