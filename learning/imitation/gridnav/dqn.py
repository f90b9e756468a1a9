"""The DQN row of the GridNav comparison (DQN beside BC and DAgger): a Q-network as a navigator.

:func:`train_gridnav_dqn` trains :func:`learning.dqn.train.train` on ``mjpath/GridNav-v0``
with the feature layout as env arguments (``history``, ``visits``: the env's
observation is :class:`sim.gridnav.maps.ObsSpec`'s, the very features the imitation
learners see), and :class:`QNavNet` wraps the trained Q-network (its normaliser
inside) as a ``features -> scores`` module with a ``spec``, so every metric of
:mod:`learning.imitation.gridnav.eval` (masked and unmasked rollouts on the held-out maps,
optimal-move accuracy, decision time) scores it exactly as it scores BC and DAgger.

The DQN's maps come from the env's own generator (``reset(seed=...)`` from the
run seed), a stream disjoint from the held-out ``map_seeds(999, ...)``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from learning.dqn.config import DQNConfig, EpsilonSchedule
from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.dqn.train import train
from learning.experiments import runs
from learning.imitation.gridnav.policy import ENV_ID, spec_kwargs
from sim.gridnav.maps import ObsSpec

#: Settings chosen for GridNav, not tuned (nor a preset of learning.dqn.presets): 8 envs,
#: 2 gradient steps per vector step, 3-step returns, Double DQN, linear exploration
#: over 40 % of the budget.
GRIDNAV_DQN = DQNConfig(
    env_id=ENV_ID,
    total_steps=300_000,
    num_envs=8,
    hidden=(256, 256),
    n_step=3,
    gamma=0.97,
    learning_rate=5e-4,
    batch_size=128,
    buffer_size=200_000,
    learning_starts=5_000,
    train_freq=1,
    gradient_steps=2,
    target_update_interval=2_000,
    epsilon_schedule=EpsilonSchedule.LINEAR,
    epsilon_start=1.0,
    epsilon_end=0.02,
    exploration_fraction=0.4,
    checkpoint_interval=50_000,
)


class QNavNet(nn.Module):
    """``GridNav features (B, F) -> Q-values (B, 4)``: normaliser + Q-network, with ``spec``."""

    def __init__(self, q: QNetwork, normaliser: ObsNormaliser, spec: ObsSpec) -> None:
        super().__init__()
        if q.obs_dim != spec.size or q.n_actions != 4:
            raise ValueError(f"Q-network {q.obs_dim} -> {q.n_actions} does not fit {spec}")
        self.q, self.spec = q.eval(), spec
        self.register_buffer("offset", torch.as_tensor(normaliser.offset))
        self.register_buffer("scale", torch.as_tensor(normaliser.scale))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.q((x - self.offset) / self.scale)

    @classmethod
    def from_checkpoint(cls, path: str | Path) -> QNavNet:
        """A GridNav DQN checkpoint (``mjpath-dqn-v2``, e.g. from mjpath train)."""
        q, normaliser, payload = runs.load_policy_checkpoint(path)
        if payload["env_id"] != ENV_ID:
            raise ValueError(f"{path}: trained on {payload['env_id']}, not {ENV_ID}")
        kw = payload["env_kwargs"]
        keys = ("view", "goal_delta", "history", "visits", "memory")
        defaults = ObsSpec()
        spec = ObsSpec(**{k: kw.get(k, getattr(defaults, k)) for k in keys})
        return cls(q, normaliser, spec)


def train_gridnav_dqn(
    spec: ObsSpec,
    *,
    total_steps: int = GRIDNAV_DQN.total_steps,
    seed: int = 0,
    run_dir: str | Path | None = None,
    base: DQNConfig = GRIDNAV_DQN,
    progress: bool = False,
) -> tuple[QNavNet, dict]:
    """Train the DQN on GridNav with observation ``spec``; the navigator net and a summary."""
    cfg = replace(base, env_kwargs=spec_kwargs(spec), total_steps=total_steps, seed=seed)
    res = train(cfg, run_dir, progress=progress)
    tail = res.metrics[-500:]
    summary = {
        "steps": res.steps,
        "episodes": res.episodes,
        "updates": res.updates,
        "wall_time_s": res.wall_time,
        "last_500_episode_success": float(np.mean([m["success"] for m in tail])) if tail else None,
    }
    return QNavNet(res.q_network, res.normaliser, spec), summary
