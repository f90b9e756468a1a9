"""The UAV imitation policy: feature layout, network, memory, DQN-checkpoint export.

See :mod:`learning.imitation.uav.train` for the pipeline and the feature table.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.experiments.checkpoint_file import check_network_size, load_weights
from sim.core.lattice import THESIS_MOVES

#: ``format`` of a UAV imitation checkpoint (a :mod:`learning.experiments.checkpoint_file`)
CHECKPOINT_FORMAT = "mjpath-imitation-uav-v2"

ENV_ID = "mjpath/UavSensor-v0"
#: The thesis' D4 (T2: delta 0.5) seen through the sensor observation.
D4_KWARGS: dict[str, Any] = {"layout": "d4", "delta": 0.5}
N_ACTIONS = 6
#: length of the env observation (goal 3 + patch 27 + rays 14)
OBS_DIM = 44
GOAL, PATCH, RAYS = slice(0, 3), slice(3, 30), slice(30, OBS_DIM)
#: patch index (C order, centre 13) of each thesis move's target waypoint
MOVE_CELL = 13 + THESIS_MOVES @ np.array([9, 3, 1])
VISIT_CAP = 3


@dataclass(frozen=True)
class UavFeatures:
    """Feature layout (see the module docstring's table).

    Attributes:
        rays: include the 14 rangefinder readings.
        history: last k actions one-hot.
        visits: visit-count channel over the patch.
        refused: the moves already refused from the current waypoint (6 flags).
            The patch shows waypoints, not segments: a move between two free
            waypoints whose segment clips an obstacle is refused, and only this
            memory tells the net so.
    """

    rays: bool = False
    history: int = 0
    visits: bool = False
    refused: bool = False

    @property
    def env_columns(self) -> np.ndarray:
        """Indices of the env observation used, in order."""
        return np.arange(OBS_DIM if self.rays else 30)

    @property
    def size(self) -> int:
        n = len(self.env_columns) + N_ACTIONS * self.history
        return n + 27 * self.visits + N_ACTIONS * self.refused

    @property
    def memoryless(self) -> bool:
        return self.history == 0 and not self.visits and not self.refused


# ----------------------------------------------------------------------------- policy


class UavPolicyNet(nn.Module):
    """``features (B, F) -> logits (B, 6)``: ReLU MLP with dropout, input normalised inside.

    The env columns are mapped by the observation space's bounds onto [-1, 1]
    (``ObsNormaliser.from_space``, as the DQN does); history and visits pass as is.
    """

    def __init__(
        self,
        features: UavFeatures,
        offset: np.ndarray,
        scale: np.ndarray,
        hidden: tuple[int, ...] = (256, 256),
        dropout: float = 0.1,
    ) -> None:
        super().__init__()
        self.features, self.hidden, self.dropout = features, tuple(hidden), dropout
        self.register_buffer("offset", torch.as_tensor(np.asarray(offset, np.float32)))
        self.register_buffer("scale", torch.as_tensor(np.asarray(scale, np.float32)))
        layers: list[nn.Module] = []
        width = features.size
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU(), nn.Dropout(dropout)]
            width = h
        layers.append(nn.Linear(width, N_ACTIONS))
        self.net = nn.Sequential(*layers)

    @classmethod
    def for_env(
        cls, env: gym.Env, features: UavFeatures, hidden: tuple[int, ...], dropout: float
    ) -> UavPolicyNet:
        norm = ObsNormaliser.from_space(env.observation_space)
        cols = features.env_columns
        extra = features.size - len(cols)
        offset = np.concatenate([norm.offset[cols], np.zeros(extra, np.float32)])
        scale = np.concatenate([norm.scale[cols], np.ones(extra, np.float32)])
        return cls(features, offset, scale, hidden, dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net((x - self.offset) / self.scale)

    def checkpoint(self, extra: dict | None = None) -> dict:
        return {
            "format": CHECKPOINT_FORMAT,
            "state_dict": self.state_dict(),
            "features": dataclasses.asdict(self.features),
            "hidden": list(self.hidden),
            "dropout": self.dropout,
            **(extra or {}),
        }

    @classmethod
    def from_checkpoint(cls, ckpt: dict) -> UavPolicyNet:
        if ckpt.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"not a UAV imitation checkpoint (format {CHECKPOINT_FORMAT})")
        features = UavFeatures(**ckpt["features"])
        check_network_size(features.size, N_ACTIONS, ckpt["hidden"])
        sd = ckpt["state_dict"]
        net = cls(
            features, sd["offset"].numpy(), sd["scale"].numpy(), ckpt["hidden"], ckpt["dropout"]
        )
        load_weights(net, sd)
        return net.eval()


def to_dqn_checkpoint(
    net: UavPolicyNet, path: str, env_id: str, env_kwargs: dict, config: dict
) -> None:
    """Write a memoryless policy as a DQN policy checkpoint (logits = "Q-values").

    The greedy action of the exported Q-network equals the policy's unmasked
    argmax on every observation: same affine input map, same layers (dropout is
    the identity at evaluation), ray columns given zero weight when unused.
    """
    from learning.experiments import runs

    if not net.features.memoryless:
        raise ValueError("only a memoryless policy fits the DQN checkpoint (no history/visits)")
    linears = [m for m in net.net if isinstance(m, nn.Linear)]
    q = QNetwork(OBS_DIM, N_ACTIONS, net.hidden)
    q_linears = [m for m in q.modules() if isinstance(m, nn.Linear)]
    cols = net.features.env_columns
    offset, scale = np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32)
    offset[cols], scale[cols] = net.offset.numpy(), net.scale.numpy()
    with torch.no_grad():
        for k, (src, dst) in enumerate(zip(linears, q_linears, strict=True)):
            if k == 0:
                dst.weight.zero_()
                dst.weight[:, torch.as_tensor(cols)] = src.weight
            else:
                dst.weight.copy_(src.weight)
            dst.bias.copy_(src.bias)
    runs.save_policy_checkpoint(
        path, q, ObsNormaliser(offset, scale), hidden=net.hidden, config=config,
        env_id=env_id, env_kwargs=env_kwargs, extra={"algo": "imitation"},
    )  # fmt: skip


@dataclass
class _Memory:
    """One episode's memory: attempted actions, arrivals per waypoint (padded by
    one), the waypoint each action was taken from, and the refused (waypoint, action)s."""

    history: list[int]
    visits: np.ndarray
    here: tuple[int, int, int]
    before: tuple[int, int, int] | None = None
    refused: set = field(default_factory=set)


class UavImitationPolicy:
    """A trained :class:`UavPolicyNet` as a ``learning.evaluation.harness.Policy`` (greedy).

    Works on ``mjpath/UavSensor-v0`` (any layout; the patch comes from its
    observation) in ``learning.evaluation.harness.evaluate`` / ``run_trials``. It reads the
    waypoint index from ``env.unwrapped.task`` for the visit channel only.
    ``mask_blocked``: never pick a move whose target waypoint the patch shows as
    occupied or outside (local information). A segment that clips an obstacle
    between two free waypoints is not visible in the patch; ``mask_refused`` never
    repeats a move that was refused from the same waypoint (the robot knows its move
    failed: it did not arrive), without it a deterministic policy retries forever.
    """

    def __init__(
        self,
        net: UavPolicyNet,
        mask_blocked: bool = True,
        mask_refused: bool = True,
        name: str = "imitation",
    ) -> None:
        self.net, self.name = net.eval(), name
        self.mask_blocked, self.mask_refused = mask_blocked, mask_refused
        self.features = net.features
        self.envs: dict[int, gym.Env] = {}
        self.memory: dict[int, _Memory] = {}

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        task = env.unwrapped.task
        self.envs[slot] = env
        visits = np.zeros(tuple(s + 2 for s in task.shape), np.int32)  # padded by one
        here = tuple(task.index)
        visits[tuple(i + 1 for i in here)] = 1
        self.memory[slot] = _Memory([], visits, here)

    def observe(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        """Features ``(k, F)`` of the current states (records arrivals and refusals)."""
        f = self.features
        for s in slots:
            mem, here = self.memory[s], tuple(self.envs[s].unwrapped.task.index)
            if here != mem.here:
                mem.visits[tuple(i + 1 for i in here)] += 1
                mem.here = here
            elif mem.before == here:
                mem.refused.add((here, mem.history[-1]))
        blocks = [np.asarray(obs, np.float32)[:, f.env_columns]]
        if f.history:
            h = np.zeros((len(slots), f.history, N_ACTIONS), np.float32)
            for n, s in enumerate(slots):
                past = self.memory[s].history[-f.history :]
                for j, a in enumerate(past):
                    h[n, f.history - len(past) + j, a] = 1.0
            blocks.append(h.reshape(len(slots), -1))
        if f.visits:
            v = np.zeros((len(slots), 27), np.float32)
            for n, s in enumerate(slots):
                mem = self.memory[s]
                i, j, k = mem.here  # padded index of neighbour -1
                patch = mem.visits[i : i + 3, j : j + 3, k : k + 3].reshape(-1)
                v[n] = np.minimum(patch, VISIT_CAP) / VISIT_CAP
            blocks.append(v)
        if f.refused:
            r = np.zeros((len(slots), N_ACTIONS), np.float32)
            for n, s in enumerate(slots):
                mem = self.memory[s]
                r[n] = [(mem.here, a) in mem.refused for a in range(N_ACTIONS)]
            blocks.append(r)
        return np.concatenate(blocks, axis=1)

    def greedy(self, X: np.ndarray, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        """Argmax of the logits over the moves the masks allow (call after observe)."""
        with torch.no_grad():
            logits = self.net(torch.from_numpy(np.ascontiguousarray(X)))
        blocked = np.zeros((len(slots), N_ACTIONS), bool)
        if self.mask_blocked:
            blocked |= np.asarray(obs)[:, 3 + MOVE_CELL] > 0.5
        if self.mask_refused:
            for n, s in enumerate(slots):
                mem = self.memory[s]
                for a in range(N_ACTIONS):
                    blocked[n, a] |= (mem.here, a) in mem.refused
        blocked[blocked.all(axis=1)] = False  # boxed in: let the net choose
        logits = logits.masked_fill(torch.from_numpy(blocked), -torch.inf)
        return logits.argmax(dim=1).numpy()

    def commit(self, slots: np.ndarray, actions: np.ndarray) -> None:
        """Record the actions actually executed (they enter the history)."""
        for s, a in zip(slots, actions, strict=True):
            mem = self.memory[s]
            mem.history.append(int(a))
            mem.before = mem.here

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        X = self.observe(obs, slots)
        actions = self.greedy(X, obs, slots)
        self.commit(slots, actions)
        return actions
