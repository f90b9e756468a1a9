"""Vector geodesic progress gives the per-env shaper's rewards, float for float."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sim  # noqa: F401  (registers the ids)
from learning.dqn.shaping import GeodesicProgress
from learning.dqn.shaping_vector import VectorGeodesicProgress

ENV = "mjpath/UavGrid-D4-v0"
KWARGS = {"obs_mode": "relative", "reward_mode": "progress", "collision_penalty": 1.0,
          "max_steps": 12, "observe_blocked": True, "layout_episodes": 4}  # fmt: skip


class _AfterReset:
    """The vector env, but reading where each env is *after* an autoreset (the bug that
    step_end_index exists to avoid)."""

    def __init__(self, base):
        self._base = base

    def __getattr__(self, name):
        return getattr(self._base, name)

    @property
    def step_end_index(self):
        return self._base.waypoint_index


def compare(stale: bool = False) -> None:
    n, seed = 4, 3
    vec = gym.make_vec(ENV, n, vectorization_mode="vector_entry_point",
                       autoreset_mode="same_step", **KWARGS)  # fmt: skip
    singles = [gym.make(ENV, **KWARGS) for _ in range(n)]
    shapers = [GeodesicProgress() for _ in range(n)]
    vec.reset(seed=seed)
    shaper = VectorGeodesicProgress(vec)
    if stale:
        shaper._env = _AfterReset(vec.unwrapped)
    shaper.reset()
    for e, (env, s) in enumerate(zip(singles, shapers, strict=True)):
        env.reset(seed=seed + e)
        s.reset(env)
    rng = np.random.default_rng(0)
    ended = changed = 0
    for _ in range(150):
        actions = rng.integers(6, size=n)
        _, reward, term, trunc, info = vec.step(actions)
        got = shaper.reward(reward, info)
        expected = []
        for env, s, a in zip(singles, shapers, actions, strict=True):
            _, r, t, tr, i = env.step(int(a))
            expected.append(s.reward(r, i))
            changed += expected[-1] != r
            if t or tr:
                env.reset()
                s.reset(env)
        assert np.array(expected).tobytes() == got.tobytes()
        ended += int((term | trunc).sum())
    assert ended >= 3 * n  # autoresets were shaped across
    assert changed > 0  # the geodesic term is not the env's own reward


def test_shaped_rewards_equal_the_per_env_shaper():
    compare()


def test_the_comparison_sees_a_shaper_that_reads_the_wrong_waypoint():
    with pytest.raises(AssertionError):
        compare(stale=True)


def test_refuses_what_it_cannot_shape():
    with pytest.raises(ValueError, match="progress"):
        VectorGeodesicProgress(gym.make_vec(ENV, 2, vectorization_mode="vector_entry_point",
                                            autoreset_mode="same_step"))  # fmt: skip
    with pytest.raises(ValueError, match="same_step"):
        VectorGeodesicProgress(gym.make_vec(ENV, 2, vectorization_mode="vector_entry_point",
                                            **KWARGS))  # fmt: skip
