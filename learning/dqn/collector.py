"""The DQN's collectors: ``num_envs`` envs stepped together, epsilon-greedy.

:func:`make_collector` picks one of two with the same interface (``obs``,
``obs_dim``, ``n_actions``, ``normalise``, ``augment``, ``reset_all``, ``act``,
``step``, ``close``):

* :class:`VectorCollector`: the UavGrid ids (kinematic, thesis or relative
  observations) on their batched vector env,
  :class:`sim.envs.uav_grid_vector.UavGridVectorEnv` with ``same_step`` autoreset:
  one numba call per vector step instead of ``num_envs`` Python steps. Its envs'
  trajectories equal the single envs' bit for bit and it draws from the run's
  generator exactly as :class:`Collector` does, so a run gives the same metrics and
  weights on either (``tests/test_collector_vector.py``).
* :class:`Collector`: every other env, and exploring starts (which the vector env
  cannot do): a plain list stepped in turn, auto-reset by hand so the true final
  observation is stored. That is lighter than ``gymnasium.vector.SyncVectorEnv``,
  whose info-merging dominates at these env speeds (``mjpath/benchmarks/dqn.py``).

A collector owns what is per env during training: reward shaping
(:mod:`learning.dqn.shaping`, :mod:`learning.dqn.shaping_vector`), exploring starts, the
lattice expert's labels (``expert_margin_weight > 0``: :mod:`learning.dqn.expert_labels`;
``step``'s transitions then end with an ``(num_envs, n_actions)`` bool array), and the
running episode statistics (:class:`learning.episode_stats.EpisodeStats`).
"""

from __future__ import annotations

import importlib

import gymnasium as gym
import numpy as np
import torch

from learning.dqn.config import DQNConfig, ProgressPotential, validate_config
from learning.dqn.expert_labels import vector_expert_actions
from learning.dqn.networks import ObsNormaliser
from learning.dqn.shaping import (
    ArmGeodesicProgress,
    GeodesicProgress,
    exploring_start,
    geodesic_progress,
)
from learning.dqn.shaping_vector import VectorGeodesicProgress
from learning.dqn.symmetry import BatchAugmenter, uav_symmetries
from learning.dqn.td_step import TDStep
from learning.env_ids import make_env, make_vec_env
from learning.episode_stats import EpisodeStats
from sim.uav.planning import optimal_thesis_actions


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
            self.shapers = [geodesic_progress(env, repair=cfg.geodesic_repair) for env in envs]
        self.label_experts = cfg.expert_margin_weight > 0
        if self.label_experts and not isinstance(
            self.shapers[0], GeodesicProgress | ArmGeodesicProgress
        ):
            raise ValueError("expert_margin_weight > 0 needs a UavGrid/UavSensor or ArmReach env")
        self.augment = (
            BatchAugmenter(uav_symmetries(envs[0])) if cfg.symmetry_augmentation else None
        )
        if cfg.random_start_fraction > 0:
            GeodesicProgress.check(envs[0], need_progress=False)
        self.normalise = ObsNormaliser.from_space(
            envs[0].observation_space, enabled=cfg.normalize_obs
        )
        self.obs = np.zeros((cfg.num_envs, self.obs_dim), np.float32)
        self.stats = EpisodeStats(cfg.num_envs)

    def reset(self, e: int, seed: int | None = None) -> np.ndarray:
        """Reset env ``e`` (exploring start, shaping state); its normalised observation."""
        cfg, env = self.cfg, self.envs[e]
        o = env.reset(seed=seed)[0]
        if cfg.random_start_fraction > 0 and self.rng.random() < cfg.random_start_fraction:
            o = exploring_start(env, self.rng)[0]
        if self.shapers is not None:
            self.shapers[e].reset(env)
        self.stats.clear(e)
        return self.normalise(o)

    def reset_all(self, seeds: np.ndarray) -> None:
        for e in range(self.cfg.num_envs):
            self.obs[e] = self.reset(e, int(seeds[e]))

    def act(self, td_step: TDStep, epsilon: float) -> np.ndarray:
        """Epsilon-greedy actions ``(num_envs,)`` on the online network."""
        return _epsilon_greedy(td_step, self.obs, epsilon, self.rng, self.n_actions)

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
        expert = np.zeros((n, self.n_actions), bool) if self.label_experts else None
        for e, env in enumerate(self.envs):
            if expert is not None:  # the state the action is taken in, before the step
                shaper = self.shapers[e]
                if isinstance(shaper, ArmGeodesicProgress):
                    expert[e] = shaper.expert_actions()
                else:
                    task = env.unwrapped.task
                    expert[e] = optimal_thesis_actions(task.plus, shaper.field, tuple(task.index))
            o, r, term, trunc, info = env.step(int(actions[e]))
            if self.shapers is not None:
                r = self.shapers[e].reward(r, info)
            real_next[e] = o
            rewards[e], terminated[e], truncated[e] = r, term, trunc
            self.stats.add_one(
                e, r, bool(info.get("is_success", False)), bool(info.get("collision", False))
            )
            if term or trunc:
                finished.append(self.stats.finish(e))
                resets[e] = self.reset(e)
        real_next = self.normalise(real_next)
        transitions = (self.obs, actions, rewards, real_next, terminated, truncated)
        if expert is not None:
            transitions += (expert,)
        next_obs = real_next.copy()
        for e, o in resets.items():
            next_obs[e] = o
        self.obs = next_obs
        return transitions, finished

    def close(self) -> None:
        for env in self.envs:
            env.close()


