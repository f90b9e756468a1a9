"""Planner baselines on the arm envs, boxes or none: the joint lattice's optimum, scored as a policy.

:class:`ArmLatticePolicy` plans at reset on the episode's joint lattice
(``ArmReachTask.lattice``: the cached obstacle-free one, or a box-aware one with every
swept move certified free -- seconds per episode at delta 0.05, so use few trials),
and plays its fewest-move path. Scored by :func:`learning.evaluation.harness.evaluate` like any policy, so
``--mode dynamic`` executes its joint paths in MuJoCo as it does a network's.

:class:`ArmSceneAgent` is the other direction: a learned arm policy (a checkpoint)
playing arm scene files (``mjpath render --compare dqn:CKPT``, the learned row of
:mod:`learning.experiments.arm_results`).
"""

from __future__ import annotations

import itertools
from typing import Any

import gymnasium as gym
import numpy as np

from sim.arm.lattice import MOVES
from sim.core.scene import SceneError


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


class ArmSceneAgent:
    """A trained arm policy that plays arm scenes: its greedy joint path on each.

    Args:
        checkpoint: any learner's ``checkpoint.safetensors`` trained on an ArmReach env
            (loaded once; the env of its header is made once).
        acting: its acting rule (:func:`learning.evaluation.policies.load_policy`; None: the
            checkpoint's).
    """

    def __init__(self, checkpoint: str, acting: str | None = None) -> None:
        from learning.env_ids import make_env
        from learning.evaluation.policies import load_policy

        self.policy, payload = load_policy(checkpoint, acting)
        if not str(payload["env_id"]).startswith("mjpath/ArmReach"):
            raise ValueError(f"{checkpoint}: env_id {payload['env_id']!r} is not an arm env")
        self.env = make_env(payload["env_id"], dict(payload["env_kwargs"]))
        self.env.reset(seed=0)

    def path(self, scene: Any) -> np.ndarray:
        """Greedy joint path ``(N, 3)`` (rad; kinematic steps, refused moves dropped) on the
        arm scene ``scene`` (:class:`sim.arm.scene.ArmScene`), at most ``max_steps`` moves."""
        task = self.env.unwrapped.task
        if not np.allclose(task.home, scene.start_q):
            raise SceneError("start_q: a policy starts at the home keyframe; this scene does not")
        task.set_scene(scene.boxes, np.asarray(scene.target))
        self.policy.reset(0, self.env, task.observation(), {})
        path = [task.q.copy()]
        for _ in range(task.config.max_steps):
            out = task.step(int(self.policy.act(task.observation()[None], np.array([0]))[0]))
            if not np.array_equal(task.q, path[-1]):
                path.append(task.q.copy())
            if out.success:
                break
        return np.array(path if len(path) > 1 else [path[0], path[0]])

    def close(self) -> None:
        self.env.close()
