"""The reliability harness on the batched UavGrid vector env (one batched rollout for all trials).

:func:`evaluate_batched` is :func:`learning.evaluation.harness.evaluate` -- the same seeds
(:func:`learning.evaluation.harness.trial_seeds`), the same per-trial figures, the same
:class:`~learning.evaluation.harness.EvalReport` -- with all ``repeats`` x ``trials`` rolled out
at once on one :class:`sim.envs.uav_grid_vector.UavGridVectorEnv` of ``repeats`` x
``batch`` envs, instead of ``batch`` single envs stepped in turn, repeat after repeat.
Each repeat keeps its own ``batch`` slots and the sequential harness's schedule on them:
a slot runs trials in the order they are handed out, a finished slot takes the next
seed at once (in slot order), and the policy is asked for that repeat's busy slots
only, once per step. Since the vector env's observations equal the single env's bit
for bit, a policy acting on observations alone gets the same inputs, batch by batch
-- so even a network whose float results depend on the batch's composition answers
the same -- and the report's figures are identical (``tests/test_evaluate_batched.py``).

Batched: policies that act on the observation only (:class:`~learning.evaluation.harness.QPolicy`,
:class:`~learning.evaluation.harness.ScriptedPolicy`), kinematic mode, UavGrid ids with a vector
entry point (not ``UavSensor-v0``). Anything else -- the planner baselines, which read
the single env's task, ``mode="dynamic"`` with its recorded waypoints, other envs --
runs the sequential :func:`learning.evaluation.harness.run_trials`, so every call gives an answer.
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from learning.env_ids import make_vec_env
from learning.evaluation.harness import (
    EvalReport,
    Policy,
    QPolicy,
    ScriptedPolicy,
    evaluate,
    run_trials,
    trial_seeds,
)
from learning.evaluation.trial import TrialResult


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
    optimal_trials: int | None = None,
) -> list[TrialResult]:
    """One greedy episode per seed on a vector env of ``batch`` slots; results in seed order.

    Same arguments and results as :func:`learning.evaluation.harness.run_trials` (which it calls
    when the trials are not :func:`batchable`).
    """
    if not batchable(env_id, policy, record_waypoints):
        return run_trials(env_id, policy, seeds, env_kwargs=env_kwargs, batch=batch,
                          record_waypoints=record_waypoints, optimal_trials=optimal_trials)  # fmt: skip
    return run_groups_batched(env_id, policy, [seeds], env_kwargs=env_kwargs, batch=batch)[0]


class _Group:
    """One seed list's slots ``[offset, offset + size)`` of the shared vector env and the
    sequential harness's schedule over them."""

    def __init__(self, seeds: np.ndarray, offset: int, batch: int) -> None:
        self.seeds, self.offset, self.size = seeds, offset, min(batch, len(seeds))
        self.results: list[TrialResult | None] = [None] * len(seeds)
        self.current = np.full(self.size, -1)  # trial index per slot, -1 idle
        self.next_trial = 0

    def hand_out(self, slots: np.ndarray, reset_seeds: list[int | None]) -> None:
        """The next trials to the group's ``slots`` (local, ascending), as run_trials does."""
        for slot in slots:
            if self.next_trial < len(self.seeds):
                self.current[slot] = self.next_trial
                reset_seeds[self.offset + slot] = int(self.seeds[self.next_trial])
                self.next_trial += 1
            else:
                self.current[slot] = -1


