"""OMPL-backed sampling planners: valid paths, reproducible seeds, clean failures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.sampling import SamplingConfig, SamplingPlanner, plan
from planners.smoothing import densify

RES = 0.01  # motion-check resolution (m)
MARGIN = RES / 2  # inflation that makes a RES-sampled check exact for the true obstacles

CIRCLES = [(0.5, 0.5, 0.2), (0.25, 0.75, 0.12), (0.75, 0.25, 0.12)]  # x, y, r (m)
BOXES = [((0.45, 0.0, 0.0), (0.55, 0.7, 1.0)), ((0.2, 0.5, 0.3), (0.35, 0.9, 0.7))]  # lo, hi


def circles_free(p: np.ndarray, margin: float = 0.0) -> np.ndarray:
    p = np.atleast_2d(p)
    ok = np.ones(len(p), bool)
    for cx, cy, r in CIRCLES:
        ok &= np.hypot(p[:, 0] - cx, p[:, 1] - cy) > r + margin
    return ok


def boxes_free(p: np.ndarray, margin: float = 0.0) -> np.ndarray:
    p = np.atleast_2d(p)
    ok = np.ones(len(p), bool)
    for lo, hi in BOXES:
        inside = np.all((p > np.array(lo) - margin) & (p < np.array(hi) + margin), axis=1)
        ok &= ~inside
    return ok


def valid_2d(x: np.ndarray) -> bool:
    # scalar math: this runs once per OMPL state check
    return all(math.hypot(x[0] - cx, x[1] - cy) > r + MARGIN for cx, cy, r in CIRCLES)


def valid_3d(x: np.ndarray) -> bool:
    for lo, hi in BOXES:
        if all(lo[i] - MARGIN < x[i] < hi[i] + MARGIN for i in range(3)):
            return False
    return True


WORLDS = {
    "2d": (np.array([[0.0, 1.0]] * 2), valid_2d, circles_free, (0.05, 0.05), (0.95, 0.95)),
    "3d": (np.array([[0.0, 1.0]] * 3), valid_3d, boxes_free, (0.1, 0.1, 0.5), (0.9, 0.1, 0.5)),
}
CONFIG = SamplingConfig(resolution=RES, max_iterations=1500, time_limit_s=20.0)


@pytest.mark.parametrize("world", sorted(WORLDS))
@pytest.mark.parametrize("planner", list(SamplingPlanner))
def test_path_valid_and_seed_reproducible(planner, world):
    bounds, valid, true_free, start, goal = WORLDS[world]
    res = plan(planner, bounds, valid, start, goal, seed=11, config=CONFIG)
    assert res.success, res.settings
    assert res.settings["stopped_by"] != "time"
    np.testing.assert_array_equal(res.path[0], start)
    np.testing.assert_array_equal(res.path[-1], goal)
    dense = densify(res.path, 0.001)  # 1 mm re-check against the true obstacles
    assert true_free(dense).all()
    assert np.all((dense >= bounds[:, 0]) & (dense <= bounds[:, 1]))
    assert res.cost == pytest.approx(res.length)
    assert res.cost >= np.linalg.norm(np.subtract(goal, start))
    again = plan(planner, bounds, valid, start, goal, seed=11, config=CONFIG)
    np.testing.assert_array_equal(again.path, res.path)
    assert again.expanded == res.expanded


@pytest.mark.parametrize("planner", [SamplingPlanner.RRT, SamplingPlanner.PRM])
def test_different_seeds_explore_differently(planner):
    bounds, valid, _, start, goal = WORLDS["2d"]
    paths = [plan(planner, bounds, valid, start, goal, seed=s, config=CONFIG).path for s in (1, 2)]
    assert paths[0].shape != paths[1].shape or not np.array_equal(paths[0], paths[1])


def test_optimizing_planner_improves_with_budget():
    bounds, valid, _, start, goal = WORLDS["2d"]
    first = plan(
        "rrt_star", bounds, valid, start, goal, seed=3, config=CONFIG, cost_threshold=math.inf
    )
    longer = plan(
        "rrt_star", bounds, valid, start, goal, seed=3, config=CONFIG, max_iterations=3000
    )
    assert first.settings["iterations"] < longer.settings["iterations"]
    assert longer.cost < first.cost


@pytest.mark.parametrize("planner", list(SamplingPlanner))
def test_enclosed_goal_fails_within_budget(planner):
    goal = np.array([0.8, 0.8])

    def valid(x):  # a ring of radius 0.05..0.1 m walls the goal in
        return not 0.05 <= math.hypot(x[0] - goal[0], x[1] - goal[1]) <= 0.1

    res = plan(
        planner,
        [[0, 1], [0, 1]],
        valid,
        (0.1, 0.1),
        goal,
        seed=0,
        config=CONFIG,
        max_iterations=800,
        time_limit_s=5.0,
    )
    assert not res.success
    assert res.path.shape == (0, 2) and res.cost == math.inf
    assert res.time_s < 5.0 + 1.0


@pytest.mark.parametrize(
    ("start", "match"), [((0.5, 0.5), "not a valid state"), ((1.5, 0.5), "outside")]
)
def test_bad_start_raises(start, match):
    bounds, valid, *_ = WORLDS["2d"]
    with pytest.raises(ValueError, match=match):
        plan("rrt", bounds, valid, start, (0.95, 0.95), seed=0, config=CONFIG)


def test_bad_config_raises():
    with pytest.raises(ValueError, match="resolution"):
        SamplingConfig(resolution=0.0)
    with pytest.raises(ValueError):
        plan("no_such_planner", [[0, 1]], lambda x: True, [0.1], [0.9], seed=0)
