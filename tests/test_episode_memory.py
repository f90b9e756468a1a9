"""The arm's episode memory (learning/dqn/episode_memory.py): a Q-policy that cannot repeat a
loop. The UAV's is in tests/test_episode_memory_uav.py."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

import sim  # noqa: F401  (registers the mjpath ids)
from learning.dqn.config import DQNConfig, validate_config
from learning.dqn.episode_memory import EpisodeMemoryPolicy, joints_section
from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.dqn.train import train
from learning.evaluation.harness import QPolicy
from learning.evaluation.policies import load_policy
from learning.experiments import runs
from mjpath.commands import evaluate as evaluate_cmd

ARM = "mjpath/ArmReach-v0"
IDENTITY = ObsNormaliser(np.zeros(1, np.float32), np.ones(1, np.float32))  # broadcasts


class TwoCycleQ(nn.Module):
    """Prefers +yaw on even yaw steps from home and -yaw on odd ones, then the shoulder: a
    greedy policy moves the yaw joint back and forth for ever."""

    def __init__(self, joints: slice, delta: float, n_actions: int = 8) -> None:
        super().__init__()
        self.joints, self.delta, self.n_actions = joints, delta, n_actions

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        step = torch.round(obs[:, self.joints][:, 0] / self.delta).long()
        q = torch.zeros(len(obs), self.n_actions)
        q[:, 2] = 1.0  # the second choice everywhere: raise the shoulder
        q[step % 2 == 0, 0] = 2.0
        q[step % 2 == 1, 1] = 2.0
        return q


def _walk(policy, env: gym.Env, steps: int, seed: int = 5):
    """(lattice point, action) of each step of one episode, and whether it reached the goal."""
    obs, info = env.reset(seed=seed)
    joints, delta = joints_section(env)
    origin = obs[joints].astype(np.float64)
    policy.reset(0, env, obs, info)
    pairs = []
    for _ in range(steps):
        action = int(policy.act(obs[None], np.array([0]))[0])
        pairs.append((tuple(np.rint((obs[joints] - origin) / delta).astype(int)), action))
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            return pairs, bool(info["is_success"])
    return pairs, False


def _repeats_before_all_tried(pairs) -> int:
    """Steps that took a move already taken from the same point while another was untried."""
    tried: dict[tuple, set[int]] = {}
    bad = 0
    for point, action in pairs:
        seen = tried.setdefault(point, set())
        bad += action in seen and len(seen) < 8
        seen.add(action)
    return bad


def test_the_memory_breaks_a_two_cycle_the_greedy_policy_keeps():
    env = gym.make(ARM, observe_joints=True)
    joints, delta = joints_section(env)
    q = TwoCycleQ(joints, delta)
    greedy_pairs, _ = _walk(QPolicy(q, IDENTITY), env, 40)
    assert len({p for p, _ in greedy_pairs}) == 2  # the sibling: greedy never leaves the cycle
    assert _repeats_before_all_tried(greedy_pairs) > 30
    memory_pairs, _ = _walk(EpisodeMemoryPolicy(q, IDENTITY), env, 40)
    assert _repeats_before_all_tried(memory_pairs) == 0
    assert len({p for p, _ in memory_pairs}) > 10  # it moves on instead
    env.close()


def _random_network_among_boxes(seed: int):
    """An ArmReachObstacles env with joints and bump flags, and an untrained Q-network for it."""
    torch.manual_seed(seed)
    env = gym.make("mjpath/ArmReachObstacles-v0", observe_joints=True, observe_blocked=True)
    q = QNetwork(env.observation_space.shape[0], 8, (32,))
    return env, q, ObsNormaliser.from_space(env.observation_space)


def test_a_random_network_never_repeats_a_move_from_a_point_while_one_is_untried():
    env, q, norm = _random_network_among_boxes(0)
    stuck = 0
    for seed in range(3):
        greedy, _ = _walk(QPolicy(q, norm), env, 120, seed)
        stuck += _repeats_before_all_tried(greedy)
        memory, _ = _walk(EpisodeMemoryPolicy(q, norm), env, 120, seed)
        assert _repeats_before_all_tried(memory) == 0
    assert stuck > 0  # the sibling: the check catches a policy that repeats itself
    env.close()


def test_the_memory_never_overrides_the_network_with_a_flagged_move():
    env, q, norm = _random_network_among_boxes(1)
    start = sum(size for name, size in env.unwrapped.task.sections[:-1])
    policy = EpisodeMemoryPolicy(q, norm)
    overrides = flagged_greedy = 0
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        policy.reset(0, env, obs, info)
        for _ in range(120):
            greedy = int(q(torch.from_numpy(norm(obs[None]))).argmax())
            action = int(policy.act(obs[None], np.array([0]))[0])
            flags = obs[start:]
            if action != greedy:
                overrides += 1
                assert flags[action] == 0 or flags.all()
            flagged_greedy += bool(flags[greedy])
            obs, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
    assert overrides > 0 and flagged_greedy > 0  # both kinds of step happened
    env.close()


def test_trials_start_with_an_empty_memory():
    env = gym.make(ARM, observe_joints=True)
    joints, delta = joints_section(env)
    policy = EpisodeMemoryPolicy(TwoCycleQ(joints, delta), IDENTITY)
    first, _ = _walk(policy, env, 10)
    again, _ = _walk(policy, env, 10)
    assert first == again  # the same trial again acts the same: nothing carried over
    env.close()


def test_the_memory_needs_the_arm_joints():
    with pytest.raises(ValueError, match="observe_joints"):
        joints_section(gym.make(ARM))
    with pytest.raises(ValueError, match="neither an ArmReach nor a UavGrid env"):
        joints_section(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match=r"episode_memory: .*neither an ArmReach nor a UavGrid"):
        validate_config(DQNConfig(env_id="CartPole-v1", episode_memory=True))
    with pytest.raises(ValueError, match="episode_memory: an ArmReach env needs observe_joints"):
        validate_config(DQNConfig(env_id=ARM, episode_memory=True))


def _checkpoint(path, env_kwargs: dict, config: dict) -> None:
    env = gym.make(ARM, **env_kwargs)
    q = QNetwork(env.observation_space.shape[0], 8, (16,))
    norm = ObsNormaliser.from_space(env.observation_space)
    runs.save_policy_checkpoint(path, q, norm, hidden=(16,), config=config, env_id=ARM,
                                env_kwargs=env_kwargs)  # fmt: skip
    env.close()


def test_a_checkpoint_acts_as_its_config_says_unless_told(tmp_path):
    path = tmp_path / "checkpoint.safetensors"
    _checkpoint(path, {"observe_joints": True}, {"episode_memory": True})
    assert isinstance(load_policy(path)[0], EpisodeMemoryPolicy)
    greedy = load_policy(path, "greedy")[0]
    assert isinstance(greedy, QPolicy) and not isinstance(greedy, EpisodeMemoryPolicy)
    _checkpoint(path, {"observe_joints": True}, {})
    assert not isinstance(load_policy(path)[0], EpisodeMemoryPolicy)
    assert isinstance(load_policy(path, "memory")[0], EpisodeMemoryPolicy)
    with pytest.raises(ValueError, match="acting"):
        load_policy(path, "clairvoyant")


def test_evaluate_refuses_the_memory_without_joints_in_one_line(tmp_path, capsys):
    path = tmp_path / "checkpoint.safetensors"
    _checkpoint(path, {}, {})
    out = tmp_path / "report.json"
    argv = ["--checkpoint", str(path), "--acting", "memory", "--trials", "2", "--repeats", "1",
            "--json", str(out)]  # fmt: skip
    assert evaluate_cmd.main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "observe_joints" in err[0]
    assert not out.exists()


def test_the_memory_leaves_training_unchanged():
    base = DQNConfig(env_id=ARM, env_kwargs={"observe_joints": True, "max_steps": 40},
                     total_steps=600, learning_starts=200, hidden=(16,), seed=3)  # fmt: skip
    plain = train(base)
    memory = train(DQNConfig(**{**base.__dict__, "episode_memory": True}))
    a, b = plain.q_network.state_dict(), memory.q_network.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
