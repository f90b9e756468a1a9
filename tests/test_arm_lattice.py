"""The ArmReach joint lattice: its geometry agrees with MuJoCo, its distances with the env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sim  # noqa: F401  (registers the mjpath ids)
from learning.dqn.shaping import ArmGeodesicProgress, geodesic_progress
from sim.arm.lattice import MOVES, ArmLattice
from sim.arm.world import ArmWorld


@pytest.fixture(scope="module")
def lattice() -> ArmLattice:
    return ArmLattice(ArmWorld(), 0.05)


def _descent_action(lattice: ArmLattice, field: np.ndarray, q: np.ndarray) -> int:
    """The move to the lowest reachable distance of ``field`` from ``q``: an optimal action."""
    here = np.array(lattice.index(q))
    values = [
        field[tuple(n)] if np.all(n >= 0) and np.all(n < field.shape) and field[tuple(n)] >= 0
        else 10**9
        for n in here + MOVES
    ]  # fmt: skip
    return int(np.argmin(values))


def test_the_lattice_spans_the_joint_limits(lattice):
    arm = ArmWorld()
    assert lattice.shape == (125, 63, 101)
    first = lattice.home + 0.05 * lattice.low
    last = first + 0.05 * (np.array(lattice.shape) - 1)
    limits = arm.joint_limits
    assert np.all(first >= limits[:, 0] - 1e-9) and np.all(first - 0.05 < limits[:, 0])
    assert np.all(last <= limits[:, 1] + 1e-9) and np.all(last + 0.05 > limits[:, 1])
    assert lattice.index(lattice.home) == tuple(-lattice.low)


def test_positions_and_contacts_agree_with_mujoco_at_any_yaw(lattice):
    arm, rng = ArmWorld(), np.random.default_rng(1)
    for _ in range(300):
        index = tuple(int(rng.integers(n)) for n in lattice.shape)
        q = lattice.home + 0.05 * (lattice.low + np.array(index))
        np.testing.assert_allclose(lattice.ee[index], arm.ee_position(q), atol=1e-9)
        assert lattice.free[index] == (not arm.collides_arm(q))
    assert 0.5 < lattice.free.mean() < 1.0  # the floor blocks part of the lattice


def test_off_lattice_angles_are_refused(lattice):
    with pytest.raises(ValueError, match="not on the lattice"):
        lattice.index(lattice.home + 0.01)


def test_distances_satisfy_the_bellman_equation_of_shortest_paths(lattice):
    goal = ArmWorld().sample_reachable_goal(np.random.default_rng(2))
    dist = lattice.goal_distances(goal, 0.05)
    near = np.linalg.norm(lattice.ee - goal, axis=-1) < 0.05
    assert np.array_equal(dist == 0, near & lattice.free)
    assert np.all(dist[~lattice.free] == -1)
    rng = np.random.default_rng(3)
    for flat in rng.choice(np.flatnonzero(dist > 0), 200, replace=False):
        index = np.array(np.unravel_index(flat, lattice.shape))
        neighbours = [
            dist[tuple(n)]
            for n in index + MOVES
            if np.all(n >= 0) and np.all(n < lattice.shape) and lattice.free[tuple(n)]
        ]
        assert min(n for n in neighbours if n >= 0) == dist[tuple(index)] - 1


def test_descending_the_distances_in_the_env_reaches_the_goal_in_that_many_steps(lattice):
    env = gym.make("mjpath/ArmReach-v0", reward_mode="progress").unwrapped
    for seed in range(3):
        env.reset(seed=seed)
        dist = lattice.goal_distances(env.goal, env.sigma)
        start = dist[lattice.index(env.q)]
        shaper = geodesic_progress(env)
        shaper.reset(env)
        terms = []
        for _ in range(start):
            _, reward, terminated, _, info = env.step(_descent_action(lattice, dist, env.q))
            terms.append(shaper.reward(reward, info) - reward + info["reward_progress"])
        assert terminated and info["is_success"], seed
        np.testing.assert_allclose(terms, 1.0, atol=1e-9)
        assert len(terms) == start


def test_arm_geodesic_progress_needs_the_progress_mode():
    for env_id in ("mjpath/ArmReach-v0", "mjpath/ArmReachObstacles-v0"):
        with pytest.raises(ValueError, match="progress_potential"):
            ArmGeodesicProgress.check(gym.make(env_id))
        ArmGeodesicProgress.check(gym.make(env_id, reward_mode="progress"))  # accepted


def test_the_env_reports_the_optimal_steps_that_the_descent_takes(lattice):
    env = gym.make("mjpath/ArmReach-v0").unwrapped
    env.reset(seed=7)
    dist = lattice.goal_distances(env.goal, env.sigma)
    assert env.optimal_steps() == dist[lattice.index(env.home)] > 0
    # among boxes it is the box-aware lattice's: see
    # tests/test_arm_dynamic_env.py::test_optimal_steps_among_boxes_is_the_lattice_policy_length


class _Descent:
    """Greedy on the lattice distances: an optimal ArmReach policy."""

    name = "descent"

    def __init__(self, lattice: ArmLattice) -> None:
        self.lattice, self.envs, self.fields = lattice, {}, {}

    def reset(self, slot, env, obs, info):
        base = env.unwrapped
        self.envs[slot] = base
        self.fields[slot] = self.lattice.goal_distances(base.goal, base.sigma)

    def act(self, obs, slots):
        return np.array(
            [_descent_action(self.lattice, self.fields[s], self.envs[s].q) for s in slots]
        )


def test_evaluate_scores_arm_paths_against_the_lattice_optimum(lattice):
    from learning.evaluation.harness import evaluate

    report = evaluate("mjpath/ArmReach-v0", _Descent(lattice), trials=4, repeats=1, batch=2)
    assert report.found_path_rate == 1.0 and report.mean_path_ratio == pytest.approx(1.0)
