"""The reliability harness on policies whose answer is known."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from learning.env_ids import make_env
from learning.evaluation.harness import (
    ScriptedPolicy,
    evaluate,
    run_trials,
    trial_seeds,
)
from learning.evaluation.planner_policies import LatticePlannerPolicy
from planners.astar import astar
from sim.core.lattice import Move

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


def test_optimal_policy_is_optimal_and_never_collides():
    policy = LatticePlannerPolicy("optimal")
    report = evaluate("mjpath/UavGrid-D4-v0", policy, trials=60, repeats=2, seed=1)
    assert report.found_path_rate == 1.0 and report.collision_rate == 0.0
    assert report.mean_path_ratio == pytest.approx(1.0)
    assert len(report.repeats) == 2 and report.trials == 60


class _BumpThenOptimal(LatticePlannerPolicy):
    """Presses on the start face's wall ``bumps`` times (the UAV stays), then plays optimal."""

    def __init__(self, bumps: int) -> None:
        super().__init__("optimal")
        self.bumps, self.left = bumps, {}

    def reset(self, slot, env, obs, info):
        super().reset(slot, env, obs, info)
        self.left[slot] = self.bumps

    def act(self, obs, slots):
        out = super().act(obs, slots)
        for i, slot in enumerate(slots):
            if self.left[slot] > 0:
                self.left[slot] -= 1
                out[i] = int(Move.BACKWARD)  # -x from the x = 0 face: out of bounds
        return out


def test_a_wall_bump_is_not_counted_as_a_move():
    # the path ratio counts moves made: bumping the wall costs steps but moves nothing
    seeds = trial_seeds(2, 0, 12)
    trials = run_trials("mjpath/UavGrid-D4-v0", _BumpThenOptimal(3), seeds, batch=3)
    assert all(t.found and not t.collided for t in trials)
    assert all(t.steps == t.moves + 3 for t in trials)
    assert all(t.moves == t.optimal_steps for t in trials)
    # sibling: the same trials without bumps take 3 steps fewer, with the same moves
    plain = run_trials("mjpath/UavGrid-D4-v0", _BumpThenOptimal(0), seeds, batch=3)
    assert [t.moves for t in plain] == [t.moves for t in trials]
    assert [t.steps + 3 for t in plain] == [t.steps for t in trials]


def test_astar_baseline_is_the_grid_astar_and_can_be_refused():
    # a past bug: the "astar" row was the BFS the optimum is computed from (ratio 1.0 and
    # found 100 % by construction); now it is planners.astar on the occupancy lattice
    seeds = trial_seeds(0, 0, 60)
    trials = run_trials("mjpath/UavGrid-D4-v0", LatticePlannerPolicy("astar"), seeds)
    assert all(t.found != t.collided for t in trials)  # reached, or a planned move refused
    refused = [t for t in trials if t.collided]
    assert 0 < len(refused) < len(trials) / 4
    assert all(t.moves == t.optimal_steps for t in trials if t.found)
    env = make_env("mjpath/UavGrid-D4-v0")
    for t in refused:  # each refusal is a real clip: a planned segment MuJoCo finds blocked
        env.reset(seed=t.seed)
        task = env.unwrapped.task
        plan = astar(task.world.occupancy(), tuple(task.index), tuple(task.goal_index),
                     connectivity=6, cost="unit")  # fmt: skip
        points = task.world.lattice.position(plan.path)
        assert plan.success and not task.world.segments_free(points[:-1], points[1:]).all()


def test_collisions_are_counted_when_a_policy_drives_into_a_box():
    """D3: a policy that only flies forward meets the 1.5 m cube on some trials."""
    report = evaluate("mjpath/UavGrid-D3-v0", ScriptedPolicy(lambda o: int(Move.FORWARD)),
                      trials=60, repeats=1, seed=0)  # fmt: skip
    assert 0 < report.collision_rate < 1
    assert report.found_path_rate + report.collision_rate <= 1.0 + 1e-9


class _FlagEnv(gym.Env):
    """Three steps; the episode succeeds (``info["is_success"]``) iff every action was
    the one named in the observation, drawn at reset. No lattice, no path ratio."""

    observation_space = gym.spaces.Box(0.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.wanted, self.ok, self.t = int(self.np_random.integers(2)), True, 0
        return np.array([self.wanted], np.float32), {}

    def step(self, action):
        self.ok &= int(action) == self.wanted
        self.t += 1
        done = self.t == 3
        info = {"is_success": self.ok} if done else {}
        return np.array([self.wanted], np.float32), 1.0, done, False, info


gym.register("mjpath-test/Flag-v0", entry_point=_FlagEnv)


@pytest.mark.parametrize(
    ("policy", "found"),
    [(lambda o: int(o[0]), 1.0), (lambda o: 1 - int(o[0]), 0.0), (lambda o: 1, None)],
)
def test_non_navigation_env_uses_its_success_flag(policy, found):
    report = evaluate("mjpath-test/Flag-v0", ScriptedPolicy(policy), trials=40, repeats=1)
    if found is None:  # always 1: found on the trials whose observation says 1
        found = float(np.mean([_FlagEnv().reset(seed=int(s))[0][0] for s in trial_seeds(0, 0, 40)]))
        assert 0 < found < 1
    assert report.found_path_rate == pytest.approx(found)
    assert report.collision_rate == 0.0 and report.mean_return == 3.0
    assert math.isnan(report.mean_path_ratio)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        evaluate(D1, ScriptedPolicy(lambda o: 0), trials=0)
    with pytest.raises(ValueError, match="mode"):
        evaluate(D1, ScriptedPolicy(lambda o: 0), trials=1, mode="warp")
    with pytest.raises(ValueError, match="not a registered env id"):
        evaluate("mjpath/NoSuchEnv-v0", ScriptedPolicy(lambda o: 0), trials=1)
