"""The GridNav imitation policy: the network, its checkpoint, and its env-facing adapter.

* :class:`PolicyMLP`: ``features (B, F) -> logits (B, 4)`` (the seed's 11-64-32-4
  by default), input scaling inside, so a checkpoint carries its normalisation.
* :func:`policy_actions`: greedy moves, optionally masked to the free ones.
* :class:`GridNavPolicy`: a trained net as a ``learning.evaluation.harness.Policy``
  (``reset(slot, env, obs, info)`` / ``act(obs, slots)``) on ``mjpath/GridNav-v0``,
  whose observation *is* the feature vector of :class:`sim.gridnav.maps.ObsSpec`
  (history and visits are kept by the env, so the policy itself holds no memory).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from learning.experiments.checkpoint_file import check_network_size, load_weights
from sim.gridnav.maps import MOVES, ObsSpec

#: ``format`` of a GridNav imitation checkpoint (a :mod:`learning.experiments.checkpoint_file`)
CHECKPOINT_FORMAT = "mjpath-imitation-gridnav-v2"
ENV_ID = "mjpath/GridNav-v0"


def spec_kwargs(spec: ObsSpec) -> dict:
    """``mjpath/GridNav-v0`` arguments whose observation has layout ``spec``."""
    return {
        "view": spec.view,
        "goal_delta": spec.goal_delta,
        "history": spec.history,
        "visits": spec.visits,
        "memory": spec.memory,
    }


class PolicyMLP(nn.Module):
    """``features (B, F) -> logits (B, 4)``; ReLU hidden layers with dropout.

    The goal delta is scaled by ``1/9`` inside the network (a buffer), so a saved
    state dict carries its input normalisation.
    """

    def __init__(self, spec: ObsSpec, hidden: tuple[int, ...] = (64, 32), dropout: float = 0.2):
        super().__init__()
        self.spec, self.hidden, self.dropout = spec, tuple(hidden), dropout
        scale = np.ones(spec.size, np.float32)
        if spec.goal_delta:
            v2 = spec.view * spec.view
            scale[v2 : v2 + 2] = 9.0
        self.register_buffer("obs_scale", torch.as_tensor(scale))
        layers: list[nn.Module] = []
        width = spec.size
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU(), nn.Dropout(dropout)]
            width = h
        layers.append(nn.Linear(width, 4))
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x / self.obs_scale)

    def checkpoint(self, extra: dict | None = None) -> dict:
        """Everything needed to rebuild and act: weights, spec, architecture, env."""
        return {
            "format": CHECKPOINT_FORMAT,
            "env_id": ENV_ID,
            "env_kwargs": spec_kwargs(self.spec),
            "state_dict": self.state_dict(),
            "spec": dataclasses.asdict(self.spec),
            "hidden": list(self.hidden),
            "dropout": self.dropout,
            **(extra or {}),
        }

    @classmethod
    def from_checkpoint(cls, ckpt: dict) -> PolicyMLP:
        if ckpt.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"not a GridNav imitation checkpoint (format {CHECKPOINT_FORMAT})")
        spec = ObsSpec(**ckpt["spec"])
        check_network_size(spec.size, 4, ckpt["hidden"])
        net = cls(spec, tuple(ckpt["hidden"]), float(ckpt["dropout"]))
        load_weights(net, ckpt["state_dict"])
        return net.eval()


def policy_actions(net: nn.Module, X: np.ndarray, free: np.ndarray | None = None) -> np.ndarray:
    """Greedy moves ``(B,)`` of a ``features -> scores`` net; with ``free (B, 4)``
    blocked moves are masked out."""
    with torch.no_grad():
        logits = net(torch.from_numpy(np.ascontiguousarray(X, dtype=np.float32)))
    if free is not None:
        logits = logits.masked_fill(torch.from_numpy(~free), -torch.inf)
    return logits.argmax(dim=1).numpy()


def free_moves_from_view(obs: np.ndarray, spec: ObsSpec) -> np.ndarray:
    """``(B, 4)`` bool: the moves whose target cell the view shows free.

    The view marks obstacles and cells outside the grid as 1, so this equals
    ``GridNavSim.free_moves`` (tests/test_imitation.py checks it) from local
    information only. Needs ``view >= 3`` (a 1x1 view shows no neighbour).
    """
    if spec.view < 3:
        raise ValueError(f"masking blocked moves needs a view of 3 or more, got {spec.view}")
    c = spec.view // 2
    idx = (c + MOVES[:, 0]) * spec.view + (c + MOVES[:, 1])
    return np.asarray(obs)[:, idx] < 0.5


class GridNavPolicy:
    """A trained ``features -> scores`` net as a batched ``learning.evaluation.harness.Policy``.

    Greedy on the env's observation; with ``mask_blocked`` it never picks a move the
    view shows blocked (as the held-out rollouts of :mod:`.eval` do by default).
    """

    def __init__(self, net: nn.Module, mask_blocked: bool = True, name: str = "imitation") -> None:
        self.net, self.spec, self.name = net.eval(), net.spec, name
        self.mask_blocked = mask_blocked
        if mask_blocked:
            free_moves_from_view(np.zeros((1, self.spec.size), np.float32), self.spec)

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        if getattr(env.unwrapped, "spec_obs", None) != self.spec:
            raise ValueError(
                f"{env.spec.id if env.spec else env}: this policy needs mjpath/GridNav-v0 "
                f"with observation {self.spec}"
            )

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        free = free_moves_from_view(obs, self.spec) if self.mask_blocked else None
        return policy_actions(self.net, obs, free)
