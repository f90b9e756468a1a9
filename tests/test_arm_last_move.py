"""ArmReach's ``observe_last_move``: the previous action one-hot at the end of the observation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import sim  # noqa: F401  (registers the mjpath ids)

ENV_ID = "mjpath/ArmReachObstacles-v0"


def _last_move(env: gym.Env, obs: np.ndarray) -> np.ndarray:
    sections = dict(env.unwrapped.task.sections)
    assert list(sections)[-1] == "last_move" and sections["last_move"] == 8
    return obs[-8:]


def test_the_observation_ends_with_the_previous_action():
    env = gym.make(ENV_ID, observe_blocked=True, observe_last_move=True)  # env checker on
    obs, _ = env.reset(seed=3)
    assert obs.shape == env.observation_space.shape
    assert not _last_move(env, obs).any()  # nothing yet this episode
    for action in (4, 5, 0, 0):
        obs, *_ = env.step(action)
        assert env.observation_space.contains(obs)
        assert np.array_equal(_last_move(env, obs), np.eye(8)[action])
    obs, _ = env.reset()
    assert not _last_move(env, obs).any()  # a new episode forgets it


def test_without_it_the_observation_has_no_last_move():
    plain = gym.make(ENV_ID, observe_blocked=True)
    with_it = gym.make(ENV_ID, observe_blocked=True, observe_last_move=True)
    assert "last_move" not in dict(plain.unwrapped.task.sections)
    a, _ = plain.reset(seed=3)
    b, _ = with_it.reset(seed=3)
    assert np.array_equal(b[:-8], a)  # the same observation, the 8 entries appended