class VectorCollector:
    """:class:`Collector` on the batched UavGrid vector env (same interface, same draws).

    What keeps a run identical to :class:`Collector`'s: the ``num_envs`` generator draws
    that seed the list's action spaces are made here too (and thrown away: nothing
    samples those spaces); ``reset(seed=[...])`` seeds env e as ``envs[e].reset(seed=)``
    does; the autoresets are unseeded on each env's own generator, as the list's
    ``env.reset()``; the shaped rewards are the per-env shaper's floats
    (:class:`learning.dqn.shaping_vector.VectorGeodesicProgress`).
    """

    def __init__(self, cfg: DQNConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        single = make_env(cfg.env_id, cfg.env_kwargs)  # validation, spaces, symmetries
        validate_config(cfg, max_episode_steps(single))
        self.obs_dim, self.n_actions = _spaces(single)
        self.augment = BatchAugmenter(uav_symmetries(single)) if cfg.symmetry_augmentation else None
        self.normalise = ObsNormaliser.from_space(
            single.observation_space, enabled=cfg.normalize_obs
        )
        single.close()
        self.envs = make_vec_env(
            cfg.env_id, cfg.num_envs, cfg.env_kwargs, autoreset_mode="same_step"
        )
        for _ in range(cfg.num_envs):
            rng.integers(2**31)  # Collector seeds each env's action space with such a draw
        self.shaper = None
        if cfg.progress_potential == ProgressPotential.GEODESIC:
            self.shaper = VectorGeodesicProgress(self.envs)
        self.label_experts = cfg.expert_margin_weight > 0
        self.obs = np.zeros((cfg.num_envs, self.obs_dim), np.float32)
        self.stats = EpisodeStats(cfg.num_envs)

    @staticmethod
    def supports(cfg: DQNConfig) -> bool:
        """Can ``cfg`` be collected on the vector env? (A UavGrid id with a vector entry
        point, kinematic steps, thesis/relative observations, no exploring starts; the arm's
        ``geodesic_repair`` goes to :class:`Collector`, which refuses it on the UAV.)"""
        if (
            cfg.random_start_fraction > 0
            or cfg.geodesic_repair
            or not cfg.env_id.startswith("mjpath/")
        ):
            return False
        importlib.import_module("sim.envs")
        spec = gym.registry.get(cfg.env_id)
        if spec is None or spec.vector_entry_point is None:
            return False
        kwargs = dict(cfg.env_kwargs)
        return str(kwargs.get("mode", "kinematic")) == "kinematic" and str(
            kwargs.get("obs_mode", "thesis")
        ) in ("thesis", "relative")

    def reset_all(self, seeds: np.ndarray) -> None:
        """A sync point: every env reset from ``seeds`` (one per env), statistics cleared."""
        o, _ = self.envs.reset(seed=[int(s) for s in seeds])
        if self.shaper is not None:
            self.shaper.reset()
        self.obs = self.normalise(o)
        self.stats.clear()

    def act(self, td_step: TDStep, epsilon: float) -> np.ndarray:
        """Epsilon-greedy actions ``(num_envs,)`` on the online network."""
        return _epsilon_greedy(td_step, self.obs, epsilon, self.rng, self.n_actions)

    def step(self, actions: np.ndarray) -> tuple[tuple[np.ndarray, ...], list[tuple]]:
        """:meth:`Collector.step`: the transitions and the finished episodes of one
        vector step; ``self.obs`` moves on."""
        expert = None
        if self.label_experts:  # the states the actions are taken in, before the step
            base = self.envs.unwrapped
            expert = vector_expert_actions(
                self.shaper.fields, base.edge_tables, base.waypoint_index
            )
        next_obs, r, terminated, truncated, info = self.envs.step(actions.astype(np.int64))
        if self.shaper is not None:
            r = self.shaper.reward(r, info)
        done = terminated | truncated
        real_next = next_obs.copy()
        if done.any():
            real_next[done] = np.stack(info["final_obs"][done])
        finished = self.stats.add_vector(r, info, done)
        transitions = (self.obs, actions, r.astype(np.float32), self.normalise(real_next),
                       terminated, truncated)  # fmt: skip
        if expert is not None:
            transitions += (expert,)
        self.obs = self.normalise(next_obs)
        return transitions, finished

    def close(self) -> None:
        self.envs.close()


def make_collector(
    cfg: DQNConfig, rng: np.random.Generator, vector: bool | None = None
) -> Collector | VectorCollector:
    """The collector for ``cfg``: the vector env where it :meth:`VectorCollector.supports`
    the run (``vector=None``), or the one asked for (``True`` where it cannot is a ValueError)."""
    supported = VectorCollector.supports(cfg)
    if vector and not supported:
        raise ValueError(f"{cfg.env_id} with these settings cannot be collected on a vector env")
    return (
        VectorCollector(cfg, rng)
        if (supported if vector is None else vector)
        else Collector(cfg, rng)
    )


def _epsilon_greedy(
    td_step: TDStep, obs: np.ndarray, epsilon: float, rng: np.random.Generator, n_actions: int
) -> np.ndarray:
    n = len(obs)
    with torch.inference_mode():
        greedy = td_step.q_values(torch.from_numpy(obs)).argmax(dim=1).numpy()
    explore = rng.random(n) < epsilon
    return np.where(explore, rng.integers(n_actions, size=n), greedy)


def _spaces(env: gym.Env) -> tuple[int, int]:
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(f"DQN needs a Discrete action space, {env.spec.id} has {env.action_space}")
    space = env.observation_space
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise ValueError(f"DQN needs a 1-D Box observation space, got {space}")
    return int(space.shape[0]), int(env.action_space.n)
