"""The DQN's collector: ``num_envs`` gymnasium envs stepped in turn, epsilon-greedy.

A plain list stepped in turn (auto-reset by hand, so the true final observation
is stored) is lighter than ``gymnasium.vector.SyncVectorEnv``, whose info-merging
dominates at these env speeds (see ``mjpath/benchmarks/dqn.py``). The collector
also owns what is per env during training: reward shaping
(:mod:`learning.shaping`), exploring starts, and the running episode statistics.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from learning.dqn_config import DQNConfig, ProgressPotential, validate_config
from learning.networks import ObsNormaliser
from learning.shaping import GeodesicProgress, exploring_start, geodesic_progress
from learning.symmetry import BatchAugmenter, uav_symmetries
from learning.td_step import TDStep


def make_env(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> gym.Env:
    """``gymnasium.make`` after importing ``sim`` for ``mjpath/`` ids."""
    if env_id.startswith("mjpath/"):
        importlib.import_module("sim")
        importlib.import_module("sim.envs")
    return gym.make(env_id, **dict(env_kwargs or {}))


def max_episode_steps(env: gym.Env) -> int | None:
    """The env's step limit, when it declares one."""
    if env.spec is not None and env.spec.max_episode_steps:
        return int(env.spec.max_episode_steps)
    limit = getattr(env.unwrapped, "max_steps", None)
    return int(limit) if isinstance(limit, int | np.integer) else None


class Collector:
    """``num_envs`` envs stepped in turn, with their running episode statistics.

    The envs are auto-reset by hand so the true final observation is stored.
    Observations are kept normalised (``self.obs``, shape ``(num_envs, obs_dim)``).
    """

    def __init__(self, cfg: DQNConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        envs = [make_env(cfg.env_id, cfg.env_kwargs)]
        validate_config(cfg, max_episode_steps(envs[0]))  # before num_envs - 1 more are built
        envs += [make_env(cfg.env_id, cfg.env_kwargs) for _ in range(cfg.num_envs - 1)]
        self.envs = envs
        self.obs_dim, self.n_actions = _spaces(envs[0])
        for env in envs:
            env.action_space.seed(int(rng.integers(2**31)))
        self.shapers = None
        if cfg.progress_potential == ProgressPotential.GEODESIC:
            self.shapers = [geodesic_progress(env) for env in envs]
        self.augment = (
            BatchAugmenter(uav_symmetries(envs[0])) if cfg.symmetry_augmentation else None
        )
        if cfg.random_start_fraction > 0:
            GeodesicProgress.check(envs[0], need_progress=False)
        self.normalise = ObsNormaliser.from_space(
            envs[0].observation_space, enabled=cfg.normalize_obs
        )
        n = cfg.num_envs
        self.obs = np.zeros((n, self.obs_dim), np.float32)
        self.ep_return, self.ep_length = np.zeros(n), np.zeros(n, np.int64)
        self.ep_success, self.ep_collisions = np.zeros(n, bool), np.zeros(n, np.int64)

    def reset(self, e: int, seed: int | None = None) -> np.ndarray:
        """Reset env ``e`` (exploring start, shaping state); its normalised observation."""
        cfg, env = self.cfg, self.envs[e]
        o = env.reset(seed=seed)[0]
        if cfg.random_start_fraction > 0 and self.rng.random() < cfg.random_start_fraction:
            o = exploring_start(env, self.rng)[0]
        if self.shapers is not None:
            self.shapers[e].reset(env)
        self.ep_return[e], self.ep_length[e], self.ep_success[e], self.ep_collisions[e] = (
            0,
            0,
            False,
            0,
        )
        return self.normalise(o)

    def reset_all(self, seeds: np.ndarray) -> None:
        for e in range(self.cfg.num_envs):
            self.obs[e] = self.reset(e, int(seeds[e]))

    def act(self, td_step: TDStep, epsilon: float) -> np.ndarray:
        """Epsilon-greedy actions ``(num_envs,)`` on the online network."""
        n = self.cfg.num_envs
        with torch.inference_mode():
            greedy = td_step.q_values(torch.from_numpy(self.obs)).argmax(dim=1).numpy()
        explore = self.rng.random(n) < epsilon
        return np.where(explore, self.rng.integers(self.n_actions, size=n), greedy)

    def step(self, actions: np.ndarray) -> tuple[tuple[np.ndarray, ...], list[tuple]]:
        """Step every env once. Returns the transitions ``(obs, actions, rewards,
        real_next, terminated, truncated)`` and the finished episodes as
        ``(env, return, length, success, collisions)``; ``self.obs`` moves on
        (to the reset observation where an episode ended)."""
        n = self.cfg.num_envs
        real_next = np.empty_like(self.obs)  # raw until normalised below, all envs at once
        resets: dict[int, np.ndarray] = {}
        finished: list[tuple] = []
        rewards = np.empty(n, np.float32)
        terminated, truncated = np.zeros(n, bool), np.zeros(n, bool)
        for e, env in enumerate(self.envs):
            o, r, term, trunc, info = env.step(int(actions[e]))
            if self.shapers is not None:
                r = self.shapers[e].reward(r, info)
            real_next[e] = o
            rewards[e], terminated[e], truncated[e] = r, term, trunc
            self.ep_return[e] += r
            self.ep_length[e] += 1
            self.ep_success[e] |= bool(info.get("is_success", False))
            self.ep_collisions[e] += bool(info.get("collision", False))
            if term or trunc:
                finished.append((e, float(self.ep_return[e]), int(self.ep_length[e]),
                                 int(self.ep_success[e]), int(self.ep_collisions[e])))  # fmt: skip
                resets[e] = self.reset(e)
        real_next = self.normalise(real_next)
        transitions = (self.obs, actions, rewards, real_next, terminated, truncated)
        next_obs = real_next.copy()
        for e, o in resets.items():
            next_obs[e] = o
        self.obs = next_obs
        return transitions, finished

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _spaces(env: gym.Env) -> tuple[int, int]:
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(f"DQN needs a Discrete action space, {env.spec.id} has {env.action_space}")
    space = env.observation_space
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise ValueError(f"DQN needs a 1-D Box observation space, got {space}")
    return int(space.shape[0]), int(env.action_space.n)
