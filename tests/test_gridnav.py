"""GridNav maps, features and env: the documented layout and the external dataset's."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from sim.envs.gridnav import GridNavEnv
from sim.gridnav.maps import (
    DOWN,
    LEFT,
    MOVES,
    RIGHT,
    UP,
    GridMap,
    GridNavSim,
    MapConfig,
    ObsSpec,
    maps_from_seeds,
    random_gridmap,
)
from tests.conftest import data_file

ENV_OPTIONS = [
    {},
    {"history": 3},
    {"view": 5, "goal_delta": False, "history": 3},
    {"history": 3, "visits": True},
    {"history": 2, "memory": 7},
]


def hand_map() -> GridMap:
    occ = np.zeros((10, 10), bool)
    occ[0, 1] = occ[1, 2] = occ[2, 0] = True
    return GridMap(occ, start=(0, 0), goal=(9, 9))


def check_trajectories(X, y, ids, view: int, goal_col: int | None, hist_col: int | None, k=3):
    """Invariants any correct feature layout must satisfy along a path.

    Centre cell free, the label's neighbour free, the goal delta moves opposite to
    the move, consecutive views overlap as the window shifted by the move (pins
    row-major order and UP = row - 1), and the history block shifts in the move.
    """
    r = view // 2
    v = X[:, : view * view].reshape(-1, view, view)
    assert np.all(v[:, r, r] == 0)
    nb = v[np.arange(len(y)), r + MOVES[y, 0], r + MOVES[y, 1]]
    assert np.all(nb == 0), "a label moves into an obstacle"
    same = ids[1:] == ids[:-1]
    for i in np.flatnonzero(same):
        dr, dc = MOVES[y[i]]
        if goal_col is not None:
            np.testing.assert_array_equal(
                X[i + 1, goal_col : goal_col + 2], X[i, goal_col : goal_col + 2] - [dr, dc]
            )
        a, b = v[i], v[i + 1]
        rows = slice(max(0, -dr), view - max(0, dr))
        cols = slice(max(0, -dc), view - max(0, dc))
        rows_a = slice(max(0, dr), view - max(0, -dr))
        cols_a = slice(max(0, dc), view - max(0, -dc))
        np.testing.assert_array_equal(b[rows, cols], a[rows_a, cols_a])
        if hist_col is not None:
            h = X[i, hist_col : hist_col + 4 * k]
            want = np.concatenate([h[4:], np.eye(4)[y[i]]])
            np.testing.assert_array_equal(X[i + 1, hist_col : hist_col + 4 * k], want)
    if goal_col is not None:  # the last move of each path lands on the goal
        last = np.r_[np.flatnonzero(~same), len(y) - 1]
        np.testing.assert_array_equal(X[last, goal_col : goal_col + 2], MOVES[y[last]])


def external(name):
    d = np.load(data_file(f"robot_navigation/{name}_training_dataset.npz"))
    ids = np.repeat(d["env_indices"], d["path_lengths"] - 1)
    return d["X_train"], d["y_train"].astype(np.int64), ids


def test_external_large_dataset_follows_our_convention():
    X, y, ids = external("large")
    assert X.shape[1] == ObsSpec().size == 11
    check_trajectories(X, y, ids, view=3, goal_col=9, hist_col=None)


def test_external_small_dataset_is_5x5_view_plus_three_actions():
    X, y, ids = external("small")
    spec = ObsSpec(view=5, goal_delta=False, history=3)
    assert X.shape[1] == spec.size == 37
    starts = np.r_[0, np.flatnonzero(ids[1:] != ids[:-1]) + 1]
    assert np.all(X[starts, 25:] == 0)  # no history before the first move
    check_trajectories(X, y, ids, view=5, goal_col=None, hist_col=25)


@pytest.mark.parametrize("spec", [ObsSpec(), ObsSpec(view=5, goal_delta=False, history=3)])
def test_our_expert_paths_satisfy_the_same_invariants(spec):
    from learning.imitation.gridnav.data import expert_dataset

    ds = expert_dataset(maps_from_seeds(np.arange(30)), spec)
    check_trajectories(
        ds.X,
        ds.y.astype(np.int64),
        ds.map_ids,
        spec.view,
        9 if spec.goal_delta else None,
        25 if spec.history else None,
    )


def test_features_of_a_hand_built_map_equal_the_documented_layout():
    sim = GridNavSim([hand_map()], ObsSpec(history=2, visits=True))
    x = sim.observe()[0]
    # row -1 is outside (1 1 1); row 0: outside, robot, obstacle (0,1); row 1: outside, free, free
    np.testing.assert_array_equal(x[:9], [1, 1, 1, 1, 0, 1, 1, 0, 0])
    np.testing.assert_array_equal(x[9:11], [9, 9])
    np.testing.assert_array_equal(x[11:19], 0)  # no history yet
    np.testing.assert_allclose(x[19:28], [0, 0, 0, 0, 1 / 3, 0, 0, 0, 0])
    sim.step(np.array([DOWN]))
    x = sim.observe()[0]
    np.testing.assert_array_equal(x[:9], [1, 0, 1, 1, 0, 0, 1, 1, 0])  # at (1, 0)
    np.testing.assert_array_equal(x[9:11], [8, 9])
    np.testing.assert_array_equal(x[11:19], [0, 0, 0, 0, 0, 1, 0, 0])
    np.testing.assert_allclose(x[19:28], [0, 1 / 3, 0, 0, 1 / 3, 0, 0, 0, 0])
    assert ObsSpec(history=2, visits=True).names()[9:12] == [
        "goal_drow",
        "goal_dcol",
        "act[t-2]=UP",
    ]


def test_memory_block_holds_only_seen_obstacles():
    spec = ObsSpec(memory=5)
    sim = GridNavSim([hand_map()], spec)
    x = sim.observe()[0]
    obst, seen = x[11:36].reshape(5, 5), x[36:61].reshape(5, 5)
    assert seen[1:4, 1:4].all() and seen.sum() == 9
    assert obst[2, 3] == 1 and obst[3, 4] == 0  # (0,1) seen; (1,2) not yet
    sim.step(np.array([DOWN]))
    obst = sim.observe()[0][11:36].reshape(5, 5)
    assert obst[3, 2] == 1 and obst[1, 3] == 1  # (2,0) now seen, (0,1) remembered
    assert obst[2, 4] == 0  # (1,2) is two columns away: never in view yet


def test_random_maps_meet_the_distribution():
    cfg = MapConfig()
    for seed in range(200):
        m = random_gridmap(np.random.default_rng(seed), cfg)
        assert 10 <= m.occupancy.sum() <= 40
        assert abs(m.start[0] - m.goal[0]) + abs(m.start[1] - m.goal[1]) >= 3
        assert np.isfinite(m.distance()[m.start])
    a, b = random_gridmap(np.random.default_rng(7)), random_gridmap(np.random.default_rng(7))
    assert a.occupancy.tobytes() == b.occupancy.tobytes() and a.start == b.start


@pytest.mark.parametrize("kwargs", ENV_OPTIONS)
def test_gymnasium_check_env_passes(kwargs):
    env = GridNavEnv(**kwargs)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (ObsSpec(**{k: v for k, v in kwargs.items()}).size,)


def test_env_refuses_and_counts_collisions_and_ends_at_goal():
    env = GridNavEnv(max_steps=30)
    env.reset(seed=0, options={"map": hand_map()})
    _, r, _, _, info = env.step(RIGHT)  # (0, 1) is an obstacle
    assert info["collision"] and info["pos"] == (0, 0) and info["collisions"] == 1
    assert info["optimal_steps"] == 18 and not info["is_success"]
    assert r == pytest.approx(-0.11) and sum(info["reward_terms"].values()) == pytest.approx(r)
    _, _, _, _, info = env.step(UP)  # off the grid
    assert info["collision"] and info["collisions"] == 2
    _, r, _, _, info = env.step(DOWN)
    assert not info["collision"] and info["pos"] == (1, 0) and r == pytest.approx(-0.01)
    _, _, _, _, info = env.step(DOWN)  # (2, 0) is an obstacle
    assert info["collision"] and info["pos"] == (1, 0) and info["steps"] == 4


def test_env_terminates_on_goal_and_truncates_at_max_steps():
    occ = np.zeros((10, 10), bool)
    env = GridNavEnv(max_steps=5)
    env.reset(options={"map": GridMap(occ, (0, 0), (0, 3))})
    for _ in range(2):
        *_, term, trunc, info = env.step(RIGHT)
        assert not term and not trunc
    _, r, term, trunc, info = env.step(RIGHT)
    assert term and not trunc and info["success"] and r == pytest.approx(0.99)
    env.reset(options={"map": GridMap(occ, (0, 0), (0, 3))})
    for i in range(5):
        *_, term, trunc, _ = env.step(LEFT)
        assert not term and trunc == (i == 4)


def test_same_seed_same_episode():
    a, b = GridNavEnv(history=3), GridNavEnv(history=3)
    oa, _ = a.reset(seed=42)
    ob, _ = b.reset(seed=42)
    np.testing.assert_array_equal(oa, ob)
    for act in [0, 1, 2, 3, 3, 1]:
        np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])


def test_registered_id_makes_this_env():
    import gymnasium as gym

    import sim.envs  # noqa: F401 -- registers the mjpath ids

    env = gym.make("mjpath/GridNav-v0", history=3)
    obs, _ = env.reset(seed=0)
    assert isinstance(env.unwrapped, GridNavEnv) and obs.shape == (23,)
