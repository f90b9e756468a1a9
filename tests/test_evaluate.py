"""The reliability harness on policies whose answer is known."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from learning.dqn import make_env
from learning.evaluate import (
    LatticePlannerPolicy,
    ScriptedPolicy,
    evaluate,
    run_trials,
    trial_seeds,
)
from sim.lattice import Move

D1 = "mjpath/UavGrid-D1-v0"


def _d1_expected(seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Always-forward on D1 (0.5 m, delta 0.125, 5 waypoints per axis, 100 steps).

    Start on x = 0, goal on x = 0.5: 4 forward moves reach the goal's x, so the trial
    is found exactly when start and goal share (y, z), in 4 steps; otherwise the UAV
    presses on the wall (out of bounds: refused, but no *collision*) for 100 steps.
    """
    env = make_env(D1)
    found = []
    for s in seeds:
        env.reset(seed=int(s))
        scene = env.unwrapped.task.scene
        found.append(np.allclose(scene.start[1:], scene.goal[1:]))
    found = np.array(found)
    return found, np.where(found, 4, 100)


def test_forward_policy_on_d1_has_the_known_answer():
    seeds = trial_seeds(3, 0, 400)
    found, steps = _d1_expected(seeds)
    assert 0 < found.sum() < len(found)  # both outcomes occur (about 1 in 25 is found)
    report = evaluate(
        D1, ScriptedPolicy(lambda o: int(Move.FORWARD)), trials=400, repeats=1, seed=3
    )
    assert report.found_path_rate == pytest.approx(found.mean())
    assert report.collision_rate == 0.0
    assert report.mean_steps == pytest.approx(steps.mean())
    assert report.mean_path_ratio == pytest.approx(1.0)  # straight line = optimal


def test_results_do_not_depend_on_batching():
    seeds = trial_seeds(0, 1, 40)
    policy = ScriptedPolicy(lambda o: int(Move.FORWARD))
    a = run_trials(D1, policy, seeds, batch=1)
    b = run_trials(D1, policy, seeds, batch=7)
    assert [(t.seed, t.found, t.steps, t.ret) for t in a] == [
        (t.seed, t.found, t.steps, t.ret) for t in b
    ]


def test_layout_reuse_does_not_change_evaluation():
    """Every trial resets with a seed, which draws a fresh layout whatever layout_episodes is."""
    seeds = trial_seeds(0, 0, 8)
    plain = run_trials("mjpath/UavGrid-D4-v0", LatticePlannerPolicy(), seeds, batch=2)
    reuse = run_trials("mjpath/UavGrid-D4-v0", LatticePlannerPolicy(), seeds, batch=2,
                       env_kwargs={"layout_episodes": 4})  # fmt: skip
    assert reuse == plain


def test_astar_policy_is_optimal_and_never_collides():
    report = evaluate("mjpath/UavGrid-D4-v0", LatticePlannerPolicy(), trials=60, repeats=2, seed=1)
    assert report.found_path_rate == 1.0 and report.collision_rate == 0.0
    assert report.mean_path_ratio == pytest.approx(1.0)
    assert len(report.repeats) == 2 and report.trials == 60


def test_collisions_are_counted_when_a_policy_drives_into_a_box():
    """D3: a policy that only flies forward meets the 1.5 m cube on some trials."""
    report = evaluate("mjpath/UavGrid-D3-v0", ScriptedPolicy(lambda o: int(Move.FORWARD)),
                      trials=60, repeats=1, seed=0)  # fmt: skip
    assert 0 < report.collision_rate < 1
    assert report.found_path_rate + report.collision_rate <= 1.0 + 1e-9


def test_non_navigation_env_uses_its_success_flag():
    report = evaluate("CartPole-v1", ScriptedPolicy(lambda o: 0), trials=5, repeats=1)
    assert report.found_path_rate == 0.0 and report.collision_rate == 0.0
    assert math.isnan(report.mean_path_ratio) and report.mean_return > 0


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        evaluate(D1, ScriptedPolicy(lambda o: 0), trials=0)
    with pytest.raises(ValueError, match="mode"):
        evaluate(D1, ScriptedPolicy(lambda o: 0), trials=1, mode="warp")
    with pytest.raises(gym.error.Error):
        evaluate("mjpath/NoSuchEnv-v0", ScriptedPolicy(lambda o: 0), trials=1)
