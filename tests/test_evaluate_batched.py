"""The batched reliability harness gives the sequential harness's figures, trial by trial."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.evaluation.batched import batchable, evaluate_batched, run_trials_batched
from learning.evaluation.harness import (
    QPolicy,
    ScriptedPolicy,
    evaluate,
    run_trials,
    trial_seeds,
)
from learning.evaluation.planner_policies import LatticePlannerPolicy
from sim.envs.uav_grid import UavGridEnv

D4 = "mjpath/UavGrid-D4-v0"
BEST_D4_ENV = {
    "obs_mode": "relative",
    "reward_mode": "progress",
    "collision_penalty": 1.0,
    "max_steps": 100,
    "observe_blocked": True,
    "layout_episodes": 4,
}


def towards_goal(obs: np.ndarray) -> int:
    """Thesis obs: step along the axis with the largest goal offset. Blind to obstacles,
    so it collides with cylinders and gets stuck, as well as finding goals."""
    offset = obs[3:6] - obs[0:3]
    axis = int(np.argmax(np.abs(offset)))  # 0 x, 1 y, 2 z
    positive = int(offset[axis] > 0)
    return {0: (5, 4), 1: (3, 2), 2: (1, 0)}[axis][positive]


def q_policy(kwargs: dict) -> QPolicy:
    """A Q-network whose Q-values are a linear map of the normalised relative observation:
    the goal offset along each action's direction, minus 10 where the bump sensor says
    the move is refused. Greedy on it finds most goals and stalls behind some cylinders."""
    space = UavGridEnv(**kwargs).observation_space
    dim = space.shape[0]
    linear = np.zeros((6, dim), np.float32)
    for action, (index, sign) in enumerate([(5, 1), (5, -1), (4, 1), (4, -1), (3, 1), (3, -1)]):
        linear[action, index] = sign  # obs[3:6]: (g - a) / lambda, normalised to itself
        linear[action, 12 + action] = -5.0  # flags normalised to -1 free, +1 refused
    q = QNetwork(dim, 6, hidden=(2 * dim,))
    with torch.no_grad():  # relu(x) - relu(-x) = x: the network computes linear @ x exactly
        eye = torch.eye(dim)
        q.body[0][0].weight.copy_(torch.cat([eye, -eye]))
        q.body[0][0].bias.zero_()
        q.head.weight.copy_(torch.from_numpy(np.concatenate([linear, -linear], axis=1)))
        q.head.bias.zero_()
    return QPolicy(q, ObsNormaliser.from_space(space))


def as_rows(results) -> list[tuple]:
    """Trials as comparable tuples (NaN optimal lengths compare equal)."""
    rows = []
    for t in results:
        d = dataclasses.asdict(t)
        d["optimal_steps"] = -1.0 if math.isnan(d["optimal_steps"]) else d["optimal_steps"]
        rows.append(tuple(d.values()))
    return rows


@pytest.mark.parametrize(
    ("kwargs", "make_policy"),
    [
        ({"max_steps": 40}, lambda kw: ScriptedPolicy(towards_goal)),
        (BEST_D4_ENV, q_policy),
    ],
    ids=["scripted-thesis", "q-network-best-d4-env"],
)
def test_batched_trials_equal_sequential(kwargs, make_policy):
    seeds = trial_seeds(5, 0, 150)
    policy = make_policy(kwargs)
    sequential = run_trials(D4, policy, seeds, env_kwargs=kwargs, batch=16)
    batched = run_trials_batched(D4, policy, seeds, env_kwargs=kwargs, batch=16)
    assert as_rows(batched) == as_rows(sequential)
    # the trials are not all alike: found, failed and colliding ones are all compared
    found = [t.found for t in sequential]
    assert 0 < sum(found) < len(found)
    if "observe_blocked" not in kwargs:
        assert any(t.collided for t in sequential)


def test_a_changed_trial_is_caught():
    seeds = trial_seeds(5, 0, 40)
    policy = ScriptedPolicy(towards_goal)
    sequential = run_trials(D4, policy, seeds, env_kwargs={"max_steps": 40}, batch=8)
    shifted = seeds.copy()
    shifted[17] += 1  # one trial on another layout
    batched = run_trials_batched(D4, policy, shifted, env_kwargs={"max_steps": 40}, batch=8)
    pairs = zip(as_rows(batched), as_rows(sequential), strict=True)
    differ = [i for i, (a, b) in enumerate(pairs) if a != b]
    assert differ == [17]


def test_evaluate_batched_report_is_the_sequential_report():
    kwargs = {"env_kwargs": BEST_D4_ENV, "trials": 60, "repeats": 2, "seed": 3, "batch": 8}
    policy = q_policy(BEST_D4_ENV)
    a = evaluate(D4, policy, **kwargs).to_dict()
    b = evaluate_batched(D4, policy, **kwargs).to_dict()
    a.pop("seconds"), b.pop("seconds")
    assert a == b


def test_what_is_not_batched_runs_sequentially():
    """Planner baselines read the single env's task: they take the sequential path."""
    assert not batchable(D4, LatticePlannerPolicy())
    assert not batchable("mjpath/UavSensor-v0", ScriptedPolicy(lambda o: 0))
    assert batchable(D4, ScriptedPolicy(lambda o: 0))
    seeds = trial_seeds(0, 0, 5)
    results = run_trials_batched(D4, LatticePlannerPolicy(), seeds)
    assert all(t.found and t.moves == t.optimal_steps for t in results)
