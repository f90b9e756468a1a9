"""The arm's repaired geodesic potential (``geodesic_repair``): the optimistic lattice behind
the potential drops the moves the env's step rule refuses where the arm is, so the potential's
descent (and the expert labels) never point at a refused move."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sim  # noqa: F401  (registers the mjpath ids)
from learning.dqn.config import DQNConfig, validate_config
from learning.dqn.shaping import ArmGeodesicProgress, geodesic_progress
from sim.arm.lattice import MOVES, ArmLattice
from sim.arm.world import ArmWorld

ENV_ID = "mjpath/ArmReachObstacles-v0"
KWARGS = dict(delta=0.05, observe_blocked=True, reward_mode="progress", swept_clearance=0.005)


@pytest.fixture(scope="module")
def small_lattice() -> ArmLattice:
    return ArmLattice(ArmWorld(), 0.25)  # 26 x 13 x 21 points: a search is instant


def test_an_explicit_edge_table_gives_the_same_distances(small_lattice):
    goal = small_lattice.ee[3, 6, 10]
    edges = small_lattice.with_edges()
    assert small_lattice.legal is None and edges.legal is not None
    assert np.array_equal(
        edges.goal_distances(goal, 0.05), small_lattice.goal_distances(goal, 0.05)
    )


def test_forbidding_a_descent_changes_the_distances_both_ways(small_lattice):
    goal = small_lattice.ee[3, 6, 10]
    edges = small_lattice.with_edges()
    field = edges.goal_distances(goal, 0.05)
    here = tuple(int(v) for v in np.argwhere(field == 2)[0])
    downhill = [a for a in range(8) if edges.move_legal(here, a)
                and field[tuple(np.array(here) + MOVES[a])] == 1]  # fmt: skip
    assert edges.forbid(here, np.array(downhill)) == len(downhill)
    assert edges.forbid(here, np.array(downhill)) == 0  # already gone
    for a in downhill:  # and the reverse moves into `here`
        assert not edges.move_legal(tuple(np.array(here) + MOVES[a]), a ^ 1)
    after = edges.goal_distances(goal, 0.05)
    assert after[here] > 2 or after[here] == -1  # the search no longer takes those edges
    assert np.array_equal(small_lattice.goal_distances(goal, 0.05), field)  # original untouched


def test_forbid_needs_an_explicit_table(small_lattice):
    with pytest.raises(ValueError, match="with_edges"):
        small_lattice.forbid((0, 0, 0), np.array([0]))


def _walk(repair: bool, episodes: int = 6, seed: int = 0) -> tuple[int, int, int, int]:
    """Follow the potential's expert moves (a random move one time in five) among boxes.

    Returns (states the walk meets with the goal a move or more away on the field, of them
    those where no move the env accepts goes one step down the field, states whose expert
    labels are empty or hold a refused move, field searches)."""
    env = gym.make(ENV_ID, **KWARGS)
    shaper = ArmGeodesicProgress(repair=repair)
    rng = np.random.default_rng(seed)
    task = env.unwrapped.task
    states = trapped = wrong_labels = 0
    for episode in range(episodes):
        env.reset(seed=episode)
        shaper.reset(env)
        for _ in range(120):
            field, expert = shaper.field, shaper.expert_actions()
            if field is not None and field[shaper.index] > 0:
                states += 1
                target = np.array(shaper.index) + MOVES
                inside = ((target >= 0) & (target < field.shape)).all(axis=1)
                t = np.clip(target, 0, np.array(field.shape) - 1)
                down = inside & (field[t[:, 0], t[:, 1], t[:, 2]] == field[shaper.index] - 1)
                accepted = task.blocked() == 0
                trapped += not (down & accepted).any()
                wrong_labels += not expert.any() or bool((expert & ~accepted).any())
            if expert.any() and rng.random() > 0.2:
                action = int(rng.choice(np.flatnonzero(expert)))
            else:
                action = int(rng.integers(8))
            _, reward, term, trunc, info = env.step(action)
            shaper.reward(reward, info)
            if term or trunc:
                break
    return states, trapped, wrong_labels, shaper.searches


@pytest.fixture(scope="module")
def walks() -> dict[bool, tuple[int, int, int, int]]:
    return {repair: _walk(repair) for repair in (False, True)}


def test_the_repaired_potential_always_descends_through_a_move_the_env_accepts(walks):
    states, trapped, wrong_labels, searches = walks[True]
    assert states > 200
    assert trapped == 0 and wrong_labels == 0
    assert searches > 6  # it did repair: more searches than the one per episode


def test_the_lattice_as_built_leaves_traps_next_to_boxes(walks):
    # the sibling: the same walk on the unrepaired potential meets points whose every
    # descent the swept rule refuses (the 2-cycles' cause), and labels left empty there
    _, trapped, wrong_labels, searches = walks[False]
    assert trapped > 0 and wrong_labels > 0 and searches == 6


def test_a_point_whose_descents_were_dropped_earlier_is_searched_again():
    # edges dropped without a search (as the reverse moves of a visit next door) leave the
    # field's descent from a point illegal; arriving there must search again even though
    # nothing new is refused there
    env = gym.make(ENV_ID, **KWARGS)
    env.reset(seed=1)
    shaper = ArmGeodesicProgress(repair=True)
    shaper.reset(env)
    here = shaper.index
    assert not env.unwrapped.task.blocked().any()  # home: the env refuses no move
    downhill = np.flatnonzero(shaper.expert_actions())
    assert downhill.size and shaper.field[here] > 0
    shaper._lattice.forbid(here, downhill)  # the stand-in for the earlier visits
    searches = shaper.searches
    shaper._repair_here()  # what a step that arrives here runs
    assert shaper.searches == searches + 1
    assert shaper.expert_actions().any()  # a descent again, on the new field


def test_repair_is_off_by_default_and_for_the_arm_only():
    assert DQNConfig().geodesic_repair is False
    uav = gym.make("mjpath/UavGrid-D4-v0", reward_mode="progress")
    with pytest.raises(ValueError, match="geodesic_repair"):
        geodesic_progress(uav, repair=True)
    with pytest.raises(ValueError, match="geodesic_repair needs progress_potential"):
        validate_config(DQNConfig(env_id=ENV_ID, geodesic_repair=True), 300)
