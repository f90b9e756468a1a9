"""PQN's envs: ``num_envs`` of one id stepped together, same-step autoreset, shaped rewards.

:class:`VecSource` builds the batched UavGrid vector env where the id has one
(:mod:`sim.envs.uav_grid_vector`: one numba call a step), else gymnasium's
``SyncVectorEnv`` over single envs, both with ``autoreset_mode="same_step"`` so that a
step's true final observation (``info["final_obs"]``) is at hand for the Q(lambda)
bootstrap of a truncated episode. It keeps the observations normalised, applies the
geodesic potential on UavGrid (:class:`learning.dqn.shaping_vector.VectorGeodesicProgress`)
and the running episode statistics (:class:`learning.episode_stats.EpisodeStats`).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from learning.dqn.expert_labels import vector_expert_actions
from learning.dqn.networks import ObsNormaliser
from learning.dqn.shaping_vector import VectorGeodesicProgress
from learning.dqn.symmetry import BatchAugmenter, uav_symmetries
from learning.env_ids import make_env, make_vec_env
from learning.episode_stats import EpisodeStats, Finished
from learning.pqn.config import PQNConfig


@dataclass
class Step:
    """One vector step: what the learner needs of it, normalised, ``(N, ...)`` arrays."""

    reward: np.ndarray  #: float32, shaped
    terminated: np.ndarray  #: bool
    truncated: np.ndarray  #: bool
    final_obs: np.ndarray  #: the ended envs' true last observations ``(k, obs_dim)``
    ended: np.ndarray  #: int64 indices of the envs whose episode ended (the rows of final_obs)
    finished: list[Finished]  #: (env, return, length, success, collisions)
    expert: (
        np.ndarray | None
    )  #: bool ``(N, n_actions)``: the lattice expert's moves from the step's states


class VecSource:
    """The vector env of a run, its normaliser, shaper and episode statistics."""

    def __init__(self, cfg: PQNConfig) -> None:
        single = make_env(cfg.env_id, cfg.env_kwargs)
        if not isinstance(single.action_space, gym.spaces.Discrete):
            raise ValueError(
                f"PQN needs a Discrete action space, {cfg.env_id} has {single.action_space}"
            )
        space = single.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"PQN needs a 1-D Box observation space, got {space}")
        self.obs_dim, self.n_actions = int(space.shape[0]), int(single.action_space.n)
        self.normalise = ObsNormaliser.from_space(space, enabled=cfg.normalize_obs)
        spec = gym.registry[cfg.env_id]
        self.augment = None
        if cfg.symmetry_augmentation:
            try:  # the UavGrid envs' mirror/rotation group; other envs have none
                self.augment = BatchAugmenter(uav_symmetries(single))
            except ValueError:
                pass
        single.close()
        self.batched = spec.vector_entry_point is not None
        if self.batched:
            self.envs = make_vec_env(cfg.env_id, cfg.num_envs, cfg.env_kwargs,
                                     autoreset_mode="same_step")  # fmt: skip
        else:
            self.envs = make_vec_env(cfg.env_id, cfg.num_envs, cfg.env_kwargs, mode="sync",
                                     vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})  # fmt: skip
        self.shaper = (
            VectorGeodesicProgress(self.envs) if cfg.geodesic_potential and self.batched else None
        )
        self.label_experts = cfg.expert_margin_weight > 0
        if self.label_experts and self.shaper is None:
            raise ValueError("expert_margin_weight > 0 needs a UavGrid env with geodesic_potential")
        self.obs = np.zeros((cfg.num_envs, self.obs_dim), np.float32)
        self.stats = EpisodeStats(cfg.num_envs)

    def reset_all(self, seeds: np.ndarray) -> None:
        """A sync point: every env reset from ``seeds`` (one per env), statistics cleared."""
        obs, _ = self.envs.reset(seed=[int(s) for s in seeds])
        if self.shaper is not None:
            self.shaper.reset()
        self.obs = self.normalise(obs)
        self.stats.clear()

    def step(self, actions: np.ndarray) -> Step:
        """Step every env; ``self.obs`` moves on to the next (possibly reset) observations."""
        expert = None
        if self.label_experts:  # the states the actions are taken in, before the step
            base = self.envs.unwrapped
            expert = vector_expert_actions(
                self.shaper.fields, base.edge_tables, base.waypoint_index
            )
        obs, reward, terminated, truncated, info = self.envs.step(actions.astype(np.int64))
        if self.shaper is not None:
            reward = self.shaper.reward(reward, info)
        done = terminated | truncated
        ended = np.flatnonzero(done)
        final = (
            self.normalise(np.stack(info["final_obs"][ended]))
            if len(ended)
            else np.zeros((0, self.obs_dim), np.float32)
        )
        finished = self.stats.add_vector(reward, info, done)
        self.obs = self.normalise(obs)
        return Step(np.asarray(reward, np.float32), np.asarray(terminated, bool),
                    np.asarray(truncated, bool), final, ended, finished, expert)  # fmt: skip

    def close(self) -> None:
        self.envs.close()
