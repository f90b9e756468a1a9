"""``gymnasium.vector.VectorEnv`` of ``mjpath/UavClutter-v0`` on the batched clutter worlds.

:class:`UavClutterVectorEnv` (N worlds, the single env's keyword arguments) steps
:class:`sim.clutter.batch.ClutterBatch`: one ``mujoco.rollout`` call runs every
point-mass world's control interval. It behaves like ``SyncVectorEnv`` over N
:class:`sim.envs.uav_clutter.UavClutterEnv` with ``autoreset_mode="same_step"`` (the only
mode): same observations, rewards and flags bit for bit (``tests/test_clutter_batch.py``).

Seeds: ``reset(seed=s)`` seeds world i with ``s + i`` (a list: world by world);
autoresets are unseeded. ``info``: the step keys of the single env (``is_success``,
``collided``, ``progress``, ``step_cost``, ``collision``, ``goal``) as ``(N,)`` arrays with
their ``_key`` masks; where an episode ended, ``final_obs`` / ``final_info`` (masks
``_final_obs`` / ``_final_info``) hold its last observation and step info, and the
returned observation starts the next episode.

It is not registered as the id's ``vector_entry_point`` (the learners' shapers expect
the UavGrid vector env's tables there); build it directly:
``UavClutterVectorEnv(num_envs=16, density="high")``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sim.clutter.batch import ClutterBatch
from sim.clutter.config import ClutterConfig, config_from

KEYS = ("is_success", "collided", "progress", "step_cost", "collision", "goal")


class UavClutterVectorEnv(VectorEnv):
    """N clutter worlds behind gymnasium's vector API (module docstring).

    Args:
        num_envs: worlds N.
        config: a :class:`ClutterConfig` to start from; keyword overrides as the single env.
        threads: MuJoCo rollout threads.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": [],
        "autoreset_mode": AutoresetMode.SAME_STEP,
    }

    def __init__(
        self,
        num_envs: int,
        config: ClutterConfig | None = None,
        threads: int = 1,
        **overrides: Any,
    ) -> None:
        self.config = config_from(config, **overrides)
        self.batch = ClutterBatch(self.config, num_envs, threads)
        self.num_envs = num_envs
        low, high = self.batch.tasks[0].observation_bounds()
        self.single_observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = gym.spaces.Discrete(6)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._seeded = False

    @property
    def tasks(self) -> list:
        """The N :class:`sim.clutter.task.ClutterTask` (the baselines' contract, per world)."""
        return self.batch.tasks

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        b = self.batch
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        for i, s in enumerate(seeds):
            if s is not None or not self._seeded:
                b.rngs[i] = np.random.default_rng(s)
        self._seeded = True
        for i, task in enumerate(b.tasks):
            b.obs[i] = task.reset(b.rngs[i])
        return b.obs.copy(), {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        b = self.batch
        obs = b.step(actions)
        info: dict[str, Any] = {}
        values = {
            "is_success": b.success.copy(),
            "collided": b.collided.copy(),
            "progress": b.progress.copy(),
            "step_cost": b.step_cost.copy(),
            "collision": b.collision.copy(),
            "goal": b.goal.copy(),
        }
        everyone = np.ones(self.num_envs, dtype=bool)
        for key in KEYS:
            info[key], info[f"_{key}"] = values[key], everyone
        ended = b.ended
        if ended.any():
            final_obs = np.empty(self.num_envs, dtype=object)
            for i in np.flatnonzero(ended):
                final_obs[i] = b.final_obs[i].copy()
            info["final_obs"], info["_final_obs"] = final_obs, ended.copy()
            final_info = {}
            for key in KEYS:
                final_info[key] = np.where(ended, values[key], np.zeros_like(values[key]))
                final_info[f"_{key}"] = ended.copy()
            info["final_info"], info["_final_info"] = final_info, ended.copy()
        return obs, b.reward.copy(), b.terminated.copy(), b.truncated.copy(), info
