"""The arm's swept step rule (``swept_clearance``): a move is accepted only when its whole
straight joint motion is certified to keep the clearance from the boxes, not just its end."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sim  # noqa: F401  (registers the mjpath ids)
from learning.dqn.shaping import ArmGeodesicProgress
from sim.arm.reach_config import ARM_MOVES, ArmReachConfig
from sim.core.scene import Box

ENV_ID = "mjpath/ArmReachObstacles-v0"
TARGET = np.array([0.3, 0.0, 0.3])


def _grazing_scene(swept_clearance: float | None, mode: str = "kinematic"):
    """A 2 cm box where the end-effector passes halfway through action 0 (yaw +0.2 rad)
    from home: both ends of the move are free, its middle is in contact."""
    # (the 2 cm box is below the observation's box-size range: no env checker)
    env = gym.make(ENV_ID, n_boxes=1, delta=0.2, observe_blocked=True, mode=mode,
                   swept_clearance=swept_clearance, disable_env_checker=True)  # fmt: skip
    env.reset(seed=0)
    task = env.unwrapped.task
    q0 = task.home
    q1 = q0 + 0.2 * ARM_MOVES[0]
    middle = task.arm.ee_position(0.5 * (q0 + q1))
    task.set_scene((Box(tuple(middle), (0.02, 0.02, 0.02)),), TARGET)
    assert not task.arm.collides_arm(q0) and not task.arm.collides_arm(q1)
    assert task.arm.collides_arm(0.5 * (q0 + q1))  # the graze is real
    return env, task


def test_the_end_configuration_rule_lets_a_move_pass_through_a_box():
    env, task = _grazing_scene(None)
    assert task.blocked()[0] == 0.0
    _, _, _, _, info = env.step(0)
    assert not info["collision"]  # what the swept rule exists for


def test_the_swept_rule_refuses_the_move_that_passes_through_a_box():
    env, task = _grazing_scene(0.0)
    assert task.blocked()[0] == 1.0
    q_before = task.q.copy()
    _, reward, _, _, info = env.step(0)
    assert info["collision"] and np.array_equal(task.q, q_before)
    assert reward == -1.0  # eq. 3.3: a refused move is not closer


def test_in_dynamic_mode_the_swept_rule_vets_the_command_before_the_servos_move():
    env, task = _grazing_scene(0.0, mode="dynamic")
    ee_before = task.stepper.ee
    _, _, _, _, info = env.step(0)
    assert info["collision"] and np.array_equal(task.q, task.home)
    assert np.allclose(task.stepper.ee, ee_before, atol=1e-3)  # nothing was executed


def _sampled_clearance(task, q0: np.ndarray, q1: np.ndarray, samples: int = 25) -> float:
    return min(
        task.arm.clearance_boxes(q0 + s * (q1 - q0), 1.0) for s in np.linspace(0, 1, samples)
    )


def _near_box_moves(swept_clearance: float | None, seed: int = 3, steps: int = 400):
    """(clearance kept along each accepted move, sampled) for moves that end within 2 cm
    of a box, from random walks among 3 boxes that start next to a box."""
    env = gym.make(ENV_ID, delta=0.05, swept_clearance=swept_clearance)
    rng = np.random.default_rng(seed)
    kept = []
    env.reset(seed=seed)
    task = env.unwrapped.task
    for _ in range(steps):
        q0 = task.q.copy()
        # walk towards the nearest box: every other action, the move whose end is closest
        if rng.random() < 0.5:
            ends = [q0 + task.config.delta * m for m in ARM_MOVES]
            a = int(np.argmin([task.arm.clearance_boxes(q, 1.0) for q in ends]))
        else:
            a = int(rng.integers(8))
        _, _, term, trunc, info = env.step(a)
        if not (info["collision"] or info["out_of_limits"]):
            if task.arm.clearance_boxes(task.q, 1.0) < 0.02:
                kept.append(_sampled_clearance(task, q0, task.q))
        if term or trunc:
            env.reset()
    return np.array(kept)


def test_every_accepted_move_keeps_the_swept_clearance_along_its_motion():
    kept = _near_box_moves(0.01)
    assert len(kept) >= 20  # the walk does go next to boxes
    assert kept.min() >= 0.01 - 1e-9


def test_the_end_configuration_rule_accepts_moves_that_come_closer_than_that():
    # the sibling: the same walk without the swept rule has accepted moves that do not keep
    # 1 cm (or touch a box in between), so the check above can fail
    kept = _near_box_moves(None)
    assert len(kept) >= 20 and kept.min() < 0.01


def test_swept_clearance_must_be_non_negative():
    with pytest.raises(ValueError, match="swept_clearance"):
        ArmReachConfig(swept_clearance=-0.01)


def _expert_labels(swept_clearance: float | None) -> np.ndarray:
    """The geodesic expert's moves from home in the grazing scene, towards a target
    further along the yaw (so that action 0, through the box, is one of them)."""
    env = gym.make(ENV_ID, n_boxes=1, delta=0.2, reward_mode="progress", disable_env_checker=True,
                   swept_clearance=swept_clearance)  # fmt: skip
    env.reset(seed=0)
    task = env.unwrapped.task
    q1 = task.home + 0.2 * ARM_MOVES[0]
    middle = task.arm.ee_position(0.5 * (task.home + q1))
    target = task.arm.ee_position(task.home + 0.6 * ARM_MOVES[0])
    task.set_scene((Box(tuple(middle), (0.02, 0.02, 0.02)),), target)
    shaper = ArmGeodesicProgress()
    shaper.reset(env)
    return shaper.expert_actions()


def test_the_expert_labels_drop_the_moves_the_swept_rule_refuses():
    assert _expert_labels(None)[0]  # the lattice (end configurations) takes the graze
    assert not _expert_labels(0.0)[0]


def _home_clearances(swept_clearance: float | None, layouts: int = 300) -> np.ndarray:
    env = gym.make(ENV_ID, swept_clearance=swept_clearance)
    task = env.unwrapped.task
    out = []
    for k in range(layouts):
        env.reset(seed=k)
        out.append(task.arm.clearance_boxes(task.home, 0.05))
    return np.array(out)


def test_with_the_swept_rule_boxes_keep_the_clearance_from_the_start():
    assert _home_clearances(0.005).min() > 0.005


def test_without_it_some_layouts_put_a_box_within_that_of_the_start():
    # the sibling: contact-free draws alone leave starts from which the rule refuses every move
    assert _home_clearances(None).min() < 0.005


def test_from_a_start_inside_the_band_the_rule_lets_the_arm_out_and_not_deeper():
    # a scene file's start 3 mm under a box (random layouts never start inside 5 mm)
    env = gym.make(ENV_ID, n_boxes=1, swept_clearance=0.005, disable_env_checker=True)
    env.reset(seed=0)
    task = env.unwrapped.task
    tip = task.arm.ee_position(task.home)
    low, high = 0.0, 0.2  # the box's height above the tip for a 3 mm clearance, by bisection
    for _ in range(40):
        h = 0.5 * (low + high)
        task.set_scene((Box(tuple(tip + [0, 0, h]), (0.05, 0.05, 0.05)),), TARGET)
        low, high = (h, high) if task.arm.clearance_boxes(task.home, 1.0) < 0.003 else (low, h)
    c0 = task.arm.clearance_boxes(task.home, 1.0)
    assert 0 < c0 < 0.005
    flags = task.blocked()
    for a, move in enumerate(ARM_MOVES):
        c1 = task.arm.clearance_boxes(task.home + task.config.delta * move, 1.0)
        assert flags[a] == (0.0 if c1 > c0 else 1.0), (a, c0, c1)
    assert 0.0 in flags and 1.0 in flags  # some moves lead out, some in
