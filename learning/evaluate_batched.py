"""The reliability harness on the batched UavGrid vector env (issue 16, build item 2).

:func:`evaluate_batched` is :func:`learning.evaluate.evaluate` -- the same seeds
(:func:`learning.evaluate.trial_seeds`), the same per-trial figures, the same
:class:`~learning.evaluate.EvalReport` -- with each repeat's trials rolled out on one
:class:`sim.envs.uav_grid_vector.UavGridVectorEnv` of ``batch`` envs instead of
``batch`` single envs stepped in turn. The slot schedule is the sequential
harness's: slot ``s`` runs trials in the order they are handed out, a finished slot
takes the next seed at once (in slot order), and the policy sees the observations of
the busy slots only. Since the vector env's observations equal the single env's bit
for bit, a policy acting on observations alone gets the same inputs, batch by batch,
and the report's figures are identical (``tests/test_evaluate_batched.py``).

Batched: policies that act on the observation only (:class:`~learning.evaluate.QPolicy`,
:class:`~learning.evaluate.ScriptedPolicy`), kinematic mode, UavGrid ids with a vector
entry point (not ``UavSensor-v0``). Anything else -- the planner baselines, which read
the single env's task, ``mode="dynamic"`` with its recorded waypoints, other envs --
runs the sequential :func:`learning.evaluate.run_trials`, so every call gives an answer.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from learning.evaluate import (
    EvalReport,
    Policy,
    QPolicy,
    ScriptedPolicy,
    TrialResult,
    evaluate,
    run_trials,
)


def batchable(env_id: str, policy: Policy, record_waypoints: bool = False) -> bool:
    """Can :func:`run_trials_batched` roll these trials out on the vector env?"""
    if record_waypoints or not isinstance(policy, QPolicy | ScriptedPolicy):
        return False
    if env_id.startswith("mjpath/") and env_id not in gym.registry:
        importlib.import_module("sim.envs")
    spec = gym.registry.get(env_id)
    return spec is not None and spec.vector_entry_point is not None


def run_trials_batched(
    env_id: str,
    policy: Policy,
    seeds: np.ndarray,
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    batch: int = 32,
    record_waypoints: bool = False,
) -> list[TrialResult]:
    """One greedy episode per seed on a vector env of ``batch`` slots; results in seed order.

    Same arguments and results as :func:`learning.evaluate.run_trials` (which it calls
    when the trials are not :func:`batchable`).
    """
    if not batchable(env_id, policy, record_waypoints):
        return run_trials(env_id, policy, seeds, env_kwargs=env_kwargs, batch=batch,
                          record_waypoints=record_waypoints)  # fmt: skip
    n = min(batch, len(seeds))
    env = gym.make_vec(env_id, n, vectorization_mode="vector_entry_point",
                       autoreset_mode="disabled", **dict(env_kwargs or {}))  # fmt: skip
    results: list[TrialResult | None] = [None] * len(seeds)
    current = np.full(n, -1)  # trial index per slot, -1 idle
    ret = np.zeros(n)
    steps, moves = np.zeros(n, np.int64), np.zeros(n, np.int64)
    collided = np.zeros(n, bool)
    next_trial = 0

    def start(slots: np.ndarray) -> np.ndarray:
        """Hand the next trials to ``slots`` (ascending); returns the new observations.
        A slot with no trial left is reset unseeded and stays idle (never read)."""
        nonlocal next_trial
        reset_seeds: list[int | None] = [None] * n
        for slot in slots:
            if next_trial < len(seeds):
                current[slot], reset_seeds[slot] = next_trial, int(seeds[next_trial])
                next_trial += 1
            else:
                current[slot] = -1
        mask = np.zeros(n, bool)
        mask[slots] = True
        ret[slots], steps[slots], moves[slots], collided[slots] = 0.0, 0, 0, False
        o, _ = env.reset(seed=reset_seeds, options={"reset_mask": mask})
        for slot in slots:
            if current[slot] >= 0:
                policy.reset(int(slot), env, o[slot], {})
        return o

    obs = start(np.arange(n))
    actions = np.zeros(n, np.int64)
    try:
        while (current >= 0).any():
            busy = np.flatnonzero(current >= 0)
            actions[:] = 0
            actions[busy] = policy.act(obs[busy], busy)
            obs, reward, terminated, truncated, info = env.step(actions)
            refused = info["collision"]
            ret[busy] += reward[busy]  # elementwise float64 adds, as t.ret += float(r)
            steps[busy] += 1
            collided[busy] |= refused[busy]
            moves[busy] += ~refused[busy]
            ended = np.flatnonzero(terminated | truncated)
            for slot in ended:
                if current[slot] < 0:
                    continue
                optimal = info["optimal_steps"][slot]
                results[current[slot]] = TrialResult(
                    int(seeds[current[slot]]), bool(info["is_success"][slot]),
                    bool(collided[slot]), float(ret[slot]), int(steps[slot]),
                    int(moves[slot]), float(optimal) if optimal >= 0 else math.nan,
                )  # fmt: skip
            if len(ended):
                fresh = start(ended)
                obs[ended] = fresh[ended]
    finally:
        env.close()
    return results  # type: ignore[return-value]


def evaluate_batched(env_id: str, policy: Policy, **kwargs: Any) -> EvalReport:
    """:func:`learning.evaluate.evaluate` with :func:`run_trials_batched` as its runner."""
    return evaluate(env_id, policy, runner=run_trials_batched, **kwargs)
