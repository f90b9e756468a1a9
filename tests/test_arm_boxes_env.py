"""ArmReachObstacles as ``best-c-boxes`` trains on it: box layouts kept for several goals,
the refused-move flags, and the geodesic potential on the bounded box lattice."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sim  # noqa: F401  (registers the mjpath ids)
from learning.dqn.shaping import geodesic_progress
from sim.arm.lattice import MOVES, bounded_box_lattice, lattice_for

ENV_ID = "mjpath/ArmReachObstacles-v0"


def _boxes_per_episode(env: gym.Env, episodes: int, seed: int = 0) -> list[tuple]:
    env.reset(seed=seed)
    out = [env.unwrapped.arm.boxes]
    for _ in range(episodes - 1):
        env.reset()
        out.append(env.unwrapped.arm.boxes)
    return out


def test_a_box_layout_serves_layout_episodes_goals_and_a_seeded_reset_draws_new_boxes():
    env = gym.make(ENV_ID, layout_episodes=3)
    boxes = _boxes_per_episode(env, 7)
    assert boxes[0] == boxes[1] == boxes[2] != boxes[3]
    assert boxes[3] == boxes[4] == boxes[5] != boxes[6]
    goals = set()
    env.reset(seed=5)
    first = env.unwrapped.arm.boxes
    for _ in range(2):
        goals.add(tuple(env.unwrapped.goal))
        env.reset()
        assert env.unwrapped.arm.boxes == first
    assert len(goals) == 2  # new goals on the same boxes
    env.reset(seed=6)
    assert env.unwrapped.arm.boxes != first  # seeded: new boxes whatever the count


def test_the_default_draws_new_boxes_every_episode():
    boxes = _boxes_per_episode(gym.make(ENV_ID), 4)
    assert len(set(boxes)) == 4


def _refused(seed: int, steps: list[int], action: int) -> bool:
    env = gym.make(ENV_ID, observe_blocked=True)
    env.reset(seed=seed)
    for a in steps:
        env.step(a)
    _, _, _, _, info = env.step(action)
    return bool(info["collision"] or info["out_of_limits"])


def test_the_blocked_flags_say_which_moves_the_step_rule_refuses():
    env = gym.make(ENV_ID, observe_blocked=True)
    rng = np.random.default_rng(0)
    seen = set()
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        steps: list[int] = []
        for _ in range(60):  # a random walk until a move is blocked, or 60 moves
            flags = obs[-8:]
            if flags.any():
                break
            a = int(rng.integers(8))
            obs, *_ = env.step(a)
            steps.append(a)
        flags = obs[-8:]
        for a in range(8):
            assert bool(flags[a]) == _refused(seed, steps, a), (seed, a)
            seen.add(bool(flags[a]))
    assert seen == {True, False}  # both answers were checked


def test_optimistic_and_conservative_box_lattices_bracket_mujoco():
    """Optimistic free holds every MuJoCo-free point, conservative free only MuJoCo-free
    ones; the points the optimistic one removes are in contact in MuJoCo, though the
    obstacle-free lattice calls them free (the check sees a lattice that ignores boxes)."""
    env = gym.make(ENV_ID).unwrapped
    rng = np.random.default_rng(1)
    removed_checked = 0
    for seed in range(2):
        env.reset(seed=seed)
        arm = env.arm
        optimistic = bounded_box_lattice(arm, 0.05)
        conservative = bounded_box_lattice(arm, 0.05, optimistic=False)
        boxes = arm.boxes
        arm.set_boxes(())  # lattice_for holds obstacle-free lattices only
        plain = lattice_for(arm, 0.05)
        arm.set_boxes(boxes)
        assert np.all(conservative.free <= optimistic.free)
        assert np.all(optimistic.free <= plain.free)
        removed = np.argwhere(plain.free & ~optimistic.free)
        band = np.argwhere(optimistic.free & ~conservative.free)
        for idx in (*removed[rng.choice(len(removed), 60)], *band[rng.choice(len(band), 60)]):
            q = optimistic.q_of(tuple(idx))
            contact = arm.collides_arm(q)
            assert contact or optimistic.free[tuple(idx)]  # never drops a free point
            assert not (conservative.free[tuple(idx)] and contact)
        for idx in removed[rng.choice(len(removed), 60)]:
            assert arm.collides_arm(optimistic.q_of(tuple(idx)))
            removed_checked += 1
    assert removed_checked == 120


def test_the_geodesic_potential_among_boxes_is_built_once_per_layout_and_pays_unit_steps():
    env = gym.make(ENV_ID, reward_mode="progress", layout_episodes=2)
    shaper = geodesic_progress(env)
    env.reset(seed=3)
    shaper.reset(env)
    first = shaper._lattice
    terms = []
    for _ in range(40):
        _, reward, term, trunc, info = env.step(env.action_space.sample())
        terms.append(shaper.reward(reward, info) - reward + info["reward_progress"])
        if term or trunc:
            break
    assert set(np.round(terms, 9)) <= {-1.0, 0.0, 1.0} and any(t != 0 for t in terms)
    env.reset()
    shaper.reset(env)
    assert shaper._lattice is first  # the same boxes: the same lattice
    env.reset()
    shaper.reset(env)
    assert shaper._lattice is not first


@pytest.mark.parametrize("name", ["blocked", "boxes"])
def test_the_observation_sections_add_up(name):
    env = gym.make(ENV_ID, observe_blocked=True, observe_joints=True).unwrapped
    obs, _ = env.reset(seed=0)
    sections = dict(env.task.sections)
    assert sum(sections.values()) == obs.shape[0] == env.observation_space.shape[0]
    assert name in sections
    assert MOVES.shape[0] == sections["blocked"]


def test_the_expert_labels_are_the_moves_one_step_down_the_potential():
    """Following a labelled move lowers the lattice distance by one each step and reaches the
    goal in that many steps; every unlabelled move does not lower it."""
    env = gym.make(ENV_ID, reward_mode="progress")
    shaper = geodesic_progress(env)
    reached = 0
    for seed in range(3):
        env.reset(seed=seed)
        shaper.reset(env)
        base, lattice, field = env.unwrapped, shaper._lattice, shaper._field
        start = int(field[lattice.index(base.q)])
        assert start > 0
        for _ in range(start):
            labels = shaper.expert_actions()
            here = np.array(lattice.index(base.q))
            d = field[tuple(here)]
            for a, move in enumerate(MOVES):
                t = here + move
                inside = np.all(t >= 0) and np.all(t < field.shape)
                assert labels[a] == (inside and field[tuple(t)] == d - 1)
            assert labels.any()
            _, _, term, _, info = env.step(int(np.flatnonzero(labels)[0]))
            if info["collision"]:  # a band point the bounds let through: MuJoCo refuses
                break
            assert field[lattice.index(base.q)] == d - 1
        else:
            assert term and info["is_success"] and not shaper.expert_actions().any()
            reached += 1
    assert reached >= 2
