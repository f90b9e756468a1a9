"""The peers of ``mjpath bench time_to_99``: Stable-Baselines3's DQN and PPO, SBX's DQN.

Each trains on the env the ``pqn-d4`` and ``best-d4`` presets train on (same id, same
``env_kwargs``; none of our training-side extras: no geodesic shaping, no symmetry
augmentation, no expert margin, no observation normaliser), with the hyperparameters a
user takes from rl-baselines3-zoo (rl-zoo3), discrete control. Its ``hyperparams/*.yml``
has no entry for our env; the closest is LunarLander-v2 (a low-dimensional vector
observation, a handful of discrete actions, a shaped reward, episodes of a few hundred
steps), so both take that entry as it stands (read at the zoo's commits ce95481 for
``dqn.yml``, 208b6fd for ``ppo.yml``):

* ``sb3-dqn``, ``sbx-dqn``: ``hyperparams/dqn.yml`` ``LunarLander-v2`` ("Tuned"):
  learning rate 6.3e-4, batch 128, buffer 50 000, learning starts 0, gamma 0.99, target
  update every 250 steps, train every 4 steps with ``gradient_steps=-1`` (as many gradient
  steps as env steps collected), exploration fraction 0.12 to a final epsilon 0.1,
  ``net_arch=[256, 256]``; one env (the zoo's default ``n_envs``).
* ``sb3-ppo``: ``hyperparams/ppo.yml`` ``LunarLander-v2``: 16 envs, ``n_steps=1024``,
  batch 64, gae lambda 0.98, gamma 0.999, 4 epochs, entropy coefficient 0.01 (SB3's defaults
  otherwise: learning rate 3e-4, clip 0.2, ``net_arch`` 64-64). The 16 envs are our batched
  ``VectorEnv`` seen through :class:`VecEnvAdapter`, the vector env PQN trains on.

The budget (total env steps, which the exploration fraction is relative to) is that of
our learner of the same kind: ``best-d4``'s 560 000 for the DQNs, ``pqn-d4``'s 2 000 000
for PPO; the wall cap of the benchmark usually ends a run first. Torch gets the two
threads our presets use. The model stays in memory: it is scored through
:func:`learning.evaluation.harness.evaluate` by :class:`PeerPolicy` (greedy:
``predict(deterministic=True)``; or the episode memory on the model's own action scores,
as ours with ``--acting memory``) and never saved or loaded (SB3's files are pickles).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from learning.dqn.episode_memory import EpisodeMemory
from learning.dqn.presets import get_preset
from learning.env_ids import make_env, make_vec_env

#: the peers, and the distribution each needs (the ``bench`` extra, ``make setup-bench``)
PEERS = {"sb3-dqn": "stable_baselines3", "sb3-ppo": "stable_baselines3", "sbx-dqn": "sbx"}
#: hyperparams/dqn.yml LunarLander-v2 of rl-baselines3-zoo (the module docstring)
ZOO_DQN = {
    "learning_rate": 6.3e-4, "batch_size": 128, "buffer_size": 50_000, "learning_starts": 0,
    "gamma": 0.99, "target_update_interval": 250, "train_freq": 4, "gradient_steps": -1,
    "exploration_fraction": 0.12, "exploration_final_eps": 0.1,
    "policy_kwargs": {"net_arch": [256, 256]},
}  # fmt: skip
#: hyperparams/ppo.yml LunarLander-v2 of rl-baselines3-zoo (``n_envs`` 16, the rest to PPO)
ZOO_PPO = {"n_steps": 1024, "batch_size": 64, "gae_lambda": 0.98, "gamma": 0.999,
           "n_epochs": 4, "ent_coef": 0.01}  # fmt: skip
PPO_ENVS = 16
BUDGET = {"sb3-dqn": 560_000, "sbx-dqn": 560_000, "sb3-ppo": 2_000_000}
TORCH_THREADS = 2


def settings(learner: str) -> dict[str, Any]:
    """What ``learner`` trains with, for the JSON: the zoo entry, its envs and budget."""
    ppo = learner == "sb3-ppo"
    return {
        "zoo_entry": f"hyperparams/{'ppo' if ppo else 'dqn'}.yml LunarLander-v2",
        "hyperparameters": ZOO_PPO if ppo else ZOO_DQN,
        "n_envs": PPO_ENVS if ppo else 1,
        "total_steps": BUDGET[learner],
        "torch_threads": TORCH_THREADS,
    }


def missing(learner: str) -> str | None:
    """Why ``learner`` cannot run here (its package is not installed), or None."""
    package = PEERS[learner]
    if importlib.util.find_spec(package) is None:
        name = {"stable_baselines3": "stable-baselines3", "sbx": "sbx-rl"}[package]
        return f"{learner}: {name} is not installed (make setup-bench)"
    return None


def env_spec() -> tuple[str, dict[str, Any]]:
    """The env id and kwargs the peers train on: ``best-d4``'s (``pqn-d4`` has the same)."""
    cfg = get_preset("best-d4").config
    return cfg.env_id, dict(cfg.env_kwargs)


