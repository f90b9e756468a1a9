"""Multi-layer perceptrons: the Q-network and its observation normalisation.

The thesis (tables 3.4 and 3.8) lists a *SoftMax* output layer for its Q-networks.
That is wrong for Q-learning: Q-values are unbounded returns (negative for the UAV
tasks, whose step reward is ``-1 - d/10``) and they do not sum to one, so a softmax
head can neither represent them nor be regressed onto the Bellman target. We use a
linear head, as in Mnih et al. 2015. The thesis' "input layer with ReLU" is read as
"the input has ``obs_dim`` features"; the hidden layers carry the ReLUs.

Optional dueling head (Wang et al. 2016, "Dueling Network Architectures"):
``Q(s, a) = V(s) + A(s, a) - mean_a A(s, a)``.

The network takes *normalised* observations (:class:`ObsNormaliser`); checkpoints
store the normaliser next to the weights.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from torch import nn


@dataclass(frozen=True)
class ObsNormaliser:
    """Fixed affine map ``(obs - offset) / scale`` applied to observations before the network.

    Built from an observation space's finite bounds (onto [-1, 1]); dimensions with an
    infinite bound are passed through (offset 0, scale 1), constant ones become 0. Applied in
    NumPy as observations leave the env, so the replay buffer holds normalised
    observations and the training graph has no normalisation ops.

    Attributes:
        offset, scale: float32 arrays of shape ``(obs_dim,)``.
    """

    offset: np.ndarray
    scale: np.ndarray

    @classmethod
    def from_space(cls, space: gym.spaces.Box, enabled: bool = True) -> ObsNormaliser:
        low = np.asarray(space.low, dtype=np.float64).reshape(-1)
        high = np.asarray(space.high, dtype=np.float64).reshape(-1)
        with np.errstate(invalid="ignore", over="ignore"):  # inf bounds are masked out below
            width = high - low
            bounded = enabled & np.isfinite(low) & np.isfinite(high)
            spread = bounded & (width > 1e-12)
            # a constant feature (low == high, e.g. the goal's x = lambda) maps to 0
            offset = np.where(spread, (high + low) / 2.0, np.where(bounded, low, 0.0))
            scale = np.where(spread, width / 2.0, 1.0)
        return cls(offset.astype(np.float32), scale.astype(np.float32))

    @classmethod
    def from_dict(cls, raw: dict) -> ObsNormaliser:
        return cls(np.asarray(raw["offset"], np.float32), np.asarray(raw["scale"], np.float32))

    def to_dict(self) -> dict[str, list[float]]:
        return {"offset": self.offset.tolist(), "scale": self.scale.tolist()}

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Normalised float32 copy of ``obs`` (..., obs_dim)."""
        return ((np.asarray(obs, np.float32) - self.offset) / self.scale).astype(np.float32)


def mlp(sizes: Sequence[int]) -> nn.Sequential:
    """Linear layers of ``sizes`` with ReLU between them and none after the last."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class QNetwork(nn.Module):
    """``normalised obs (B, obs_dim) float32 -> Q (B, n_actions)``, linear (or dueling) head.

    Args:
        obs_dim: observation features.
        n_actions: discrete actions.
        hidden: hidden layer widths, e.g. ``(64, 64)`` for the thesis' table 3.8.
        dueling: split the head into value and advantage streams.
        layer_norm: a LayerNorm after every hidden Linear, before its ReLU (PQN's network,
            :mod:`learning.pqn`: it keeps TD learning without a target network stable).
    """

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        hidden: Sequence[int] = (64, 64),
        *,
        dueling: bool = False,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        if obs_dim < 1 or n_actions < 1 or not hidden or min(hidden) < 1:
            raise ValueError(
                f"bad network shape: obs_dim={obs_dim}, n_actions={n_actions}, hidden={hidden}"
            )
        self.obs_dim, self.n_actions, self.dueling = obs_dim, n_actions, dueling
        self.layer_norm = layer_norm
        if layer_norm:
            layers: list[nn.Module] = []
            for a, b in zip([obs_dim, *hidden[:-1]], hidden, strict=True):
                layers += [nn.Linear(a, b), nn.LayerNorm(b), nn.ReLU()]
            self.body = nn.Sequential(*layers)
        else:  # the DQN's layout (its checkpoints' tensor names)
            self.body = nn.Sequential(mlp([obs_dim, *hidden]), nn.ReLU())
        if dueling:
            self.value = nn.Linear(hidden[-1], 1)
            self.advantage = nn.Linear(hidden[-1], n_actions)
        else:
            self.head = nn.Linear(hidden[-1], n_actions)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        features = self.body(obs)
        if not self.dueling:
            return self.head(features)
        advantage = self.advantage(features)
        return self.value(features) + advantage - advantage.mean(dim=1, keepdim=True)
