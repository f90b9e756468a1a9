"""Planner baselines on the arm envs (issue 14): the joint lattice's optimum, scored as a policy.

:class:`ArmLatticePolicy` plans at reset on the episode's joint lattice
(``ArmReachTask.lattice``: the cached obstacle-free one, or a box-aware one with every
swept move certified free -- seconds per episode at delta 0.05, so use few trials),
and plays its fewest-move path. Scored by :func:`learning.evaluate.evaluate` like any policy, so
``--mode dynamic`` executes its joint paths in MuJoCo as it does a network's.
"""

from __future__ import annotations

import itertools
from typing import Any

import gymnasium as gym
import numpy as np

from sim.arm_lattice import MOVES


class ArmLatticePolicy:
    """Fewest-move lattice path of each ArmReach episode, played action by action."""

    def __init__(self) -> None:
        self.name = "lattice"
        self.plans: dict[int, list[int]] = {}

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        task = env.unwrapped.task
        cfg = task.config
        lattice = task.lattice()  # shared with optimal_steps(): built once per episode
        path = lattice.path_to_goal(task.q, task.goal, cfg.sigma)
        actions = []
        if path is not None:
            for a, b in itertools.pairwise(path):
                step = np.rint((b - a) / cfg.delta).astype(np.int64)
                actions.append(int(np.flatnonzero((MOVES == step).all(axis=1))[0]))
        self.plans[slot] = actions

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        out = []
        for slot in slots:
            plan = self.plans[int(slot)]
            out.append(plan.pop(0) if plan else 0)
        return np.array(out, dtype=np.int64)
