"""Q-network shapes, dueling identity, observation normalisation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from learning.dqn.networks import ObsNormaliser, QNetwork


@pytest.mark.parametrize("dueling", [False, True])
def test_q_network_shapes_and_linear_head(dueling):
    q = QNetwork(6, 6, (64, 64), dueling=dueling)
    out = q(torch.randn(5, 6))
    assert out.shape == (5, 6)
    # a linear head can output any real values, e.g. all negative (a softmax could not)
    assert not torch.allclose(out.sum(dim=1), torch.ones(5))
    last = q.advantage if dueling else q.head
    assert isinstance(last, torch.nn.Linear)


def test_dueling_mean_advantage_is_removed():
    torch.manual_seed(0)
    q = QNetwork(3, 4, (8,), dueling=True)
    x = torch.randn(7, 3)
    feats = q.body(x)
    assert torch.allclose(q(x).mean(dim=1, keepdim=True), q.value(feats), atol=1e-6)


def test_bad_network_shape_is_refused():
    with pytest.raises(ValueError):
        QNetwork(0, 2)
    with pytest.raises(ValueError):
        QNetwork(3, 2, ())


def test_normaliser_maps_finite_bounds_to_unit_box_and_passes_infinite():
    space = gym.spaces.Box(
        np.array([0.0, -np.inf, 2.0]), np.array([4.0, np.inf, 2.0]), dtype=np.float32
    )
    norm = ObsNormaliser.from_space(space)
    out = norm(np.array([[0.0, 5.0, 2.0], [4.0, -3.0, 2.0]]))
    np.testing.assert_allclose(out, [[-1.0, 5.0, 0.0], [1.0, -3.0, 0.0]])
    assert out.dtype == np.float32
    off = ObsNormaliser.from_space(space, enabled=False)
    np.testing.assert_allclose(off(np.array([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])
    again = ObsNormaliser.from_dict(norm.to_dict())
    np.testing.assert_array_equal(again.scale, norm.scale)
