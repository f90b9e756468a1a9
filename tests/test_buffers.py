"""Replay buffer and n-step accumulator: known answers."""

from __future__ import annotations

import numpy as np
import pytest

from learning.dqn.buffers import NStepAccumulator, ReplayBuffer


def _fill(buffer: ReplayBuffer, start: int, n: int) -> None:
    values = np.arange(start, start + n, dtype=np.float32)
    obs = np.repeat(values[:, None], buffer.obs_dim, axis=1)
    buffer.add(obs, values.astype(np.int64), values, obs + 0.5, np.ones(n, np.float32))


def test_buffer_wraps_around_and_keeps_the_newest():
    buffer = ReplayBuffer(capacity=5, obs_dim=2)
    _fill(buffer, 0, 3)
    assert len(buffer) == 3 and not buffer.full
    _fill(buffer, 3, 4)  # 7 transitions into 5 slots: 0 and 1 are overwritten
    assert len(buffer) == 5 and buffer.full
    assert sorted(buffer.actions.tolist()) == [2, 3, 4, 5, 6]
    np.testing.assert_array_equal(buffer.next_obs[:, 0], buffer.obs[:, 0] + 0.5)


def test_buffer_sample_is_seeded_and_consistent():
    buffer = ReplayBuffer(capacity=100, obs_dim=3)
    _fill(buffer, 0, 40)
    a = buffer.sample(16, np.random.default_rng(1))
    b = buffer.sample(16, np.random.default_rng(1))
    assert a.expert is None and b.expert is None  # a buffer without labels samples none
    for x, y in zip(a[:5], b[:5], strict=True):
        assert (x == y).all()
    assert a.obs.shape == (16, 3) and a.actions.dtype.is_floating_point is False
    # rows stay aligned: action i was stored with obs i and reward i
    assert (a.obs[:, 0] == a.actions.float()).all() and (a.rewards == a.actions.float()).all()
    assert a.actions.max() < 40


def test_buffer_state_round_trip():
    buffer = ReplayBuffer(capacity=8, obs_dim=2)
    _fill(buffer, 0, 6)
    _fill(buffer, 6, 5)
    copy = ReplayBuffer(capacity=8, obs_dim=2)
    copy.load_state_dict(buffer.state_dict())
    assert (copy.pos, copy.full) == (buffer.pos, buffer.full)
    np.testing.assert_array_equal(copy.obs, buffer.obs)
    with pytest.raises(ValueError, match="mismatch"):
        ReplayBuffer(capacity=9, obs_dim=2).load_state_dict(buffer.state_dict())


def test_buffer_refuses_impossible_use():
    with pytest.raises(ValueError):
        ReplayBuffer(capacity=0, obs_dim=2)
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(capacity=4, obs_dim=2).sample(1, np.random.default_rng(0))


def _push(
    acc: NStepAccumulator, reward: float, term: bool = False, trunc: bool = False, step: int = 0
):
    obs = np.full((1, 1), step, np.float32)
    return acc.push(
        obs, np.array([step]), np.array([reward]), obs + 1, np.array([term]), np.array([trunc])
    )


def test_nstep_returns_and_discounts():
    gamma = 0.5
    acc = NStepAccumulator(n=3, gamma=gamma, num_envs=1, obs_dim=1)
    assert len(_push(acc, 1.0, step=0)[1]) == 0
    assert len(_push(acc, 2.0, step=1)[1]) == 0
    _, actions, rewards, next_obs, discounts = _push(acc, 4.0, step=2)
    # first complete 3-step transition: 1 + 0.5*2 + 0.25*4 = 3, bootstrap gamma^3
    assert actions.tolist() == [0] and rewards[0] == pytest.approx(3.0)
    assert discounts[0] == pytest.approx(gamma**3) and next_obs[0, 0] == 3.0
    # termination flushes the rest without bootstrapping
    _, actions, rewards, next_obs, discounts = _push(acc, 8.0, term=True, step=3)
    assert actions.tolist() == [1, 2, 3]
    np.testing.assert_allclose(rewards, [2 + 0.5 * 4 + 0.25 * 8, 4 + 0.5 * 8, 8])
    np.testing.assert_allclose(discounts, 0.0)


def test_nstep_truncation_bootstraps_and_flush_empties():
    acc = NStepAccumulator(n=4, gamma=0.9, num_envs=1, obs_dim=1)
    _push(acc, 1.0, step=0)
    _, actions, rewards, _, discounts = _push(acc, 1.0, trunc=True, step=1)
    np.testing.assert_allclose(rewards, [1.9, 1.0])
    np.testing.assert_allclose(discounts, [0.81, 0.9])
    _push(acc, 1.0, step=5)
    _, actions, _, next_obs, discounts = acc.flush(np.array([[7.0]], np.float32))
    assert actions.tolist() == [5] and next_obs[0, 0] == 7.0 and discounts[0] == pytest.approx(0.9)
    assert len(acc.flush(np.zeros((1, 1), np.float32))[1]) == 0


def test_one_step_passthrough():
    acc = NStepAccumulator(n=1, gamma=0.99, num_envs=2, obs_dim=1)
    obs = np.zeros((2, 1), np.float32)
    out = acc.push(
        obs,
        np.array([0, 1]),
        np.array([1.0, 2.0]),
        obs,
        np.array([True, False]),
        np.array([False, True]),
    )
    np.testing.assert_allclose(out[4], [0.0, 0.99])