class PeerPolicy:
    """:class:`learning.evaluation.harness.Policy` of an SB3/SBX model: its greedy action, or
    with ``memory`` the episode memory (:class:`learning.dqn.episode_memory.EpisodeMemory`) on
    its action scores: the DQNs' Q-values, PPO's action logits."""

    def __init__(self, model: Any, name: str, memory: bool = False) -> None:
        self.model = model
        self.memory = EpisodeMemory() if memory else None
        self.name = f"{name}+memory" if memory else name

    def reset(self, slot: int, env: Any, obs: np.ndarray, info: dict[str, Any]) -> None:
        if self.memory is not None:
            self.memory.reset(slot, env, obs)

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if self.memory is not None:
            return self.memory.choose(obs, self.scores(obs), slots)
        actions, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(actions, np.int64).reshape(len(obs))

    def scores(self, obs: np.ndarray) -> np.ndarray:
        """``(B, n_actions)``: the scores whose argmax is the model's greedy action."""
        policy = self.model.policy
        if hasattr(policy, "qf_state"):  # SBX's DQN (JAX)
            state = policy.qf_state
            return np.asarray(state.apply_fn(state.params, obs))
        with torch.no_grad():
            tensor, _ = policy.obs_to_tensor(obs)
            if hasattr(policy, "q_net"):  # SB3's DQN
                return policy.q_net(tensor).cpu().numpy()
            return policy.get_distribution(tensor).distribution.logits.cpu().numpy()  # PPO


def vec_env_adapter(env_id: str, env_kwargs: dict[str, Any], num_envs: int) -> Any:
    """Our batched ``VectorEnv`` (same-step autoreset) as an SB3 ``VecEnv``."""
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    class VecEnvAdapter(VecEnv):
        """SB3's ``VecEnv`` contract over a gymnasium ``VectorEnv`` that resets in the step:
        ``dones = terminated | truncated``, the last observation of an ended episode in
        ``info["terminal_observation"]``, ``info["TimeLimit.truncated"]`` where it was cut."""

        def __init__(self) -> None:
            self.venv = make_vec_env(env_id, num_envs, env_kwargs, autoreset_mode="same_step")
            space = self.venv.single_observation_space
            super().__init__(num_envs, space, self.venv.single_action_space)
            self._actions = np.zeros(num_envs, np.int64)

        def reset(self) -> np.ndarray:
            seeds = None if self._seeds[0] is None else [int(s) for s in self._seeds]
            obs, _ = self.venv.reset(seed=seeds)
            self._reset_seeds()
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.asarray(actions, np.int64).reshape(num_envs)

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
            obs, reward, terminated, truncated, info = self.venv.step(self._actions)
            dones = terminated | truncated
            infos: list[dict[str, Any]] = [{} for _ in range(num_envs)]
            for e in np.flatnonzero(dones):
                infos[e]["terminal_observation"] = info["final_obs"][e]
                infos[e]["TimeLimit.truncated"] = bool(truncated[e] and not terminated[e])
            return obs, reward.astype(np.float32), dones, infos

        def close(self) -> None:
            self.venv.close()

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self.venv, attr_name)] * len(self._get_indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            raise NotImplementedError("the batched env has no per-env attributes to set")

        def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any):
            raise NotImplementedError("the batched env has no per-env methods")

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            return [False] * len(self._get_indices(indices))

    return VecEnvAdapter()


def make_model(learner: str, seed: int) -> Any:
    """The untrained SB3/SBX model of ``learner`` on :func:`env_spec`'s env (see the docstring)."""
    env_id, env_kwargs = env_spec()
    if learner == "sb3-ppo":
        from stable_baselines3 import PPO

        venv = vec_env_adapter(env_id, env_kwargs, PPO_ENVS)
        return PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **ZOO_PPO)
    if learner == "sb3-dqn":
        from stable_baselines3 import DQN
    else:
        from sbx import DQN
    extra = {"device": "cpu"} if learner == "sb3-dqn" else {}
    env = make_env(env_id, env_kwargs)
    return DQN("MlpPolicy", env, seed=seed, verbose=0, **extra, **ZOO_DQN)


def train_peer(learner: str, seed: int, total_steps: int, every: int,
               on_sync: Callable[[int, PeerPolicy], None],
               past_cap: Callable[[], bool], memory: bool = False) -> tuple[int, PeerPolicy]:  # fmt: skip
    """Train ``learner`` for ``total_steps`` env steps; ``on_sync(steps, policy)`` every
    ``every`` env steps, and once more as soon as ``past_cap()`` (then it is expected to
    raise, which ends the training). Returns the env steps done and the policy (scored
    with the episode memory when ``memory``)."""
    from stable_baselines3.common.callbacks import BaseCallback

    threads = torch.get_num_threads()
    torch.set_num_threads(TORCH_THREADS)
    try:
        model = make_model(learner, seed)
        policy = PeerPolicy(model, learner, memory)

        class Sync(BaseCallback):
            def __init__(self) -> None:
                super().__init__()
                self.next_sync = every

            def _on_step(self) -> bool:
                steps = self.num_timesteps
                if steps >= self.next_sync:
                    self.next_sync += every * max(1, (steps - self.next_sync) // every + 1)
                    on_sync(steps, policy)
                elif past_cap():
                    on_sync(steps, policy)
                return True

        model.learn(total_timesteps=total_steps, callback=Sync())
        return int(model.num_timesteps), policy
    finally:
        torch.set_num_threads(threads)