def run_groups_batched(
    env_id: str,
    policy: Policy,
    groups: list[np.ndarray],
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    batch: int = 32,
) -> list[list[TrialResult]]:
    """Several seed lists (e.g. the repeats) in one rollout on one vector env.

    Each list gets its own ``min(batch, len)`` slots and the sequential harness's schedule,
    and the policy is asked once per list and step for that list's busy slots, so each
    list's results are what :func:`learning.evaluation.harness.run_trials` gives it alone; the
    envs of all lists step together. Needs :func:`batchable` trials.
    """
    parts, offset = [], 0
    for seeds in groups:
        parts.append(_Group(np.asarray(seeds), offset, batch))
        offset += parts[-1].size
    n = offset
    env = make_vec_env(env_id, n, env_kwargs, autoreset_mode="disabled")
    ret = np.zeros(n)
    steps, moves = np.zeros(n, np.int64), np.zeros(n, np.int64)
    collided = np.zeros(n, bool)

    def start(slots: np.ndarray) -> np.ndarray:
        """Hand the next trials to the global ``slots``; the new observations. A slot with
        no trial left is reset unseeded and stays idle (never read)."""
        reset_seeds: list[int | None] = [None] * n
        for g in parts:
            local = slots[(slots >= g.offset) & (slots < g.offset + g.size)] - g.offset
            g.hand_out(local, reset_seeds)
        mask = np.zeros(n, bool)
        mask[slots] = True
        ret[slots], steps[slots], moves[slots], collided[slots] = 0.0, 0, 0, False
        o, _ = env.reset(seed=reset_seeds, options={"reset_mask": mask})
        for g in parts:
            for slot in np.flatnonzero(g.current >= 0):
                if mask[g.offset + slot]:
                    policy.reset(int(slot), env, o[g.offset + slot], {})
        return o

    obs = start(np.arange(n))
    actions = np.zeros(n, np.int64)
    try:
        while any((g.current >= 0).any() for g in parts):
            actions[:] = 0
            for g in parts:
                local = np.flatnonzero(g.current >= 0)
                if len(local):
                    actions[g.offset + local] = policy.act(obs[g.offset + local], local)
            obs, reward, terminated, truncated, info = env.step(actions)
            refused = info["collision"]
            stayed = refused | info["out_of_bounds"]  # a wall bump is no move
            ret += reward  # elementwise float64 adds, as t.ret += float(r); idle slots unread
            steps += 1
            collided |= refused
            moves += ~stayed
            ended = np.flatnonzero(terminated | truncated)
            for g in parts:
                for slot in ended[(ended >= g.offset) & (ended < g.offset + g.size)]:
                    trial = g.current[slot - g.offset]
                    if trial < 0:
                        continue
                    optimal = info["optimal_steps"][slot]
                    g.results[trial] = TrialResult(
                        int(g.seeds[trial]), bool(info["is_success"][slot]),
                        bool(collided[slot]), float(ret[slot]), int(steps[slot]),
                        int(moves[slot]), float(optimal) if optimal >= 0 else math.nan,
                    )  # fmt: skip
            if len(ended):
                fresh = start(ended)
                obs[ended] = fresh[ended]
    finally:
        env.close()
    return [g.results for g in parts]  # type: ignore[misc]


def evaluate_batched(
    env_id: str,
    policy: Policy,
    *,
    trials: int = 1000,
    repeats: int = 3,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    mode: str = "kinematic",
    batch: int = 32,
) -> EvalReport:
    """:func:`learning.evaluation.harness.evaluate`, with all ``repeats`` x ``trials`` in one rollout.

    The same report (``seconds`` aside); trials that are not :func:`batchable` (or
    ``mode="dynamic"``) run the sequential way.
    """
    t0 = time.perf_counter()
    runner: Any = run_trials
    if mode == "kinematic" and trials >= 1 and repeats >= 1 and batchable(env_id, policy):
        groups = [trial_seeds(seed, r, trials) for r in range(repeats)]
        done = run_groups_batched(env_id, policy, groups, env_kwargs=env_kwargs, batch=batch)
        by_seeds = {g.tobytes(): results for g, results in zip(groups, done, strict=True)}

        def runner(env_id: str, policy: Policy, seeds: np.ndarray, **_: Any) -> list:
            return by_seeds[np.asarray(seeds).tobytes()]  # evaluate() asks repeat by repeat

    report = evaluate(env_id, policy, trials=trials, repeats=repeats, seed=seed,
                      env_kwargs=env_kwargs, mode=mode, batch=batch, runner=runner)  # fmt: skip
    report.seconds = time.perf_counter() - t0
    return report
