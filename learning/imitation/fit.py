"""Supervised fitting of a logits policy to expert moves (behaviour cloning's inner loop).

Shared by the GridNav learner (:mod:`learning.imitation.gridnav.train`, 4 moves) and
the UAV one (:mod:`learning.imitation.uav.train`, 6 moves): Adam with exponential learning-rate decay,
minibatches from a seeded generator, early stopping on the validation loss.
``loss="label"`` is cross-entropy on the expert's move; ``loss="optimal"`` is
``-log sum_{a optimal} p(a)``, which does not punish an equally short move that the
expert's tie-breaking did not pick.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn


@dataclass(frozen=True)
class BCConfig:
    """Behaviour-cloning settings.

    Attributes:
        hidden: hidden widths; ``(64, 32)`` is the seed's network.
        dropout: dropout after each hidden layer.
        lr: Adam learning rate.
        lr_decay: per-epoch multiplicative decay of the learning rate.
        batch_size: minibatch size.
        max_epochs: epoch limit.
        patience: epochs without a better validation loss before stopping.
        loss: ``"label"`` (cross-entropy on A*'s move) or ``"optimal"``.
        weight_decay: Adam L2 coefficient.
        seed: torch seed for initialisation and shuffling.
    """

    hidden: tuple[int, ...] = (64, 32)
    dropout: float = 0.2
    lr: float = 1e-3
    lr_decay: float = 0.98
    batch_size: int = 64
    max_epochs: int = 100
    patience: int = 10
    loss: str = "label"
    weight_decay: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.loss not in ("label", "optimal"):
            raise ValueError(f"loss must be 'label' or 'optimal', got {self.loss!r}")
        if self.batch_size < 1 or self.max_epochs < 1 or self.lr <= 0:
            raise ValueError(f"bad BC settings: {self}")


@dataclass
class BCResult:
    """Trained policy and its learning curve (one entry per epoch)."""

    net: nn.Module
    train_loss: list[float]
    val_loss: list[float]
    val_optimal_acc: list[float]
    best_epoch: int
    seconds: float


def _loss(logits: torch.Tensor, y: torch.Tensor, opt: torch.Tensor, kind: str) -> torch.Tensor:
    if kind == "label":
        return nn.functional.cross_entropy(logits, y)
    logp = torch.log_softmax(logits, dim=1).masked_fill(~opt, -torch.inf)
    return -torch.logsumexp(logp, dim=1).mean()


def fit_policy(
    net: nn.Module,
    train: tuple[np.ndarray, np.ndarray, np.ndarray],
    val: tuple[np.ndarray, np.ndarray, np.ndarray],
    cfg: BCConfig,
    seeded: bool = False,
) -> BCResult:
    """Adam on ``net`` (``features -> logits``) with early stopping on the validation loss.

    ``train`` and ``val`` are ``(X (N, F) float32, y (N,) labels, optimal (N, A) bool)``;
    the weights of the best validation epoch are kept and ``net`` is left in eval
    mode. Any policy with a logits head (GridNav's 4 moves, the UAV's 6) trains here.
    ``seeded``: the caller already called ``torch.manual_seed(cfg.seed)`` (before
    building ``net``); else it is called here.
    """
    t0 = time.perf_counter()
    gen = torch.Generator().manual_seed(cfg.seed)
    if not seeded:
        torch.manual_seed(cfg.seed)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=cfg.lr_decay)
    tx, ty = torch.from_numpy(train[0]), torch.from_numpy(train[1].astype(np.int64))
    to = torch.from_numpy(train[2])
    vx, vy = torch.from_numpy(val[0]), torch.from_numpy(val[1].astype(np.int64))
    vo = torch.from_numpy(val[2])
    best, best_state, best_epoch, since = np.inf, copy.deepcopy(net.state_dict()), 0, 0
    tl, vl, va = [], [], []
    for epoch in range(cfg.max_epochs):
        net.train()
        perm = torch.randperm(len(tx), generator=gen)
        total = 0.0
        for i in range(0, len(perm), cfg.batch_size):
            b = perm[i : i + cfg.batch_size]
            loss = _loss(net(tx[b]), ty[b], to[b], cfg.loss)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
        sched.step()
        net.eval()
        with torch.no_grad():
            logits = net(vx)
            v = float(_loss(logits, vy, vo, cfg.loss))
            pred = logits.argmax(dim=1)
            acc = float(vo[torch.arange(len(pred)), pred].float().mean())
        tl.append(total / len(tx))
        vl.append(v)
        va.append(acc)
        if v < best - 1e-6:
            best, best_state, best_epoch, since = v, copy.deepcopy(net.state_dict()), epoch, 0
        else:
            since += 1
            if since >= cfg.patience:
                break
    net.load_state_dict(best_state)
    net.eval()
    return BCResult(net, tl, vl, va, best_epoch, time.perf_counter() - t0)
