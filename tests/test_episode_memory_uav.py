"""The episode memory on UavGrid (learning/dqn/episode_memory.py): it keys on the waypoint.

The memory reads the agent position (entries 0-2: metres in the thesis observation, units
of lambda in the relative one) as a lattice point. Known answers: the point it reads is the
env's own waypoint index at every step; a two-cycle Q-function (x+ then x- for ever) keeps
its greedy policy at two waypoints (the sibling) and the memory moves it on; the bump flags
are the last six entries; a memory on an env without a position is one error naming it.
The DQN and PQN configs accept it on UavGrid and name the problem elsewhere.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

import sim  # noqa: F401  (registers the mjpath ids)
from learning.dqn.config import DQNConfig, validate_config
from learning.dqn.episode_memory import EpisodeMemoryPolicy, memory_sections
from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.evaluation.harness import QPolicy
from learning.evaluation.policies import load_policy
from learning.experiments import runs
from learning.pqn.config import PQNConfig
from learning.pqn.config import validate_config as validate_pqn

D4 = "mjpath/UavGrid-D4-v0"
IDENTITY = ObsNormaliser(np.zeros(1, np.float32), np.ones(1, np.float32))  # broadcasts


class XCycleQ(nn.Module):
    """Prefers x+ (action 4) on even x steps and x- (5) on odd ones, then z+ (0): greedy
    moves back and forth along x for ever."""

    def __init__(self, position: slice, step: float) -> None:
        super().__init__()
        self.position, self.step = position, step

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = torch.round(obs[:, self.position][:, 0] / self.step).long()
        q = torch.zeros(len(obs), 6)
        q[:, 0] = 1.0
        q[x % 2 == 0, 4] = 2.0
        q[x % 2 == 1, 5] = 2.0
        return q


def _walk(policy, env: gym.Env, steps: int, seed: int = 3) -> list[tuple[int, ...]]:
    """The waypoint index of every step of one episode (the env's own, not the policy's)."""
    obs, info = env.reset(seed=seed)
    policy.reset(0, env, obs, info)
    task = env.unwrapped.task
    points = []
    for _ in range(steps):
        points.append(tuple(int(v) for v in task.world.lattice.index(task.position)))
        obs, _, term, trunc, _ = env.step(int(policy.act(obs[None], np.array([0]))[0]))
        if term or trunc:
            break
    return points


@pytest.mark.parametrize("obs_mode", ["thesis", "relative"])
def test_the_memory_reads_the_envs_own_waypoint(obs_mode):
    env = gym.make(D4, obs_mode=obs_mode, observe_blocked=True)
    position, step, blocked = memory_sections(env)
    assert blocked == slice(env.observation_space.shape[0] - 6, env.observation_space.shape[0])
    task = env.unwrapped.task
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(30):
        read = np.rint(obs[position].astype(np.float64) / step).astype(int)
        assert (read == task.world.lattice.index(task.position)).all()
        assert np.array_equal(obs[blocked], task.blocked().astype(np.float32))
        obs, _, term, trunc, _ = env.step(int(rng.integers(6)))
        if term or trunc:
            obs, _ = env.reset()
    env.close()


@pytest.mark.parametrize("obs_mode", ["thesis", "relative"])
def test_the_memory_breaks_an_x_cycle_the_greedy_policy_keeps(obs_mode):
    env = gym.make(D4, obs_mode=obs_mode)
    position, step, _ = memory_sections(env)
    q = XCycleQ(position, step)
    greedy = _walk(QPolicy(q, IDENTITY), env, 40)
    assert len(set(greedy)) == 2  # the sibling: greedy never leaves the two waypoints
    memory = _walk(EpisodeMemoryPolicy(q, IDENTITY), env, 40)
    assert len(set(memory)) > 4  # it moves on instead
    env.close()


def test_an_env_without_a_position_is_one_error_naming_it():
    with pytest.raises(ValueError, match="obs_mode 'sensor'"):
        memory_sections(gym.make("mjpath/UavSensor-v0"))
    with pytest.raises(ValueError, match="neither an ArmReach nor a UavGrid"):
        memory_sections(gym.make("CartPole-v1"))


def test_the_configs_accept_the_memory_on_uavgrid_and_name_the_problem_elsewhere():
    validate_config(DQNConfig(env_id=D4, env_kwargs={"obs_mode": "relative"}, episode_memory=True))
    validate_pqn(PQNConfig(env_id=D4, episode_memory=True))
    with pytest.raises(ValueError, match="episode_memory: a UavGrid env needs obs_mode"):
        validate_config(
            DQNConfig(env_id=D4, env_kwargs={"obs_mode": "sensor"}, episode_memory=True)
        )
    with pytest.raises(ValueError, match=r"episode_memory: .*neither an ArmReach nor a UavGrid"):
        validate_pqn(PQNConfig(env_id="CartPole-v1", episode_memory=True))


def test_a_pqn_checkpoint_acts_with_the_memory_its_config_asks_for(tmp_path):
    env = gym.make(D4)
    path = tmp_path / "checkpoint.safetensors"
    q = QNetwork(env.observation_space.shape[0], 6, (16,))
    norm = ObsNormaliser.from_space(env.observation_space)
    for memory in (True, False):
        runs.save_policy_checkpoint(path, q, norm, hidden=(16,), env_id=D4, env_kwargs={},
                                    config={"algo": "pqn", "episode_memory": memory})  # fmt: skip
        policy, _ = load_policy(path)
        assert isinstance(policy, EpisodeMemoryPolicy) is memory
        assert isinstance(load_policy(path, "memory")[0], EpisodeMemoryPolicy)
    env.close()
